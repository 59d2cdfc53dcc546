"""Horizontal wind profiles for the truth plant (thesis Sec. 2.4, Fig. 2-6; docs/REFERENCE.md).

The thesis's Fig. 2-6 is lost; "thesis99" is our synthetic 99th-percentile-style
profile: an envelope with an embedded gust peaking at 265 ft/s at 30 kft, linear between
breakpoints, zero above 100 kft. "model" is a seeded random vector profile for dispersions
(:func:`model_wind_table`, docs/REFERENCE.md, "Dispersions").

The kernel's wind table has rows (alt_ft, speed_fps, cx, cy), strictly increasing altitude,
linear between rows: the wind blows toward (speed cx Px, speed cy Py) in the earth frame E,
(Px, Py) the parameter vector's wind factors. thesis99 has cx = cy = 1 and (Px, Py) its
direction's unit vector times wind.scale; the model has speed 1, (cx, cy) the wind vector
and (Px, Py) = (wind.scale, wind.scale).
"""

import math

import numpy as np
from numba import njit

from links.jit import KERNEL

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

# ---- the dispersion model ------------------------------------------------------------
# Each horizontal component a first-order Gauss-Markov process in altitude with standard
# deviation sigma(h) = thesis99(h) / ENVELOPE_K, so that thesis99 is the model's 99 %
# envelope: 1 profile in 100 exceeds it somewhere in 0-100 kft. The speed of two independent
# zero-mean components of equal sigma is Rayleigh, 3.035 sigma at its 99th percentile at one
# altitude; a profile's largest |w| / sigma over 400 correlated rows (the default length) is
# 4.47 at its 99th percentile (20,000 profiles; a test re-measures it). With sigma = W99 / 3.035
# instead, nominal flights through the model reached 13,600-14,500 deg psf in 2 of 8 seeds: each
# profile was at the 99th percentile somewhere. Plus an optional discrete 1-cosine gust.
ENVELOPE_K = 4.47
MODEL_STEP_FT = 250.0          # the model's rows: shears resolved over 500 ft and more
MODEL_TOP_FT = 100_000.0       # the profile ends with thesis99's (zero above)


def model_wind_table(seed: int, length_ft: float, gust_fps: float = 0.0,
                     gust_alt_ft: float = 30_000.0, gust_depth_ft: float = 2_000.0,
                     gust_direction_deg: float = 0.0) -> np.ndarray:
    """A seeded random vector wind profile, rows (alt_ft, 1, wx_fps, wy_fps).

    wx, wy: independent first-order Gauss-Markov processes in altitude, correlation length
    ``length_ft`` (x_k = phi x_{k-1} + sqrt(1 - phi^2) n_k, phi = exp(-dh / L)), times
    sigma(h) = thesis99(h) / ENVELOPE_K. The gust adds (g/2)(1 - cos(2 pi s / d)) for s in
    [0, d] from ``gust_alt_ft`` - d/2, blowing toward ``gust_direction_deg`` (0: downrange, a
    tail wind; 90: crossrange; 180: uprange, a head wind)."""
    h = np.arange(0.0, MODEL_TOP_FT + 0.5 * MODEL_STEP_FT, MODEL_STEP_FT)
    sigma = np.interp(h, THESIS99_TABLE[:, 0], THESIS99_TABLE[:, 1]) / ENVELOPE_K
    rng = np.random.default_rng(seed)
    phi = math.exp(-MODEL_STEP_FT / length_ft)
    # the draws all at once (the same stream as a row at a time), the recursion on floats: a
    # millisecond less per dispersed flight than numpy on two-element rows
    normals = rng.standard_normal((len(h), 2)).tolist()
    c = math.sqrt(1.0 - phi * phi)
    ex, ey = normals[0]
    e = [(ex, ey)]
    for nx, ny in normals[1:]:
        ex = phi * ex + c * nx
        ey = phi * ey + c * ny
        e.append((ex, ey))
    w = np.array(e) * sigma[:, None]
    if gust_fps > 0.0:
        s_ft = h - (gust_alt_ft - 0.5 * gust_depth_ft)
        inside = (s_ft >= 0.0) & (s_ft <= gust_depth_ft)
        g = np.where(inside, 0.5 * gust_fps * (1.0 - np.cos(2.0 * math.pi * s_ft / gust_depth_ft)),
                     0.0)
        az = math.radians(gust_direction_deg)
        w[:, 0] += g * math.cos(az)
        w[:, 1] += g * math.sin(az)
    return np.ascontiguousarray(np.column_stack((h, np.ones_like(h), w[:, 0], w[:, 1])))

