"""Launch maneuver, 0-12 s: the attitude program of the Autonetics-style kick (Sec. 2.5.1).

Held at the launch attitude while the vehicle clears the launcher, a rapid pitchover carries
the commanded attitude to theta_0, then a constant pitch rate carries it to gamma_kickf at the
end of the maneuver. theta_0 and gamma_kickf are targeted before launch (prelaunch.py) so that
on the nominal trajectory the velocity meets the attitude at 12 s (near-zero alpha) and the
zero-alpha continuation reaches Q_desired at burnout. The program starts from the *measured*
launch attitude.

The thesis's kick "varies the commanded attitude continuously ... to produce close to zero
angle of attack as well as a desired attitude at the end of the maneuver" (Sec. 1.1): after the
pitchover the command is corrected by the velocity's departure from the prelaunch reference,
theta_c = theta_prog + K_GAMMA (gamma_ref - gamma), so that an off-nominal thrust still brings
the velocity to gamma_kickf with little alpha at 12 s.

Three programs (``fsw.launch_maneuver``), each a *kick table* built before launch
(prelaunch.kick_table, kept on disk by prelaunch.stored_kick_table): indexed [thrust level,
launch angle], each row with columns ``KT_*`` below (the row's launch angle, theta_0,
gamma_kickf, the pitchover's start and end, the thrust level KB it is targeted for, then the
reference velocity direction every 0.1 s of the kick).

* ``targeted`` (the default): rows every 2 deg of launch angle, each targeted for its own
  launch, and a pitchover at 1.5-3 s, as the vehicle leaves its 30 ft rail (1.54-1.76 s from
  110 % to 90 % thrust), while q is still low (40-65 psf). Later or slower flew worse: a
  pitchover at 1.8-3.3 s, launch 118: 2,388 deg psf at 4.4 s against 1,938 at max q; one
  lengthened to pitch at most 10 deg/s, launch 118: 9,339 at 8.1 s (31 deg of alpha at
  293 psf), for 35 deg at 41 psf in the fast one.
  On the first cycle the measured launch attitude picks the two rows about it (linear in
  between): the correction pulls toward the reference of the launch actually flown.
  Each launch row is targeted for six thrust levels, KB 0.85-1.10 (the motor's 3 sigma is
  10 %; KB_GRID says why not above): the nominal table scaled, its times by Eq. A.7, as the
  predictor scales it. As the pitchover starts (1.5 s, a second after the rise) the
  thrust-mass estimate's KB picks the two levels about it; until then the program holds the launch
  attitude, so the choice is bumpless. A hotter motor is targeted steeper (90 deg launch:
  gamma_kickf 69.4 deg nominal, 75.6 at KB 1.10, 66.6 at 0.90). Against the kick targeted for
  the nominal motor, predictive steering no longer bends the path at 12-15 s: max q-alpha
  6,528 -> 824 deg psf at 90 % thrust, 11,420 -> 3,618 at 110 %, Q_err within 2 psf.
  A thrust *gradient* is not known by 1.5 s; the drag filter has it by ~6 s (0.085 at 6 s,
  0.097 at 8 s for a true 0.10). With ``fsw.thrust_trend = "estimated"`` (the default) the
  kick is re-targeted then (:func:`retarget_level`): from 6 to 8 s its thrust level blends
  from the pitchover's to the ratio the estimate (level + gradient, as flown:
  thrust_mass.KG_RESOLUTION, KG_PLAUSIBLE) gives at X_RETARGET of the burn, and follows the
  estimate to 12 s. The 10 % gradient's path is then steep enough at 12 s that the predictor
  no longer bends it at 13-15 s: launch 90, no wind, max q-alpha 11,262 -> 5,349 deg psf, Q_err
  -1.6 -> -0.1 psf (flying the gradient after 12 s alone); +13.2 psf, 9,872 deg psf holding the
  thrust ratio (``adaptive``).
* ``launch_angle``: as ``targeted``, for the nominal motor only (the default before the
  thrust-level rows).
* ``vertical``: one row, targeted for a 90 deg launch and the nominal motor, pitchover at
  2-5 s: every launch is pulled toward the vertical launch's gamma history (the
  reproduction's kick; launch 62: it asks 36.7 deg of correction at 5 s, clipped to 15, and
  alpha reaches 23 deg).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from numba import njit

from links.jit import KERNEL

T_KICK_S = 12.0         # launch maneuver duration (t_kick)
K_GAMMA = 1.5           # attitude correction per unit flight-path-angle deviation
BLEND_S = 1.0           # the correction fades in over this after the pitchover
MAX_CORRECTION_RAD = math.radians(15.0)

# the kick table's columns (one row per launch angle, rows in increasing launch angle)
KT_LAUNCH = 0           # the row's launch angle, rad
KT_THETA_0 = 1          # end of the pitchover, rad
KT_GAMMA_KICKF = 2      # attitude at the end of the kick, rad
KT_T_HOLD = 3           # pitchover start, s (the program's: the same in every row)
KT_T_PITCH = 4          # pitchover end, s (likewise)
KT_KB = 5               # the thrust level KB the row is targeted for (Eq. 3.17, A.6)
KT_GAMMA = 6            # then the reference velocity direction, every 0.1 s of the kick


# re-targeting for the estimated thrust (fsw.thrust_trend = "estimated")
T_RETARGET_S = (6.0, 8.0)    # the blend from the pitchover's level to the estimate's
# the fraction burned whose estimated ratio the kick is re-targeted for: the kick table's
# levels are constant ratios; a rising motor is best matched by its ratio late in the burn
# (0.6 / 0.7 / 0.8 flew the 10 % gradient's 24 sweep flights to within 4.5 / 4.3 / 4.6 psf)
X_RETARGET = 0.7


@njit(**KERNEL)
def retarget_level(t_s, kb_pitch, kb_now, trend, x_now):
    """The thrust level the kick flies at ``t_s`` (re-targeting, T_RETARGET_S): the pitchover's
    ``kb_pitch``, blended over to the estimate's ratio at X_RETARGET of the burn, ``kb_now``
    (the ratio now, at fraction burned ``x_now``) plus the gradient ``trend`` to there."""
    t0, t1 = T_RETARGET_S
    w = min(1.0, max(0.0, (t_s - t0) / (t1 - t0)))
    return kb_pitch + w * (kb_now + trend * (X_RETARGET - x_now) - kb_pitch)


@dataclass(frozen=True)
class KickProgram:
    """One ``fsw.launch_maneuver``: its pitchover and the launch angles it is targeted for."""

    name: str
    t_hold_s: float                      # clear the launcher before pitching
    t_pitchover_end_s: float             # end of the rapid pitchover
    launch_grid_deg: tuple[float, ...]   # a row of the kick table for each
    kb_grid: tuple[float, ...]           # ... and for each thrust level
    what: str


# Thrust levels of the targeted kick's rows. Not above 1.10: at 1.15 no kick launched at
# 20 or 156-160 deg reaches Q_desired (the hot motor is too fast even with gamma_kickf 90 deg);
# a level beyond the grid flies its last row.
KB_GRID = (0.85, 0.90, 0.95, 1.0, 1.05, 1.10)

PROGRAMS: dict[str, KickProgram] = {p.name: p for p in (
    KickProgram("targeted", 1.5, 3.0, tuple(float(a) for a in range(20, 161, 2)),
                KB_GRID,
                "the kick targeted for the measured launch angle (a row every 2 deg, "
                "20-160 deg) and the thrust level estimated at the pitchover "
                f"({KB_GRID[0]:g}-{KB_GRID[-1]:g}), pitchover at 1.5-3 s"),
    KickProgram("launch_angle", 1.5, 3.0, tuple(float(a) for a in range(20, 161, 2)),
                (1.0,),
                "as targeted, for the nominal motor whatever the thrust level"),
    KickProgram("vertical", 2.0, 5.0, (90.0,), (1.0,),
                "the kick targeted for a 90 deg launch whatever the launch, pitchover at "
                "2-5 s (the reproduction's)"),
)}


@njit(**KERNEL)
def kick_theta_cmd(t_s, theta_launch, theta_0, gamma_kickf, t_hold_s, t_pitch_s):
    """Commanded pitch attitude of the launch maneuver's program at time t_s, rad."""
    if t_s <= t_hold_s:
        return theta_launch
    if t_s <= t_pitch_s:
        f = (t_s - t_hold_s) / (t_pitch_s - t_hold_s)
        return theta_launch + f * (theta_0 - theta_launch)
    f = min((t_s - t_pitch_s) / (T_KICK_S - t_pitch_s), 1.0)
    return theta_0 + f * (gamma_kickf - theta_0)


