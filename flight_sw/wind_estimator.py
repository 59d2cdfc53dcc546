"""Wind estimate from the two angles of attack (thesis Chapter 8, first recommendation).

The accelerometers see the *air-relative* angle of attack (alpha estimator); navigation gives
the *earth-relative* one, theta - gamma. Their difference is the wind's component normal to
the velocity: with a horizontal wind w_x in the pitch plane, the air-relative velocity turns by
w_x sin(gamma) / V, so

    w_x = V (alpha_earth - alpha_air) / sin(gamma),     V_air ~ V - w_x cos(gamma)

(yaw alike: a wind w_y toward crossrange turns the air-relative velocity away from it, so
w_y = V (alpha_y_earth - alpha_y_air), the sounding's convention, wind_dol.py). The thesis's estimator
uses earth-relative velocity for the drag term, which is why winds cost it 0.6-0.9 % of thrust;
with ``fsw.estimator_mode = "wind"`` the thrust-mass estimator and the vehicle estimate use
V_air instead. Only trusted where the normal-force route to alpha_air means something
(q above MIN_QBAR_PSF); elsewhere the estimate decays to zero. State: state.WIND.
"""
from __future__ import annotations

import math

from numba import njit

from flight_sw import state as S
from flight_sw.navigation import wrap_pi
from flight_sw.wind_dol import air_relative
from links.jit import KERNEL

MIN_QBAR_PSF = 150.0
MIN_SIN_GAMMA = 0.3
FILTER_RPS = 1.0          # smooth the estimate: the difference of two angles is noisy


@njit(inline="always", **KERNEL)
def estimate_gated(cv):
    """Does the wind estimate mean something this cycle (q and the climb high enough)?"""
    return cv[S.V_QBAR] >= MIN_QBAR_PSF and abs(math.sin(cv[S.C_GAMMA])) >= MIN_SIN_GAMMA


@njit(**KERNEL)
def wind_update(fs, cv, T):
    """One cycle, after the alpha estimator."""
    gamma, speed = cv[S.C_GAMMA], cv[S.C_SPEED]
    a = FILTER_RPS * T
    if estimate_gated(cv):
        alpha_earth_p = wrap_pi(cv[S.C_THETA] - gamma)
        alpha_earth_y = wrap_pi(cv[S.C_PSI] - cv[S.C_CHI])
        wx = speed * (alpha_earth_p - fs[S.ALPHA]) / math.sin(gamma)
        wy = speed * (alpha_earth_y - fs[S.ALPHA + 1])
    else:
        wx = wy = 0.0
    fs[S.WIND] += a * (wx - fs[S.WIND])
    fs[S.WIND + 1] += a * (wy - fs[S.WIND + 1])


@njit(**KERNEL)
def air_speed(fs, speed_fps, gamma):
    """V_air from the earth-relative speed and the wind estimate."""
    return air_relative(speed_fps, gamma, fs[S.WIND], fs[S.WIND + 1])[0]
