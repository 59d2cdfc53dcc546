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
shows the vehicle moving, faster than 1 ft/s) the estimate follows the stored nominal
thrust-time table, which is what the thesis's initialisation at ignition amounts to.

By default (``fsw.drag_model = "adaptive"``, Chapter 8 in spirit) the stored drag is scaled by
KD from the drag-scale estimator (drag_estimator.py) that splits the residual between thrust and
drag: A_aero = KD S q CA_est / M. Since KD is a constant of the flight whose estimate sharpens
late, each change of KD also re-evaluates the mass burned so far as if the newest KD had been
used from liftoff: by Eq. 4.9, d(ln M) = -A_thrust Ts / (Isp g), so

    M_k <- M_k exp(-(KD_new - KD_old) J_k),   J_k = sum_j S q_j CA_j Ts / (M_{j-1} Isp g)

(first order in the change, which is exact enough: KD moves by percent, J is about 0.1).

With the adaptive drag model, A_atmo uses the same fine back-pressure table as the drag
estimator's force balance (drag_estimator.pressure_fine): Eq. 4.5's single h's is exact only
at 30 kft and reads ~20-40 psf too high above it, ~0.1 % of thrust that Eq. 4.9 turns into
mass burned, and the two would otherwise disagree about the same residual.

Mass flow (``mass_flow = "midpoint"``, the default): Eq. 4.9 multiplies the acceleration by
M_{k-1}, the mass at the start of the cycle, while Eq. 4.12 credits the cycle's thrust to the
mid-cycle mass M_{k-1} - dM/2. The propellant burned is thrust over Isp g, so with the
Eq. 4.12 thrust, dM = A_thrust (M_{k-1} - dM/2) Ts / (Isp g), i.e.

    dM = M_{k-1} x / (1 + x / 2),   x = A_thrust Ts / (Isp g)

