"""Thrust-mass estimator, every steering cycle (Sec. 4.2.2, Eq. 4.1-4.12).

    A_thrust = dVx / Ts + A_aero + A_atmo + A_cent                        (4.1)
    A_aero   = S (rho_est V^2 / 2) CA_est(V) / M_{k-1}                     (4.3)
    A_atmo   = A P0 exp(-h / h's) / M_{k-1}                                (4.5)
    A_cent   = L_imu (W_k^2 + W_k W_{k-1} + W_{k-1}^2) / 3                 (4.6, App. C)
    dM       = M_{k-1} A_thrust Ts / (Isp g);  M_k = M_{k-1} - dM           (4.9, 4.10)
    F_est    = A_thrust (M_{k-1} - dM / 2)                                 (4.11, 4.12)

dVx is the sum of the ten IMU x-increments of the cycle; V and h come from navigation (earth-
relative: the estimator has no wind, which is why winds perturb it, Sec. 4.4). W is the
magnitude of the estimated body rate at the steering times.

On the pad the accelerometers sense the pad's reaction, not thrust; until liftoff (navigation
shows the vehicle moving) the estimate follows the stored nominal thrust-time table, which is
what the thesis's initialisation at ignition amounts to.
"""
from __future__ import annotations

from dataclasses import dataclass

from flight_sw import vehicle_model as vm


@dataclass
class ThrustMassEstimate:
    thrust_vac_lbf: float
    mass_slug: float
    a_thrust_fps2: float = 0.0
    a_aero_fps2: float = 0.0
    a_atmo_fps2: float = 0.0
    a_cent_fps2: float = 0.0


class ThrustMassEstimator:
    def __init__(self, steer_period_s: float = 0.1, ca_scale: float = 1.0,
                 pressure_scale: float = 1.0):
        self.Ts = steer_period_s
        self.ca_scale = ca_scale
        self.pressure_scale = pressure_scale
        self.est = ThrustMassEstimate(thrust_vac_lbf=0.0, mass_slug=vm.M0_SLUG)
        self._w_prev = 0.0

    def update(self, dvx_sum_fps: float, speed_fps: float, alt_ft: float, w_rps: float,
               t_s: float, lifted_off: bool) -> ThrustMassEstimate:
        Ts = self.Ts
        m_prev = self.est.mass_slug
        if not lifted_off:
            f = float(_nominal_thrust_at_time(t_s - 0.5 * Ts))
            a_thrust = f / m_prev
            a_aero = a_atmo = a_cent = 0.0
        else:
            rho = vm.density_est(alt_ft, 1.0)
            a_aero = vm.REF_AREA_FT2 * 0.5 * rho * speed_fps ** 2 * vm.ca_est(
                speed_fps, self.ca_scale) / m_prev
            a_atmo = vm.NOZZLE_AREA_FT2 * vm.pressure_est(alt_ft, self.pressure_scale) / m_prev
            l_imu = vm.l_imu_est(m_prev)
            a_cent = l_imu * (w_rps ** 2 + w_rps * self._w_prev + self._w_prev ** 2) / 3.0
            a_thrust = dvx_sum_fps / Ts + a_aero + a_atmo + a_cent
        self._w_prev = w_rps
        dm = m_prev * a_thrust * Ts / (vm.ISP_S * vm.G_FPS2)
        m_new = m_prev - dm
        f_est = a_thrust * (m_prev - 0.5 * dm)
        self.est = ThrustMassEstimate(f_est, m_new, a_thrust, a_aero, a_atmo, a_cent)
        return self.est


def _nominal_thrust_at_time(t_s: float) -> float:
    tab = vm.NOMINAL_THRUST_TABLE
    if t_s <= tab[0, 0] or t_s >= tab[-1, 0]:
        return 0.0
    for i in range(1, tab.shape[0]):
        if t_s <= tab[i, 0]:
            f = (t_s - tab[i - 1, 0]) / (tab[i, 0] - tab[i - 1, 0])
            return tab[i - 1, 1] + f * (tab[i, 1] - tab[i - 1, 1])
    return 0.0
