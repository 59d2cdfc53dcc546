"""Wind estimate from the two angles of attack (thesis Chapter 8, first recommendation).

The accelerometers see the *air-relative* angle of attack (alpha estimator); navigation gives
the *earth-relative* one, theta - gamma. Their difference is the wind's component normal to
the velocity: with a horizontal wind w_x in the pitch plane, the air-relative velocity turns by
w_x sin(gamma) / V, so

    w_x = V (alpha_earth - alpha_air) / sin(gamma),     V_air ~ V - w_x cos(gamma)

(yaw alike: a crossrange wind w_y = -V (alpha_y_earth - alpha_y_air)). The thesis's estimator
uses earth-relative velocity for the drag term, which is why winds cost it 0.6-0.9 % of thrust;
with ``fsw.estimator_mode = "wind"`` the thrust-mass estimator and the vehicle estimate use
V_air instead. Only trusted where the normal-force route to alpha_air means something
(q above MIN_QBAR_PSF); elsewhere the estimate decays to zero.
"""
from __future__ import annotations

import math

MIN_QBAR_PSF = 150.0
MIN_SIN_GAMMA = 0.3
FILTER_RPS = 1.0          # smooth the estimate: the difference of two angles is noisy


class WindEstimator:
    def __init__(self, period_s: float = 0.01):
        self.T = period_s
        self.w_x = 0.0      # ft/s, earth x (downrange); a head wind is negative
        self.w_y = 0.0      # ft/s, earth y

    def update(self, alpha_air: tuple[float, float], alpha_earth: tuple[float, float],
               gamma: float, speed_fps: float, qbar_psf: float) -> tuple[float, float]:
        a = FILTER_RPS * self.T
        if qbar_psf >= MIN_QBAR_PSF and abs(math.sin(gamma)) >= MIN_SIN_GAMMA:
            wx = speed_fps * (alpha_earth[0] - alpha_air[0]) / math.sin(gamma)
            wy = -speed_fps * (alpha_earth[1] - alpha_air[1])
        else:
            wx = wy = 0.0
        self.w_x += a * (wx - self.w_x)
        self.w_y += a * (wy - self.w_y)
        return self.w_x, self.w_y

    def air_speed(self, speed_fps: float, gamma: float) -> float:
        along = speed_fps - self.w_x * math.cos(gamma)
        normal = self.w_x * math.sin(gamma)
        return math.sqrt(along * along + normal * normal + self.w_y * self.w_y)
