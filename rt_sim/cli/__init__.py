"""The ``rtsim`` command line (``main``) and its campaign and regression commands."""
