"""Per-cycle vehicle parameters the estimators and control laws share, from the estimates.

Everything here is computed from the flight software's own functionalizations
(vehicle_model.py) at the estimated mass, thrust, speed and altitude; nothing from the plant.
"""
from __future__ import annotations

from dataclasses import dataclass

from flight_sw import vehicle_model as vm


@dataclass(frozen=True, slots=True)
class VehicleEstimate:
    mass_slug: float
    thrust_vac_lbf: float
    thrust_lbf: float          # F' = F - p A (Eq. B.5)
    qbar_psf: float            # from earth-relative speed and estimated density
    mach: float
    cn_alpha: float
    ca: float
    l_cp_ft: float             # CP ahead of CG (> 0: statically unstable)
    l_cg_ft: float             # CG ahead of the nozzle hinge
    l_imu_ft: float            # IMU ahead of the CG
    inertia_slug_ft2: float

    @property
    def m_alpha(self) -> float:
        """Aerodynamic pitching moment per rad of alpha, lbf ft (destabilizing, > 0)."""
        return self.qbar_psf * vm.REF_AREA_FT2 * self.cn_alpha * self.l_cp_ft

    @property
    def m_delta(self) -> float:
        """Control moment per rad of nozzle deflection, lbf ft."""
        return self.thrust_lbf * self.l_cg_ft


def estimate_vehicle(mass_slug: float, thrust_vac_lbf: float, speed_fps: float, alt_ft: float,
                     ca_scale: float = 1.0, pressure_scale: float = 1.0) -> VehicleEstimate:
    rho = vm.density_est(alt_ft, 1.0)
    qbar = 0.5 * rho * speed_fps * speed_fps
    mach = vm.mach_est(speed_fps, alt_ft)
    xcg = vm.xcg_est(mass_slug)
    thrust = max(thrust_vac_lbf - vm.pressure_est(alt_ft, pressure_scale) * vm.NOZZLE_AREA_FT2, 0.0)
    return VehicleEstimate(
        mass_slug=mass_slug, thrust_vac_lbf=thrust_vac_lbf, thrust_lbf=thrust, qbar_psf=qbar,
        mach=mach, cn_alpha=vm.cn_alpha_est(mach), ca=float(vm.ca_est(speed_fps, ca_scale)),
        l_cp_ft=vm.xcp_est(mach) - xcg, l_cg_ft=xcg, l_imu_ft=vm.X_IMU_FT - xcg,
        inertia_slug_ft2=vm.inertia_est(mass_slug))