_DIRECTIONS = {
    "head": (-1.0, 0.0, 0.0),  # blows toward uprange, against the downrange motion
    "tail": (1.0, 0.0, 0.0),
    "cross": (0.0, 1.0, 0.0),
}


@njit(**KERNEL)
def _segment(table, alt_ft):
    """The first row i >= 1 with table[i, 0] >= alt_ft, for table[0, 0] < alt_ft <= the last
    row's altitude: the segment (i - 1, i) holding alt_ft.

    The wind model's tables have 400 rows, every 250 ft: the row is guessed from the altitude
    as if the rows were evenly spaced (exact for the model's) and then walked to, so any
    table still finds the same row. A scan from the first row cost a model-wind flight 15 %,
    a bisection (nine unpredictable branches) 7 % of the plant frame."""
    n = table.shape[0]
    h0 = table[0, 0]
    g = (alt_ft - h0) / (table[n - 1, 0] - h0) * (n - 1)
    if not g >= 0.0:        # also nan
        g = 0.0
    if g > n - 2:
        g = n - 2
    i = int(g) + 1
    while i > 1 and table[i - 1, 0] >= alt_ft:
        i -= 1
    while i < n - 1 and table[i, 0] < alt_ft:
        i += 1
    return i


@njit(**KERNEL)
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
    i = _segment(table, alt_ft)
    h0 = table[i - 1, 0]
    h1 = table[i, 0]
    v0 = table[i - 1, 1]
    return v0 + (table[i, 1] - v0) * (alt_ft - h0) / (h1 - h0)


@njit(**KERNEL)
def wind_vector_fps(table, alt_ft):
    """(speed cx, speed cy) at alt_ft from a kernel wind table (alt, speed, cx, cy), each column
    linear in altitude; the first row below the table, zero above it."""
    n = table.shape[0]
    if alt_ft <= table[0, 0]:
        return table[0, 1] * table[0, 2], table[0, 1] * table[0, 3]
    if alt_ft > table[n - 1, 0]:
        return 0.0, 0.0
    i = _segment(table, alt_ft)
    f = (alt_ft - table[i - 1, 0]) / (table[i, 0] - table[i - 1, 0])
    s0, cx0, cy0 = table[i - 1, 1], table[i - 1, 2], table[i - 1, 3]
    # thesis99's speed exactly as wind_speed_fps has it
    speed = s0 + (table[i, 1] - s0) * (alt_ft - table[i - 1, 0]) / (table[i, 0] - table[i - 1, 0])
    return speed * (cx0 + (table[i, 2] - cx0) * f), speed * (cy0 + (table[i, 3] - cy0) * f)


def kernel_wind_table(table: np.ndarray) -> np.ndarray:
    """A (alt, speed) profile as the kernel's (alt, speed, 1, 1) table."""
    return np.ascontiguousarray(np.column_stack((table, np.ones((len(table), 2)))))


def wind_direction_unit(direction: str) -> np.ndarray:
    """Unit vector (earth frame E: x downrange, y crossrange, z up) the wind blows toward."""
    try:
        return np.array(_DIRECTIONS[direction], dtype=np.float64)
    except KeyError:
        raise ValueError(f"unknown wind direction {direction!r}; expected one of {sorted(_DIRECTIONS)}") from None


def make_wind_table(profile: str) -> np.ndarray:
    """The (alt, speed) table of a named profile: "thesis99" or "none"."""
    if profile == "thesis99":
        return THESIS99_TABLE.copy()
    if profile == "none":
        return NO_WIND_TABLE.copy()
    raise ValueError(f"unknown wind profile {profile!r}; expected 'thesis99' or 'none'")
