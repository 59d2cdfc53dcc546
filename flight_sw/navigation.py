"""Pitch- and yaw-plane angles from the navigation frame (conventions: links/messages.py).

Pitch plane = earth x-z plane. ``theta`` is the body axis' angle above downrange in it and
``gamma`` the earth-relative velocity's (both may exceed 90 deg, as in a 118 deg launch).
Yaw-plane angles are measured positive to the *right* of the pitch plane (earth -y), so that a
positive yaw rate r and a positive yaw nozzle deflection increase them, just as q and a
positive pitch deflection increase theta: both axes then share one control law.
"""
from __future__ import annotations

import math

from numba import njit

from flight_sw import state as S
from links.jit import KERNEL
from links.messages import SV_ALT, SV_QUAT, SV_VEL


@njit(**KERNEL)
def angles(w, a, b, c, vx, vy, vz):
    """(theta, psi, gamma, gamma_elev, chi, speed_fps) from the body-to-earth quaternion and
    the earth-relative velocity."""
    r00 = 1.0 - 2.0 * (b * b + c * c)
    r10 = 2.0 * (a * b + w * c)
    r20 = 2.0 * (a * c - w * b)
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    theta = math.atan2(r20, r00)
    psi = -math.asin(max(-1.0, min(1.0, r10)))
    if speed > 1e-6:
        gamma = math.atan2(vz, vx)
        # the gravity turn's gamma: out-of-plane velocity (a cross wind's drift) lowers it;
        # beyond vertical (vx < 0) it keeps counting past 90 deg, as the pitch-plane angle does
        horiz = math.hypot(vx, vy)
        gamma_elev = math.atan2(vz, horiz if vx >= 0.0 else -horiz)
        chi = -math.asin(max(-1.0, min(1.0, vy / speed)))
    else:
        gamma, gamma_elev, chi = theta, theta, psi
    return theta, psi, gamma, gamma_elev, chi, speed


@njit(**KERNEL)
def heading_of(chi, gamma_elev):
    """The earth velocity's heading in the horizontal plane, rad, toward crossrange +y from
    the launch plane, from its angle out of that plane ``chi`` (positive to the right, -y) and
    its elevation: sin = v_y / (V cos(gamma_elev)). Beyond vertical (gamma_elev past 90 deg)
    the horizontal velocity points uprange and the heading is measured from there, so that
    V (cos(gamma) cos(heading), cos(gamma) sin(heading), sin(gamma)) is the velocity. 0 within
    1e-6 of the vertical, where it is not defined."""
    c = math.cos(gamma_elev)
    if abs(c) < 1e-6:
        return 0.0
    return math.asin(max(-1.0, min(1.0, -math.sin(chi) / c)))


@njit(**KERNEL)
def nav_cycle(sens, cv):
    """The navigation angles of sensor vector ``sens`` into the cycle values."""
    q, v = SV_QUAT, SV_VEL
    th, ps, ga, ge, ch, sp = angles(sens[q], sens[q + 1], sens[q + 2], sens[q + 3],
                                    sens[v], sens[v + 1], sens[v + 2])
    cv[S.C_THETA] = th
    cv[S.C_PSI] = ps
    cv[S.C_GAMMA] = ga
    cv[S.C_GAMMA_ELEV] = ge
    cv[S.C_CHI] = ch
    cv[S.C_SPEED] = sp
    cv[S.C_ALT] = sens[SV_ALT]


@njit(**KERNEL)
def wrap_pi(angle):
    """Angle difference into (-pi, pi]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
