"""Pitch- and yaw-plane angles from the navigation frame (conventions: links/messages.py).

Pitch plane = earth x-z plane. ``theta`` is the body axis' angle above downrange in it and
``gamma`` the earth-relative velocity's (both may exceed 90 deg, as in a 118 deg launch).
Yaw-plane angles are measured positive to the *right* of the pitch plane (earth -y), so that a
positive yaw rate r and a positive yaw nozzle deflection increase them, just as q and a
positive pitch deflection increase theta: both axes then share one control law.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from links.messages import NavFrame


@dataclass(frozen=True, slots=True)
class NavAngles:
    theta: float        # pitch attitude, rad
    psi: float          # yaw attitude, right of the pitch plane, rad
    gamma: float        # earth-relative flight path angle in the pitch plane, rad
    gamma_elev: float   # elevation of the earth-relative velocity above the horizontal, rad
    chi: float          # velocity heading, right of the pitch plane, rad
    speed_fps: float    # earth-relative speed
    alt_ft: float


def nav_angles(nav: NavFrame) -> NavAngles:
    w, a, b, c = nav.quat_be
    r00 = 1.0 - 2.0 * (b * b + c * c)
    r10 = 2.0 * (a * b + w * c)
    r20 = 2.0 * (a * c - w * b)
    vx, vy, vz = nav.vel_fps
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
    return NavAngles(theta, psi, gamma, gamma_elev, chi, speed, nav.alt_ft)


def wrap_pi(angle: float) -> float:
    """Angle difference into (-pi, pi]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
