"""Horizontal wind profiles for the truth plant (thesis Sec. 2.4, Fig. 2-6; docs/REFERENCE.md).

The thesis's Fig. 2-6 is lost; "thesis99" is our synthetic 99th-percentile-style
profile: an envelope with an embedded gust peaking at 265 ft/s at 30 kft, linear between
breakpoints, zero above 100 kft. A profile is a table of (alt_ft, speed_fps) rows with
strictly increasing altitude; the direction is a separate unit vector in the earth frame E.
"""

import numpy as np
from numba import njit

# docs/REFERENCE.md, altitude kft : speed ft/s.
_THESIS99_KFT_FPS = (
    (0.0, 15.0), (2.0, 30.0), (5.0, 50.0), (10.0, 90.0), (15.0, 130.0), (20.0, 170.0),
    (25.0, 210.0), (27.0, 235.0), (28.0, 235.0), (29.0, 242.5), (29.5, 257.5), (30.0, 265.0),
    (30.5, 257.5), (31.0, 242.5), (32.0, 235.0), (33.0, 235.0), (35.0, 225.0), (40.0, 195.0),
    (45.0, 160.0), (50.0, 125.0), (55.0, 90.0), (60.0, 65.0), (65.0, 50.0), (70.0, 45.0),
    (80.0, 50.0), (90.0, 60.0), (100.0, 70.0),
)

THESIS99_TABLE = np.array(_THESIS99_KFT_FPS, dtype=np.float64) * np.array([1000.0, 1.0])

# Two rows so the kernel's interpolation has a segment; zero everywhere.
NO_WIND_TABLE = np.array([[0.0, 0.0], [100000.0, 0.0]], dtype=np.float64)

_DIRECTIONS = {
    "head": (-1.0, 0.0, 0.0),  # blows toward uprange, against the downrange motion
    "tail": (1.0, 0.0, 0.0),
    "cross": (0.0, 1.0, 0.0),
}


@njit(cache=True, inline='always')
def wind_speed_fps(table, alt_ft):
    """Wind speed (ft/s) at alt_ft, linear in altitude between the table's rows (docs/REFERENCE.md).

    Below the first row the first speed holds (the ground wind); above the last row the
    profile ends and the speed is zero.
    """
    n = table.shape[0]
    if alt_ft <= table[0, 0]:
        return table[0, 1]
    if alt_ft > table[n - 1, 0]:
        return 0.0
    # Tables are short (27 rows) and altitude changes slowly; a linear scan is cheap enough.
    i = 1
    while table[i, 0] < alt_ft:
        i += 1
    h0 = table[i - 1, 0]
    h1 = table[i, 0]
    v0 = table[i - 1, 1]
    return v0 + (table[i, 1] - v0) * (alt_ft - h0) / (h1 - h0)


def wind_direction_unit(direction: str) -> np.ndarray:
    """Unit vector (earth frame E: x downrange, y crossrange, z up) the wind blows toward."""
    try:
        return np.array(_DIRECTIONS[direction], dtype=np.float64)
    except KeyError:
        raise ValueError(f"unknown wind direction {direction!r}; expected one of {sorted(_DIRECTIONS)}") from None


def make_wind_table(profile: str) -> np.ndarray:
    """Wind table for a scenario's profile name: "thesis99" or "none"."""
    if profile == "thesis99":
        return THESIS99_TABLE.copy()
    if profile == "none":
        return NO_WIND_TABLE.copy()
    raise ValueError(f"unknown wind profile {profile!r}; expected 'thesis99' or 'none'")
