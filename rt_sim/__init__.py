"""rtsim truth plant, environment, sensors, executive and command line."""
from flight_sw import _numba_cache  # noqa: F401  (must run before numba is imported)
