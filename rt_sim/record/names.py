"""Signal names: the table's column name and the unit a name ends in. Plain Python (no
rerun, no pyarrow), so the regression's report can use them without loading either."""
from __future__ import annotations

# name endings and the unit they name, longest first (links/rr_log.py: series names end in
# their units)
_UNITS = (("_deg_psf", "deg psf"), ("_slug_ft3", "slug/ft^3"), ("_deg", "deg"),
          ("_dps", "deg/s"), ("_rps", "rad/s"), ("_rad", "rad"), ("_fps", "ft/s"),
          ("_ft", "ft"), ("_psf", "psf"), ("_slug", "slug"), ("_lbf", "lbf"), ("_us", "us"),
          ("_pct", "%"), ("_s", "s"))


def column_name(entity: str, series: str) -> str:
    """THE column name of a signal: its entity path (no leading slash) and series name."""
    return f"{entity.strip('/')}/{series}"


def unit_of(name: str) -> str:
    """The unit a signal's name ends in (``qalpha_deg_psf`` -> ``deg psf``; ``mach``: "")."""
    for suffix, unit in _UNITS:
        if name.endswith(suffix):
            return unit
    return ""
