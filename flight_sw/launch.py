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
theta_c = theta_prog + K_GAMMA (gamma_ref - gamma), so that an off-nominal launch angle or
thrust still brings the velocity to gamma_kickf with little alpha at 12 s.
"""
from __future__ import annotations

import math
import numpy as np

from numba import njit

T_HOLD_S = 2.0          # clear the launcher before pitching
T_PITCHOVER_END_S = 5.0 # end of the rapid pitchover
T_KICK_S = 12.0         # launch maneuver duration (t_kick)
K_GAMMA = 1.5           # attitude correction per unit flight-path-angle deviation
BLEND_S = 1.0           # the correction fades in over this after the pitchover
MAX_CORRECTION_RAD = math.radians(15.0)


@njit(cache=True)
def kick_theta_cmd(t_s, theta_launch, theta_0, gamma_kickf):
    """Commanded pitch attitude of the launch maneuver at time t_s, rad."""
    if t_s <= T_HOLD_S:
        return theta_launch
    if t_s <= T_PITCHOVER_END_S:
        f = (t_s - T_HOLD_S) / (T_PITCHOVER_END_S - T_HOLD_S)
        return theta_launch + f * (theta_0 - theta_launch)
    f = min((t_s - T_PITCHOVER_END_S) / (T_KICK_S - T_PITCHOVER_END_S), 1.0)
    return theta_0 + f * (gamma_kickf - theta_0)


@njit(cache=True)
def kick_attitude_cmd(t_s, gamma, theta_launch, theta_0, gamma_kickf, ref_t_s, ref_gamma):
    """The program plus the velocity-departure correction; ``ref_t_s``/``ref_gamma`` are the
    prelaunch reference velocity direction during the kick."""
    base = kick_theta_cmd(t_s, theta_launch, theta_0, gamma_kickf)
    if t_s <= T_PITCHOVER_END_S:
        return base
    blend = min((t_s - T_PITCHOVER_END_S) / BLEND_S, 1.0)
    dev = np.interp(t_s, ref_t_s, ref_gamma) - gamma
    corr = max(-MAX_CORRECTION_RAD, min(MAX_CORRECTION_RAD, K_GAMMA * dev))
    return base + blend * corr
