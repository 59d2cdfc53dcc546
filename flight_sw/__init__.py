"""rtsim flight software: estimators, steering and control (never imports rt_sim)."""
from flight_sw import _numba_cache  # noqa: F401  (must run before numba is imported)
