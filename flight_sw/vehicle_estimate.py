"""Per-cycle vehicle parameters the estimators and control laws share, from the estimates.

Everything here is computed from the flight software's own functionalizations
(vehicle_model.py) at the estimated mass, thrust, speed and altitude; nothing from the plant.
The cycle kernel ``vehicle_cycle`` writes them into the cycle values (state.V_*);
``VehicleEstimate`` is the same numbers as an object, for the Python side (the
stability analysis, tests).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from flight_sw import state as S
from flight_sw import vehicle_model as vm
from links.jit import KERNEL


@njit(**KERNEL)
def vehicle_cycle(mass_slug, thrust_vac_lbf, speed_fps, alt_ft, ca_scale, ambient_psf, cv):
    """The cycle's vehicle estimate into ``cv``; ``ambient_psf`` the pressure on the nozzle's
    exit (the stored model's, or the day's sounding's: core.estimate_cycle)."""
    rho = vm.density_est(alt_ft, 1.0)
    mach = vm.mach_est(speed_fps, alt_ft)
    xcg = vm.xcg_est(mass_slug)
    cv[S.V_MASS] = mass_slug
    cv[S.V_FVAC] = thrust_vac_lbf
    cv[S.V_F] = max(thrust_vac_lbf - ambient_psf * vm.NOZZLE_AREA_FT2, 0.0)   # Eq. B.5
    cv[S.V_QBAR] = 0.5 * rho * speed_fps * speed_fps
    cv[S.V_MACH] = mach
    cv[S.V_CNA] = vm.cn_alpha_est(mach)
    cv[S.V_CA] = vm.ca_est(speed_fps, ca_scale)
    cv[S.V_LCP] = vm.xcp_est(mach) - xcg
    cv[S.V_LCG] = xcg
    cv[S.V_LIMU] = vm.X_IMU_FT - xcg
    cv[S.V_INERTIA] = vm.inertia_est(mass_slug)


@njit(**KERNEL, inline='always')
def m_alpha(cv):
    """Aerodynamic pitching moment per rad of alpha, lbf ft (destabilizing, > 0)."""
    return cv[S.V_QBAR] * vm.REF_AREA_FT2 * cv[S.V_CNA] * cv[S.V_LCP]


@njit(**KERNEL, inline='always')
def m_delta(cv):
    """Control moment per rad of nozzle deflection, lbf ft."""
    return cv[S.V_F] * cv[S.V_LCG]


@dataclass(frozen=True, slots=True)
class VehicleEstimate:
    mass_slug: float
    thrust_vac_lbf: float
    thrust_lbf: float          # F' = F - p A (Eq. B.5)
    qbar_psf: float            # from the drag speed and estimated density
    mach: float
    cn_alpha: float
    ca: float
    l_cp_ft: float             # CP ahead of CG (> 0: statically unstable)
    l_cg_ft: float             # CG ahead of the nozzle hinge
    l_imu_ft: float            # IMU ahead of the CG
    inertia_slug_ft2: float

    @classmethod
    def from_cycle(cls, cv: np.ndarray) -> "VehicleEstimate":
        return cls(*cv[S.V_MASS:S.V_INERTIA + 1].tolist())

    @property
    def m_alpha(self) -> float:
        return self.qbar_psf * vm.REF_AREA_FT2 * self.cn_alpha * self.l_cp_ft

    @property
    def m_delta(self) -> float:
        return self.thrust_lbf * self.l_cg_ft


def estimate_vehicle(mass_slug: float, thrust_vac_lbf: float, speed_fps: float, alt_ft: float,
                     ca_scale: float = 1.0, pressure_scale: float = 1.0) -> VehicleEstimate:
    cv = S.new_cycle_values()
    vehicle_cycle(mass_slug, thrust_vac_lbf, speed_fps, alt_ft, ca_scale,
                  vm.pressure_est(alt_ft, pressure_scale), cv)
    return VehicleEstimate.from_cycle(cv)
