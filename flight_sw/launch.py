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

Two programs (``fsw.launch_maneuver``), each a *kick table* built before launch
(prelaunch.kick_table): one row per launch angle, columns ``KT_*`` below (the row's launch
angle, theta_0, gamma_kickf, the pitchover's start and end, then the reference velocity
direction every 0.1 s of the kick).

* ``targeted`` (the default): rows every 2 deg of launch angle, each targeted for its own
  launch, and a pitchover at 1.5-3 s, as the vehicle leaves its 30 ft rail (1.54-1.76 s from
  110 % to 90 % thrust), while q is still low (40-65 psf). Later or slower flew worse: a
  pitchover at 1.8-3.3 s, launch 118: 2,388 deg psf at 4.4 s against 1,938 at max q; one
  lengthened to pitch at most 10 deg/s, launch 118: 9,339 at 8.1 s (31 deg of alpha at
  293 psf), for 35 deg at 41 psf in the fast one.
  On the first cycle the measured launch attitude picks the two rows about it (linear in
  between): the correction pulls toward the reference of the launch actually flown.
* ``vertical``: one row, targeted for a 90 deg launch, pitchover at 2-5 s: every launch is
  pulled toward the vertical launch's gamma history (the reproduction's kick; launch 62: it
  asks 36.7 deg of correction at 5 s, clipped to 15, and alpha reaches 23 deg).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from numba import njit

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
KT_GAMMA = 5            # then the reference velocity direction, every 0.1 s of the kick


@dataclass(frozen=True)
class KickProgram:
    """One ``fsw.launch_maneuver``: its pitchover and the launch angles it is targeted for."""

    name: str
    t_hold_s: float                      # clear the launcher before pitching
    t_pitchover_end_s: float             # end of the rapid pitchover
    launch_grid_deg: tuple[float, ...]   # a row of the kick table for each
    what: str


PROGRAMS: dict[str, KickProgram] = {p.name: p for p in (
    KickProgram("targeted", 1.5, 3.0, tuple(float(a) for a in range(20, 161, 2)),
                "the kick targeted for the measured launch angle (a row every 2 deg, "
                "20-160 deg), pitchover at 1.5-3 s"),
    KickProgram("vertical", 2.0, 5.0, (90.0,),
                "the kick targeted for a 90 deg launch whatever the launch, pitchover at "
                "2-5 s (the reproduction's)"),
)}


@njit(cache=True)
def kick_theta_cmd(t_s, theta_launch, theta_0, gamma_kickf, t_hold_s, t_pitch_s):
    """Commanded pitch attitude of the launch maneuver's program at time t_s, rad."""
    if t_s <= t_hold_s:
        return theta_launch
    if t_s <= t_pitch_s:
        f = (t_s - t_hold_s) / (t_pitch_s - t_hold_s)
        return theta_launch + f * (theta_0 - theta_launch)
    f = min((t_s - t_pitch_s) / (T_KICK_S - t_pitch_s), 1.0)
    return theta_0 + f * (gamma_kickf - theta_0)


@njit(cache=True)
def kick_row(kick_tab, theta_launch):
    """The kick table's fractional row for a launch attitude: i + w between rows i and i+1,
    clamped to the table's first and last rows."""
    n = kick_tab.shape[0]
    if n == 1 or theta_launch <= kick_tab[0, KT_LAUNCH]:
        return 0.0
    if theta_launch >= kick_tab[n - 1, KT_LAUNCH]:
        return float(n - 1)
    i = 0
    while kick_tab[i + 1, KT_LAUNCH] < theta_launch:
        i += 1
    a, b = kick_tab[i, KT_LAUNCH], kick_tab[i + 1, KT_LAUNCH]
    return i + (theta_launch - a) / (b - a)


@njit(cache=True)
def kick_value(kick_tab, row_f, col):
    """Column ``col`` of the kick table at fractional row ``row_f``."""
    i = int(row_f)
    w = row_f - i
    if w == 0.0:
        return kick_tab[i, col]
    return kick_tab[i, col] + w * (kick_tab[i + 1, col] - kick_tab[i, col])


@njit(cache=True)
def kick_attitude_cmd(t_s, gamma, theta_launch, theta_0, gamma_kickf, kick_t_s, kick_tab,
                      row_f):
    """The program (to the targets ``theta_0``, ``gamma_kickf`` of fractional row ``row_f``)
    plus the velocity-departure correction toward that row's reference (``kick_t_s``: the
    times of the kick table's reference columns)."""
    t_pitch = kick_tab[0, KT_T_PITCH]
    base = kick_theta_cmd(t_s, theta_launch, theta_0, gamma_kickf, kick_tab[0, KT_T_HOLD],
                          t_pitch)
    if t_s <= t_pitch:
        return base
    blend = min((t_s - t_pitch) / BLEND_S, 1.0)
    i = int(row_f)
    w = row_f - i
    ref = np.interp(t_s, kick_t_s, kick_tab[i, KT_GAMMA:])
    if w != 0.0:
        ref += w * (np.interp(t_s, kick_t_s, kick_tab[i + 1, KT_GAMMA:]) - ref)
    dev = ref - gamma
    corr = max(-MAX_CORRECTION_RAD, min(MAX_CORRECTION_RAD, K_GAMMA * dev))
    return base + blend * corr
