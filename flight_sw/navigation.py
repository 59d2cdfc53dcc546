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
    gamma: float        # earth-relative flight path angle, rad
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
        chi = -math.asin(max(-1.0, min(1.0, vy / speed)))
    else:
        gamma, chi = theta, psi
    return NavAngles(theta, psi, gamma, chi, speed, nav.alt_ft)


def wrap_pi(angle: float) -> float:
    """Angle difference into (-pi, pi]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
