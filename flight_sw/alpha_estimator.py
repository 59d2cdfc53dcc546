"""Angle-of-attack estimator: complementary filter at 4 rad/s, pitch and yaw (Sec. 6.1 item 5).

Low frequencies: the aerodynamic normal force the accelerometers see. At the CG, normal
specific force a_n = (F' delta - q S CN_alpha alpha) / m (pitch, body z down), so
alpha_lf = (F' delta - m a_n) / (q S CN_alpha); the IMU's reading is moved to the CG with the
estimated angular acceleration times L_imu. This is the *air-relative* angle of attack, the one
that loads the vehicle. While q is too low for that ratio to mean anything (the pad, the first
seconds), the low-frequency input is the earth-relative theta - gamma from navigation.
High frequencies: alpha' = theta' - gamma', from delta-theta and the navigation velocity.

Yaw uses the same filter on alpha_y = -beta, positive with the nose right of the velocity.
"""
from __future__ import annotations

from flight_sw.navigation import wrap_pi
from flight_sw.vehicle_model import REF_AREA_FT2

CROSSOVER_RPS = 4.0
MIN_QBAR_PSF = 40.0       # below this the normal-force route is mostly noise and model error


class AlphaEstimator:
    def __init__(self, period_s: float = 0.01):
        self.T = period_s
        self.alpha = [0.0, 0.0]
        self._last_path = None          # (gamma, chi) of the previous cycle
        self.alpha_lf = [0.0, 0.0]      # last low-frequency inputs, for logging

    def reset(self, alpha_pitch: float, alpha_yaw: float, gamma: float, chi: float) -> None:
        self.alpha = [alpha_pitch, alpha_yaw]
        self._last_path = (gamma, chi)

    def update(self, dtheta: tuple[float, float], dv_body: tuple[float, float, float],
               ang_accel: tuple[float, float], nozzle: tuple[float, float],
               theta: float, psi: float, gamma: float, chi: float, veh) -> tuple[float, float]:
        T = self.T
        if self._last_path is None:
            self.reset(wrap_pi(theta - gamma), wrap_pi(psi - chi), gamma, chi)
        dgam = wrap_pi(gamma - self._last_path[0])
        dchi = wrap_pi(chi - self._last_path[1])
        self._last_path = (gamma, chi)
        qsc = veh.qbar_psf * REF_AREA_FT2 * veh.cn_alpha
        if veh.qbar_psf >= MIN_QBAR_PSF and qsc > 0.0:
            # normal specific force at the CG (tangential lever-arm term removed)
            a_z = dv_body[2] / T + ang_accel[0] * veh.l_imu_ft
            a_y = dv_body[1] / T - ang_accel[1] * veh.l_imu_ft
            lf_p = (veh.thrust_lbf * nozzle[0] - veh.mass_slug * a_z) / qsc
            lf_y = (veh.mass_slug * a_y + veh.thrust_lbf * nozzle[1]) / qsc
        else:
            lf_p = wrap_pi(theta - gamma)
            lf_y = wrap_pi(psi - chi)
        self.alpha_lf = [lf_p, lf_y]
        hf = (dtheta[0] - dgam, dtheta[1] - dchi)
        for i, lf in enumerate((lf_p, lf_y)):
            self.alpha[i] += hf[i] + CROSSOVER_RPS * T * (lf - self.alpha[i])
        return self.alpha[0], self.alpha[1]
