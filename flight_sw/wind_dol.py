"""Day-of-launch winds (issue 14, ``fsw.wind_dol``): a wind profile measured before launch,
uploaded to the flight software, which its predictor flies.

The Shuttle's and Ares I-X's day-of-launch updates flew a balloon sounding taken hours
before launch; the wind on the way up then differs from it by the sounding-to-flight change.
Here the sounding is one of the flight software's own tables (``SOUNDINGS``, altitude kft :
speed ft/s, linear between rows, zero above the last), blowing in a direction and scaled by a
factor the options give; the truth's wind (the scenario's ``wind.*``) may differ from it, by
``wind.scale`` for one. The sounding thesis99 is the plant's synthetic 99th-percentile profile
as measured (tests/flight_sw/test_wind_dol.py holds the two equal).

With a sounding, the predictor (predictor.py) computes its drag from the air-relative speed and
targets the air-relative Q at burnout, the Q that Q_err scores; without one it does what the
thesis's does, earth-relative throughout. The table is (alt ft, w_x ft/s, w_y ft/s): w_x blows
downrange (a tail wind), w_y crossrange, as wind_estimator.py's estimate.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from flight_sw.vehicle_model import pressure_est
from links.jit import KERNEL

SOUNDINGS = {
    "thesis99": (
        (0.0, 15.0), (2.0, 30.0), (5.0, 50.0), (10.0, 90.0), (15.0, 130.0), (20.0, 170.0),
        (25.0, 210.0), (27.0, 235.0), (28.0, 235.0), (29.0, 242.5), (29.5, 257.5),
        (30.0, 265.0), (30.5, 257.5), (31.0, 242.5), (32.0, 235.0), (33.0, 235.0),
        (35.0, 225.0), (40.0, 195.0), (45.0, 160.0), (50.0, 125.0), (55.0, 90.0),
        (60.0, 65.0), (65.0, 50.0), (70.0, 45.0), (80.0, 50.0), (90.0, 60.0), (100.0, 70.0),
    ),
}
# the direction the wind blows toward: (downrange, crossrange), as the scenario's wind.direction
DIRECTIONS = {"head": (-1.0, 0.0), "tail": (1.0, 0.0), "cross": (0.0, 1.0)}
# no sounding: a calm table (the predictor then flies earth-relative, as the thesis's)
NO_WIND = np.array([[0.0, 0.0, 0.0], [1.0e6, 0.0, 0.0]])


def sounding_table(name: str, direction: str = "head", scale: float = 1.0) -> np.ndarray:
    """The uploaded profile as (alt ft, w_x, w_y) rows; NO_WIND for ``none``."""
    if name == "none":
        return NO_WIND
    rows = np.array(SOUNDINGS[name], dtype=np.float64)
    dx, dy = DIRECTIONS[direction]
    speed = rows[:, 1] * scale
    return np.ascontiguousarray(np.column_stack((rows[:, 0] * 1000.0, speed * dx, speed * dy)))


@njit(**KERNEL)
def wind_at(wtab, alt_ft):
    """(w_x, w_y) ft/s at ``alt_ft``: linear between rows, the first row's below it, zero above
    the last (as the plant's profiles end)."""
    n = wtab.shape[0]
    if alt_ft <= wtab[0, 0]:
        return wtab[0, 1], wtab[0, 2]
    if alt_ft > wtab[n - 1, 0]:
        return 0.0, 0.0
    i = level_above(wtab, alt_ft)
    f = (alt_ft - wtab[i - 1, 0]) / (wtab[i, 0] - wtab[i - 1, 0])
    return (wtab[i - 1, 1] + f * (wtab[i, 1] - wtab[i - 1, 1]),
            wtab[i - 1, 2] + f * (wtab[i, 2] - wtab[i - 1, 2]))


@njit(inline="always", **KERNEL)
def level_above(wtab, alt_ft):
    """The first row from 1 at or above ``alt_ft`` (the last: above the top), by bisection:
    the predictor asks at every stage of its forecast, through up to 400 levels."""
    i, hi = 1, wtab.shape[0] - 1
    while i < hi:
        mid = (i + hi) // 2
        if wtab[mid, 0] < alt_ft:
            i = mid + 1
        else:
            hi = mid
    return i


@njit(**KERNEL)
def pressure_at(wtab, alt_ft, stored_psf):
    """The day's ambient pressure at ``alt_ft``, psf: the sounding's own (a fourth column,
    the data load's sounding.pressure_psf; log-linear between levels, and beyond its ends by
    the scale height of its two end levels), or ``stored_psf``, the flight software's stored
    model, when the sounding carries none (every built-in one, and NO_WIND)."""
    if wtab.shape[1] < 4:
        return stored_psf
    i = level_above(wtab, alt_ft)
    # ln p linear in altitude through rows i-1 and i (extrapolated past the ends)
    f = (alt_ft - wtab[i - 1, 0]) / (wtab[i, 0] - wtab[i - 1, 0])
    return wtab[i - 1, 3] * math.exp(f * math.log(wtab[i, 3] / wtab[i - 1, 3]))


@njit(inline="always", **KERNEL)
def ambient_psf(wtab, alt_ft, p_scale):
    """The pressure on the nozzle's exit the flight software flies: the sounding's where it
    carries one (pressure_at), else the stored model (Eq. 4.5) times the study's error
    factor (fsw.pressure_scale)."""
    return pressure_at(wtab, alt_ft, pressure_est(alt_ft, p_scale))


@njit(**KERNEL)
def air_relative(v, gam, wx, wy):
    """(|V_air|, its component along the earth velocity, its component along the normal that
    gamma increases toward) for earth speed v at flight path angle gam in the pitch plane."""
    along = v - wx * math.cos(gam)
    normal = wx * math.sin(gam)
    return math.sqrt(along * along + normal * normal + wy * wy), along, normal


@njit(**KERNEL)
def heading_wind(wtab, h, chi):
    """The sounding's wind at ``h`` in the frame of the earth velocity's heading ``chi`` (rad,
    toward crossrange +y from downrange): (along the heading, across it)."""
    wx, wy = wind_at(wtab, h)
    c, s = math.cos(chi), math.sin(chi)
    return wx * c + wy * s, wy * c - wx * s
