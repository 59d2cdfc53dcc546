"""Gimballed-nozzle actuator, one axis: second order with position and rate limits (Sec. 2.1.1).

delta'' = wn^2 (delta_c - delta) - 2 zeta wn delta', with |delta| <= 6 deg and
|delta'| <= 40 deg/s. The limits are applied as hard stops on the integrated states (after each
integration step) and as a zero acceleration that would push further into a stop, so a
limited actuator neither overshoots its stop nor winds up.
"""
from __future__ import annotations

from numba import njit

from links.jit import KERNEL


@njit(**KERNEL)
def actuator_accel(delta, delta_dot, delta_cmd, wn, zeta, pos_limit, rate_limit):
    """Angular acceleration of the nozzle about one axis, rad/s^2."""
    if delta_cmd > pos_limit:
        delta_cmd = pos_limit
    elif delta_cmd < -pos_limit:
        delta_cmd = -pos_limit
    acc = wn * wn * (delta_cmd - delta) - 2.0 * zeta * wn * delta_dot
    # At a rate stop the motor cannot accelerate further in that direction.
    if delta_dot >= rate_limit and acc > 0.0:
        acc = 0.0
    elif delta_dot <= -rate_limit and acc < 0.0:
        acc = 0.0
    return acc


@njit(**KERNEL)
def clamp_actuator(delta, delta_dot, pos_limit, rate_limit):
    """Enforce the hard stops on an integrated (delta, delta_dot) pair."""
    if delta_dot > rate_limit:
        delta_dot = rate_limit
    elif delta_dot < -rate_limit:
        delta_dot = -rate_limit
    if delta > pos_limit:
        delta = pos_limit
        if delta_dot > 0.0:
            delta_dot = 0.0
    elif delta < -pos_limit:
        delta = -pos_limit
        if delta_dot < 0.0:
            delta_dot = 0.0
    return delta, delta_dot