@njit(**KERNEL)
def kick_row(kick_tab, theta_launch):
    """The kick table's fractional launch row for a launch attitude (its second axis): i + w
    between rows i and i+1, clamped to the table's first and last rows."""
    n = kick_tab.shape[1]
    if n == 1 or theta_launch <= kick_tab[0, 0, KT_LAUNCH]:
        return 0.0
    if theta_launch >= kick_tab[0, n - 1, KT_LAUNCH]:
        return float(n - 1)
    i = 0
    while kick_tab[0, i + 1, KT_LAUNCH] < theta_launch:
        i += 1
    a, b = kick_tab[0, i, KT_LAUNCH], kick_tab[0, i + 1, KT_LAUNCH]
    return i + (theta_launch - a) / (b - a)


@njit(**KERNEL)
def kb_row(kick_tab, kb):
    """The kick table's fractional thrust-level index for a thrust level KB (its first axis),
    clamped to the first and last levels."""
    n = kick_tab.shape[0]
    if n == 1 or kb <= kick_tab[0, 0, KT_KB]:
        return 0.0
    if kb >= kick_tab[n - 1, 0, KT_KB]:
        return float(n - 1)
    i = 0
    while kick_tab[i + 1, 0, KT_KB] < kb:
        i += 1
    a, b = kick_tab[i, 0, KT_KB], kick_tab[i + 1, 0, KT_KB]
    return i + (kb - a) / (b - a)


