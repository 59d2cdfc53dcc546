"""Flight control, every 10 ms, pitch and yaw alike (Sec. 2.5.2, 6.1).

Launch maneuver: attitude and attitude-rate feedback, delta_c = K_c (e_theta - K_fb w).
Steering phase: angle of attack and rate feedback with proportional plus integral action,
delta_c = K_c (e_alpha + K_i integral(e_alpha) - K_fb w), e_alpha = alpha_c - alpha_est + E_bias.
K_fb = 0.25 s, K_i = 0.5 /s; K_c is scheduled as log K_c, linear in estimated mass between the
four design points (stability.py designs them). The command is limited to the 6 deg stop, and
the integrator holds while the command sits on it. State: state.INTEG, state.KC.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from flight_sw import state as S
from links.jit import KERNEL

K_FB_S = 0.25
K_I = 0.5
NOZZLE_LIMIT_RAD = math.radians(6.0)
# the nozzle actuator's rate limit (Sec. 2.1.1): the flight software's rating of it
NOZZLE_RATE_LIMIT_RPS = math.radians(40.0)
# the actuator as the flight software rates it (Sec. 2.1.1): natural frequency, rad/s, damping
ACTUATOR_WN, ACTUATOR_ZETA = 62.8, 0.5
SHAPING_NONE, SHAPING_COMPENSATED = 0, 1
# shaped_command: the share of a turned command's gap to the output closed each cycle, and
# the lead a ramp is sent with, s: the actuator's lag behind a ramp, 2 zeta / wn (16 ms)
GAP_CLOSE = 0.1
RAMP_LEAD_S = 2.0 * ACTUATOR_ZETA / ACTUATOR_WN
SHAPINGS = ("none", "compensated")          # fsw.nozzle_shaping -> SHAPING_*

# (estimated mass slug, K_c rad/rad) at t = 12.0, 24.0, 31.1, 42.5 s of the nominal trajectory,
# from `python -m flight_sw.stability --design` (6 dB high-frequency gain margin at each).
KC_SCHEDULE = np.array([
    [396.7, 3.488],
    [524.0, 3.414],
    [603.6, 4.108],
    [738.2, 5.373],
])


def log_schedule(schedule: np.ndarray = KC_SCHEDULE) -> np.ndarray:
    """(mass, log K_c) rows: the form the kernel interpolates."""
    return np.ascontiguousarray(np.column_stack((schedule[:, 0], np.log(schedule[:, 1]))))


KC_LOG_SCHEDULE = log_schedule()


@njit(**KERNEL)
def kc_lookup(log_tab, mass_slug):
    """K_c vs estimated mass: log K_c linear between the design points, held beyond them
    (Sec. 6.1 item 7)."""
    n = log_tab.shape[0]
    if mass_slug <= log_tab[0, 0]:
        return math.exp(log_tab[0, 1])
    if mass_slug >= log_tab[n - 1, 0]:
        return math.exp(log_tab[n - 1, 1])
    i = 1
    while log_tab[i, 0] <= mass_slug:
        i += 1
    f = (mass_slug - log_tab[i - 1, 0]) / (log_tab[i, 0] - log_tab[i - 1, 0])
    return math.exp(log_tab[i - 1, 1] + f * (log_tab[i, 1] - log_tab[i - 1, 1]))


def kc_for_mass(mass_slug: float, schedule: np.ndarray = KC_SCHEDULE) -> float:
    return kc_lookup(log_schedule(schedule), mass_slug)


@njit(**KERNEL, inline='always')
def _limit(x):
    return max(-NOZZLE_LIMIT_RAD, min(NOZZLE_LIMIT_RAD, x))


@njit(**KERNEL)
def attitude_control(fs, log_tab, err_p, err_y, rate_p, rate_y, mass_slug):
    """Launch maneuver: the controller's (pitch, yaw) outputs from the attitude errors, ahead
    of the stop (``sent_command``)."""
    kc = kc_lookup(log_tab, mass_slug)
    fs[S.KC] = kc
    return kc * (err_p - K_FB_S * rate_p), kc * (err_y - K_FB_S * rate_y)


@njit(**KERNEL)
def alpha_control(fs, log_tab, T, err_p, err_y, rate_p, rate_y, mass_slug):
    """Steering phase: the controller's (pitch, yaw) outputs from the alpha errors, ahead of the
    stop (``sent_command``)."""
    kc = kc_lookup(log_tab, mass_slug)
    fs[S.KC] = kc
    out_p = 0.0
    out_y = 0.0
    for i in range(2):
        err = err_p if i == 0 else err_y
        rate = rate_p if i == 0 else rate_y
        trial = fs[S.INTEG + i] + K_I * err * T
        raw = kc * (err + trial - K_FB_S * rate)
        if abs(raw) <= NOZZLE_LIMIT_RAD or abs(trial) < abs(fs[S.INTEG + i]):
            fs[S.INTEG + i] = trial          # integrate unless it winds further into a stop
        out = kc * (err + fs[S.INTEG + i] - K_FB_S * rate)
        if i == 0:
            out_p = out
        else:
            out_y = out
    return out_p, out_y


@njit(**KERNEL)
def sent_command(fs, raw_p, raw_y, T):
    """The nozzle command sent for the controller's outputs: at the stop, and shaped when
    fsw.nozzle_shaping says so."""
    if fs[S.NOZ_SHAPING] == SHAPING_NONE:
        return _limit(raw_p), _limit(raw_y)
    return shaped_command(fs, raw_p, raw_y, T)


@njit(**KERNEL)
def shaped_command(fs, raw_p, raw_y, T):
    """fsw.nozzle_shaping = "compensated": a phase-compensated rate limiter in the flight
    software (the JAS 39 Gripen's answer to its rate-limit oscillations: Rundqwist and
    Hillgren, AIAA Atmospheric Flight Mechanics Conference, 1996).

    The command sent never moves faster than the actuator's rate limit, so the actuator
    itself is not rate limited; within the rate it is the controller's output, stopped at
    6 deg, exactly. Beyond it a plain limiter runs on toward the output's old value after the
    output has turned back: that lag is what carries the loop into the stop-to-stop limit
    cycle near 10 rad/s (docs/gnc.md, "Control-loop margins"). Here:

    * the command turns back with the output at once, by the output's move seen through a
      soft stop (6 deg tanh(x / 6 deg): beyond the stop a move counts the less the further
      out it is, so small moves of an output far past the stop do not walk the command off
      it), plus GAP_CLOSE of its gap to the output (no offset kept once the output settles);
    * a ramp is sent RAMP_LEAD_S ahead, the actuator's own lag behind a ramp.
    """
    step = NOZZLE_RATE_LIMIT_RPS * T
    out_p = 0.0
    out_y = 0.0
    for i in range(2):
        raw = raw_p if i == 0 else raw_y
        prev, prev_raw = fs[S.NOZ_SENT + i], fs[S.NOZ_RAW + i]
        target = _limit(raw)
        gap = target - prev
        if abs(gap) <= step:
            shaped = out = target
        else:
            turn = NOZZLE_LIMIT_RAD * (math.tanh(raw / NOZZLE_LIMIT_RAD)
                                       - math.tanh(prev_raw / NOZZLE_LIMIT_RAD))
            if turn * gap < 0.0:             # the output turned back: turn with it
                shaped = _limit(prev + max(-step, min(step, turn + GAP_CLOSE * gap)))
            else:
                shaped = _limit(prev + (step if gap > 0.0 else -step))
            out = _limit(shaped + RAMP_LEAD_S / T * (shaped - prev))
        fs[S.NOZ_SENT + i], fs[S.NOZ_RAW + i] = shaped, raw
        if i == 0:
            out_p = out
        else:
            out_y = out
    return out_p, out_y
