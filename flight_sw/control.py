"""Flight control, every 10 ms, pitch and yaw alike (Sec. 2.5.2, 6.1).

Launch maneuver: attitude and attitude-rate feedback, delta_c = K_c (e_theta - K_fb w).
Steering phase: angle of attack and rate feedback with proportional plus integral action,
delta_c = K_c (e_alpha + K_i integral(e_alpha) - K_fb w), e_alpha = alpha_c - alpha_est + E_bias.
K_fb = 0.25 s, K_i = 0.5 /s; K_c is scheduled as log K_c, linear in estimated mass between the
four design points (stability.py designs them). The command is limited to the 6 deg stop, and
the integrator holds while the command sits on it.
"""
from __future__ import annotations

import bisect
import math

import numpy as np

K_FB_S = 0.25
K_I = 0.5
NOZZLE_LIMIT_RAD = math.radians(6.0)

# (estimated mass slug, K_c rad/rad) at t = 12.0, 24.0, 31.1, 42.5 s of the nominal trajectory,
# from `python -m flight_sw.stability --design` (6 dB high-frequency gain margin at each).
KC_SCHEDULE = np.array([
    [396.7, 3.488],
    [524.0, 3.414],
    [603.6, 4.108],
    [738.2, 5.373],
])


class GainSchedule:
    """K_c vs estimated mass: log K_c linear between the design points, held beyond them
    (Sec. 6.1 item 7). Plain lists: it is looked up every control cycle."""

    def __init__(self, schedule: np.ndarray = KC_SCHEDULE):
        self.masses = schedule[:, 0].tolist()
        self.logs = np.log(schedule[:, 1]).tolist()

    def __call__(self, mass_slug: float) -> float:
        m, lg = self.masses, self.logs
        if mass_slug <= m[0]:
            return math.exp(lg[0])
        if mass_slug >= m[-1]:
            return math.exp(lg[-1])
        i = bisect.bisect_right(m, mass_slug)
        f = (mass_slug - m[i - 1]) / (m[i] - m[i - 1])
        return math.exp(lg[i - 1] + f * (lg[i] - lg[i - 1]))


def kc_for_mass(mass_slug: float, schedule: np.ndarray = KC_SCHEDULE) -> float:
    return GainSchedule(schedule)(mass_slug)


class Controller:
    def __init__(self, period_s: float = 0.01, schedule: np.ndarray = KC_SCHEDULE):
        self.T = period_s
        self.gains = GainSchedule(schedule)
        self.integ = [0.0, 0.0]
        self.kc = 0.0

    def attitude(self, err: tuple[float, float], rate: tuple[float, float],
                 mass_slug: float) -> tuple[float, float]:
        self.kc = self.gains(mass_slug)
        return tuple(_limit(self.kc * (err[i] - K_FB_S * rate[i])) for i in range(2))

    def alpha(self, err: tuple[float, float], rate: tuple[float, float],
              mass_slug: float) -> tuple[float, float]:
        self.kc = self.gains(mass_slug)
        out = []
        for i in range(2):
            trial = self.integ[i] + K_I * err[i] * self.T
            raw = self.kc * (err[i] + trial - K_FB_S * rate[i])
            if abs(raw) <= NOZZLE_LIMIT_RAD or abs(trial) < abs(self.integ[i]):
                self.integ[i] = trial          # integrate unless it winds further into a stop
            out.append(_limit(self.kc * (err[i] + self.integ[i] - K_FB_S * rate[i])))
        return out[0], out[1]


def _limit(x: float) -> float:
    return max(-NOZZLE_LIMIT_RAD, min(NOZZLE_LIMIT_RAD, x))