Eq. 4.9 as written overstates every cycle's dM by M x^2 / 2 (about 0.001 slug a cycle, 0.4
slug over the burn): the mass estimate runs low, the predicted burnout (the mass reaching the
table's last point) comes ~25 ms early, the predictor evaluates q that much before the true
burnout, where q falls at ~260 psf/s, and the nominal flight lands 2.7 psf low (-4.2 vs -1.5
psf). ``mass_flow = "thesis"`` keeps Eq. 4.9.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from flight_sw import state as S
from flight_sw import vehicle_model as vm
from flight_sw.drag_estimator import (T_START_S, drag_kg, drag_update, init_drag_state,
                                      pressure_fine)
from flight_sw.wind_dol import NO_WIND, ambient_psf, pressure_at
from links.jit import KERNEL


# The gradient the predictor and the launch maneuver fly (fsw.thrust_trend = "estimated"):
# KG faded in between these magnitudes, above what the filter reads on a level motor (a
# nominal motor launched at 118 deg reads +0.013 to +0.033 in 4-20 s, the kick's alpha in its
# drag model; flown, it raised that flight's max q-alpha 1,893 -> 2,256 deg psf) ...
KG_RESOLUTION = (0.01, 0.03)
# ... and faded out beyond any motor's gradient (the dispersions' 3 sigma is 10 %), where the
# level + gradient model is the wrong one: the sawtooth reads -0.26 to -0.31 through 6-13 s,
# before the filter finds the misfit at 13.5 s.
KG_PLAUSIBLE = (0.15, 0.20)


@njit(**KERNEL)
def _ramp(x, lo, hi):
    return min(1.0, max(0.0, (x - lo) / (hi - lo)))


@njit(**KERNEL)
def flown_trend(kg, misfit):
    """KG as flown (KG_RESOLUTION, KG_PLAUSIBLE): 0 once the model does not fit."""
    if misfit:
        return 0.0
    a = abs(kg)
    return kg * _ramp(a, KG_RESOLUTION[0], KG_RESOLUTION[1]) * (
        1.0 - _ramp(a, KG_PLAUSIBLE[0], KG_PLAUSIBLE[1]))


def init_thrust_mass_state(fs, steer_period_s: float, adaptive_drag: bool,
                           midpoint_mass_flow: bool, **drag_prior) -> None:
    """The estimator's configuration and initial state into ``fs`` (state.TM_*, MASS_EST,
    THRUST_EST, KD_EST, the drag filter's DE_*, ``drag_prior`` the motor's reproducibility
    for init_drag_state: mission.Mission.drag_prior); CA_SCALE and P_SCALE are the state's
    own."""
    fs[S.TM_TS] = steer_period_s
    fs[S.TM_ADAPTIVE] = 1.0 if adaptive_drag else 0.0
    fs[S.TM_MIDPOINT] = 1.0 if midpoint_mass_flow else 0.0
    fs[S.TM_W_PREV] = fs[S.TM_J_DRAG] = 0.0
    fs[S.TM_ACC:S.TM_ACC + 4] = 0.0
    vm.ensure_motor(fs)                         # no motor set: the stored nominal one
    fs[S.MASS_EST], fs[S.THRUST_EST], fs[S.KD_EST] = vm.motor_table(fs)[0, 2], 0.0, 1.0
    init_drag_state(fs, **drag_prior)


@njit(**KERNEL)
def misfit(fs):
    """Has the drag-scale filter found that thrust is not level + gradient (its model check,
    drag_estimator.py)?"""
    return fs[S.DE_FELL_BACK] != 0.0


@njit(**KERNEL)
def thrust_mass_update(fs, wtab, dvx_sum_fps, speed_fps, alt_ft, w_rps, t_s, lifted_off):
    """One steering cycle: MASS_EST, THRUST_EST and KD_EST of ``fs`` from the cycle's dVx sum,
    speed, altitude and body-rate magnitude (the module's equations). The ambient pressure
    on the nozzle's exit is the day's sounding's where ``wtab`` carries one
    (wind_dol.pressure_at), else the stored model's."""
    Ts = fs[S.TM_TS]
    m_prev = fs[S.MASS_EST]
    isp_g = fs[S.MOTOR_ISP] * vm.G_FPS2
    if not lifted_off:
        f = _thrust_at_time(vm.motor_table(fs), t_s - 0.5 * Ts)
        a_thrust = f / m_prev
        a_aero = a_atmo = a_cent = 0.0
    else:
        rho = vm.density_est(alt_ft, 1.0)
        drag_lbf = vm.REF_AREA_FT2 * 0.5 * rho * (speed_fps * speed_fps) * vm.ca_est(
            speed_fps, fs[S.CA_SCALE])
        l_imu = vm.l_imu_est(m_prev)
        w_prev = fs[S.TM_W_PREV]
        a_cent = l_imu * (w_rps * w_rps + w_rps * w_prev + w_prev * w_prev) / 3.0
        if fs[S.TM_ADAPTIVE] != 0.0:
            p_atmo_lbf = vm.NOZZLE_AREA_FT2 * pressure_at(wtab, alt_ft,
                                                          pressure_fine(alt_ft, fs[S.P_SCALE]))
            m_prev = _adapt_drag(fs, dvx_sum_fps / Ts + p_atmo_lbf / m_prev + a_cent,
                                 m_prev, drag_lbf, t_s)
        else:
            p_atmo_lbf = vm.NOZZLE_AREA_FT2 * ambient_psf(wtab, alt_ft, fs[S.P_SCALE])
        a_atmo = p_atmo_lbf / m_prev          # at the mass re-evaluated with the newest KD
        a_aero = fs[S.KD_EST] * drag_lbf / m_prev
        a_thrust = dvx_sum_fps / Ts + a_aero + a_atmo + a_cent
        fs[S.TM_J_DRAG] += drag_lbf / m_prev * Ts / isp_g
    fs[S.TM_W_PREV] = w_rps
    x = a_thrust * Ts / isp_g
    # midpoint: dM = F_est Ts / (Isp g) with F_est = A_thrust (M_{k-1} - dM/2) (Eq. 4.12)
    if fs[S.TM_MIDPOINT] != 0.0:
        dm = m_prev * x / (1.0 + 0.5 * x)
    else:
        dm = m_prev * x                                                    # Eq. 4.9
    fs[S.MASS_EST] = m_prev - dm
    fs[S.THRUST_EST] = a_thrust * (m_prev - 0.5 * dm)
    fs[S.TM_ACC], fs[S.TM_ACC + 1] = a_thrust, a_aero
    fs[S.TM_ACC + 2], fs[S.TM_ACC + 3] = a_atmo, a_cent


@njit(**KERNEL)
def _adapt_drag(fs, a_net_fps2, m_prev, drag_lbf, t_s):
    """Update KD from this cycle's net axial force; returns M_{k-1} re-evaluated with it.

    Not in tailoff: there the stored thrust-vs-mass shape (a linear ramp in time) is the
    least trustworthy, and steering is over anyway (alpha_c = 0, Sec. 2.5.1)."""
    motor = vm.motor_table(fs)
    if t_s < T_START_S or m_prev < motor[motor.shape[0] - 2, 2]:
        return m_prev
    kd_new = drag_update(fs, m_prev * a_net_fps2, m_prev, drag_lbf, t_s)
    m_prev *= math.exp(-(kd_new - fs[S.KD_EST]) * fs[S.TM_J_DRAG])
    fs[S.KD_EST] = kd_new
    return m_prev


@njit(**KERNEL)
def _thrust_at_time(tab, t_s):
    if t_s <= tab[0, 0] or t_s >= tab[-1, 0]:
        return 0.0
    for i in range(1, tab.shape[0]):
        if t_s <= tab[i, 0]:
            f = (t_s - tab[i - 1, 0]) / (tab[i, 0] - tab[i - 1, 0])
            return tab[i - 1, 1] + f * (tab[i, 1] - tab[i - 1, 1])
    return 0.0


@dataclass
class ThrustMassEstimate:
    thrust_vac_lbf: float
    mass_slug: float
    a_thrust_fps2: float = 0.0
    a_aero_fps2: float = 0.0
    a_atmo_fps2: float = 0.0
    a_cent_fps2: float = 0.0
    kd: float = 1.0                   # factor on the stored drag (1 unless adaptive)
    kg: float = 0.0                   # thrust gradient KG (Eq. A.8; 0 unless adaptive and fit)
    misfit: bool = False              # the drag filter found thrust not level + gradient

    @property
    def trend(self) -> float:
        """KG as flown (flown_trend)."""
        return float(flown_trend(self.kg, self.misfit))


class ThrustMassEstimator:
    """The estimator on a state vector of its own, for analysis and tests: the flight software
    runs ``thrust_mass_update`` on its state's slots inside the steering cycle (core.py)."""

    def __init__(self, steer_period_s: float = 0.1, ca_scale: float = 1.0,
                 pressure_scale: float = 1.0, adaptive_drag: bool = False,
                 midpoint_mass_flow: bool = False):
        self.fs = fs = S.new_state()
        fs[S.CA_SCALE], fs[S.P_SCALE] = ca_scale, pressure_scale
        init_thrust_mass_state(fs, steer_period_s, adaptive_drag, midpoint_mass_flow)
        self.est = self._estimate()

    def update(self, dvx_sum_fps: float, speed_fps: float, alt_ft: float, w_rps: float,
               t_s: float, lifted_off: bool) -> ThrustMassEstimate:
        thrust_mass_update(self.fs, NO_WIND, dvx_sum_fps, speed_fps, alt_ft, w_rps, t_s,
                           lifted_off)
        self.est = self._estimate()
        return self.est

    def _estimate(self) -> ThrustMassEstimate:
        fs = self.fs
        acc = fs[S.TM_ACC:S.TM_ACC + 4].tolist()
        return ThrustMassEstimate(float(fs[S.THRUST_EST]), float(fs[S.MASS_EST]), *acc,
                                  float(fs[S.KD_EST]),
                                  float(drag_kg(fs)), bool(misfit(fs)))
