"""rtsim: the truth plant (plant/), running flights (run/), recording (record/), studies, the CLI.

The Python API (rt_sim/api.py): ``rt_sim.fly``, ``rt_sim.montecarlo``, ``rt_sim.regress``,
their options ``FlyOptions`` and ``LinkOptions`` and what a flight returns, ``FlightRecord``
and ``FlightSummary``. They load on first use: ``import rt_sim`` itself stays cheap (no numba,
no zenoh, no rerun).
"""
from flight_sw import _numba_cache  # noqa: F401  (must run before numba is imported)

_API = {
    "fly": "rt_sim.api", "montecarlo": "rt_sim.api", "regress": "rt_sim.api",
    "FlyOptions": "rt_sim.run.options", "LinkOptions": "rt_sim.run.options",
    "FlightRecord": "rt_sim.run.flight", "FlightSummary": "rt_sim.run.summary",
}
__all__ = sorted(_API)


def __getattr__(name: str):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'rt_sim' has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_API))
