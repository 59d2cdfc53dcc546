"""Body-rate estimator: complementary filter at 4 rad/s, pitch and yaw (Sec. 1.3, 6.1 item 4).

Low frequencies: the attitude-change rate, delta-theta / T. It is the mean rate over the last
cycle, i.e. the rate half a cycle ago, so it is compared with the estimate propagated to that
instant. High frequencies: angular acceleration from the measured nozzle deflection and the
angle-of-attack estimate through the moment model, (M_alpha alpha + M_delta delta) / I.
"""
from __future__ import annotations

CROSSOVER_RPS = 4.0


class RateEstimator:
    def __init__(self, period_s: float = 0.01):
        self.T = period_s
        self.rate = [0.0, 0.0]          # (q, r) estimates, rad/s
        self.accel = [0.0, 0.0]         # model angular accelerations, rad/s^2 (lever-arm use)

    def update(self, dtheta_pitch: float, dtheta_yaw: float, alpha: tuple[float, float],
               nozzle: tuple[float, float], m_alpha: float, m_delta: float,
               inertia: float) -> tuple[float, float]:
        T = self.T
        meas = (dtheta_pitch / T, dtheta_yaw / T)
        for i in range(2):
            acc = (m_alpha * alpha[i] + m_delta * nozzle[i]) / inertia
            mid = self.rate[i] + 0.5 * T * acc
            # propagate with the model, pull toward the measurement at the crossover
            self.rate[i] += T * acc + CROSSOVER_RPS * T * (meas[i] - mid)
            self.accel[i] = acc
        return self.rate[0], self.rate[1]