@njit(**KERNEL)
def _corners(kb_f, row_f):
    """The four (level, launch) rows about a fractional point, and their weights."""
    i, j = int(kb_f), int(row_f)
    u, w = kb_f - i, row_f - j
    i1 = i + 1 if u > 0.0 else i
    j1 = j + 1 if w > 0.0 else j
    return i, i1, j, j1, u, w


@njit(**KERNEL)
def _bilinear(v00, v01, v10, v11, u, w):
    """v at weights (u, w) between the corners v[level][launch] (_corners)."""
    a = v00 + w * (v01 - v00)
    b = v10 + w * (v11 - v10)
    return a + u * (b - a)


@njit(**KERNEL)
def kick_value(kick_tab, kb_f, row_f, col):
    """Column ``col`` of the kick table at fractional thrust level ``kb_f`` and launch row
    ``row_f`` (bilinear)."""
    i, i1, j, j1, u, w = _corners(kb_f, row_f)
    return _bilinear(kick_tab[i, j, col], kick_tab[i, j1, col], kick_tab[i1, j, col],
                     kick_tab[i1, j1, col], u, w)


@njit(**KERNEL)
def kick_attitude_cmd(t_s, gamma, theta_launch, theta_0, gamma_kickf, kick_t_s, kick_tab,
                      kb_f, row_f):
    """The program (to the targets ``theta_0``, ``gamma_kickf`` of fractional thrust level
    ``kb_f`` and launch row ``row_f``) plus the velocity-departure correction toward that
    point's reference (``kick_t_s``: the times of the kick table's reference columns)."""
    t_pitch = kick_tab[0, 0, KT_T_PITCH]
    base = kick_theta_cmd(t_s, theta_launch, theta_0, gamma_kickf, kick_tab[0, 0, KT_T_HOLD],
                          t_pitch)
    if t_s <= t_pitch:
        return base
    blend = min((t_s - t_pitch) / BLEND_S, 1.0)
    i, i1, j, j1, u, w = _corners(kb_f, row_f)
    ref = _bilinear(np.interp(t_s, kick_t_s, kick_tab[i, j, KT_GAMMA:]),
                    np.interp(t_s, kick_t_s, kick_tab[i, j1, KT_GAMMA:]),
                    np.interp(t_s, kick_t_s, kick_tab[i1, j, KT_GAMMA:]),
                    np.interp(t_s, kick_t_s, kick_tab[i1, j1, KT_GAMMA:]), u, w)
    dev = ref - gamma
    corr = max(-MAX_CORRECTION_RAD, min(MAX_CORRECTION_RAD, K_GAMMA * dev))
    return base + blend * corr
