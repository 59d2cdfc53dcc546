"""rtsim: the truth plant (plant/), running flights (run/), recording (record/), studies, the CLI."""
from flight_sw import _numba_cache  # noqa: F401  (must run before numba is imported)
