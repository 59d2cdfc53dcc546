"""Angle-of-attack command from the flight path angle error (Sec. 3.5-3.7, Eq. 3.19-3.22, D.17).

    E = gamma_c - gamma;  E_int += E Ts;  alpha_c = K'_st K_st (E + K_int E_int)
    K'_st = m V / [q S (CN_alpha - CA) + F' + q S CN_alpha l_cp / l_cg]          (D.15-D.17)

K'_st turns a wanted gamma rate into the alpha that produces it, so the steering loop keeps the
same dynamics (K_st = 0.5 /s) all along the boost. |q alpha_c| is limited to 10,000 deg psf;
once the sounding check has corrected the sounding (sounding_check.py), |alpha_c| also to what
a quarter of the nozzle's travel trims (TRIM_FRACTION, state.AC_TRIM): the airframe is
statically unstable, and a command the nozzle must hold near its stop leaves it nothing to
stop the rotation with.
K_st ramps from zero to its value over the first second of steering (Sec. 3.6), and alpha_c is
zero for the last 3 s before burnout and through tailoff (Sec. 2.5.1, 6.4): a step, or with
``fade_s`` (fsw.transitions = "bumpless") a linear fade over the fade_s before. Sideslip
command 0.
"""
from __future__ import annotations

import dataclasses
import math

from numba import njit

from flight_sw import state as S
from flight_sw.control import NOZZLE_LIMIT_RAD
from flight_sw.vehicle_estimate import m_alpha, m_delta
from flight_sw.vehicle_model import REF_AREA_FT2
from links.jit import KERNEL

K_ST = 0.5          # 1/s
K_INT = 0.5         # 1/s
RAMP_S = 1.0        # steering-gain ramp after the launch maneuver
T_GO_ZERO_S = 3.0   # the thesis's (Sec. 6.4: alpha near zero at staging); with relief,
                    # fsw.terminal_s_relieved
FADE_S = 1.0        # the bumpless fade into the terminal phase
# |alpha_c| <= TRIM_FRACTION delta_max M_delta / M_alpha (vehicle_estimate.py): the nozzle
# trimming at most a quarter of its travel. The program's set's commands trim up to 17 %
# (seed 11, 300 runs). After a sounding the flight found reversed the steering asked 11 deg
# at q 700 psf, 35 %, and with the 90 % motor the vehicle tumbled (Q_err +650 psf, 108,761 deg
# psf); capped, it lands within 1 psf (docs/gnc.md, "A wrong sounding, checked in flight").
TRIM_FRACTION = 0.25


@njit(**KERNEL)
def k_prime_st(qbar_psf, cn_alpha, ca, thrust_lbf, l_cp_ft, l_cg_ft, mass_slug, speed_fps):
    """Eq. D.17: alpha per unit gamma rate, s (``thrust_lbf``: F' = F - p A, Eq. B.5)."""
    qs = qbar_psf * REF_AREA_FT2
    denom = qs * (cn_alpha - ca) + thrust_lbf + qs * cn_alpha * l_cp_ft / l_cg_ft
    return mass_slug * speed_fps / max(denom, 1.0)


def init_alpha_command_state(fs, kst_scale: float = 1.0, qalpha_limit_deg_psf: float = 10_000.0,
                             t_start_s: float = 12.0, fade_s: float = 0.0,
                             t_go_zero_s: float = T_GO_ZERO_S) -> None:
    """The command's configuration and initial state into ``fs`` (state.AC_*)."""
    fs[S.AC_KST_SCALE], fs[S.AC_QA_LIMIT] = kst_scale, qalpha_limit_deg_psf
    fs[S.AC_T_GO_ZERO] = t_go_zero_s
    fs[S.AC_QA_NOW] = qalpha_limit_deg_psf
    fs[S.AC_T_START], fs[S.AC_FADE] = t_start_s, fade_s
    fs[S.AC_E_INT] = fs[S.AC_LAST_ERR] = fs[S.AC_LAST_KP] = fs[S.AC_LIMITED] = 0.0
    fs[S.AC_TRIM] = 0.0


@njit(**KERNEL)
def alpha_command_step(fs, cv, t_s, gamma_c, gamma, speed_fps, t_go_s, in_tailoff, Ts):
    """One steering cycle: alpha_c, rad, from the vehicle estimate in ``cv`` (state.V_*)."""
    e = gamma_c - gamma
    fs[S.AC_LAST_ERR] = e
    t_go_zero = fs[S.AC_T_GO_ZERO]
    if in_tailoff or t_go_s < t_go_zero:
        fs[S.AC_LIMITED] = 0.0
        return 0.0
    ramp = min(max((t_s - fs[S.AC_T_START]) / RAMP_S, 0.0), 1.0)
    fade_s = fs[S.AC_FADE]
    fade = min((t_go_s - t_go_zero) / fade_s, 1.0) if fade_s > 0.0 else 1.0
    qbar = cv[S.V_QBAR]
    kp = k_prime_st(qbar, cv[S.V_CNA], cv[S.V_CA], cv[S.V_F], cv[S.V_LCP], cv[S.V_LCG],
                    cv[S.V_MASS], speed_fps)
    fs[S.AC_LAST_KP] = kp
    gain = ramp * kp * K_ST * fs[S.AC_KST_SCALE]
    lim = math.radians(fs[S.AC_QA_NOW] / max(qbar, 1.0))
    if fs[S.AC_TRIM] > 0.0:
        m_a = m_alpha(cv)                                          # destabilizing: > 0
        if m_a > 0.0:
            lim = min(lim, fs[S.AC_TRIM] * NOZZLE_LIMIT_RAD * m_delta(cv) / m_a)
    e_int = fs[S.AC_E_INT] + e * Ts
    alpha_c = gain * (e + K_INT * e_int)
    limited = abs(alpha_c) > lim
    fs[S.AC_LIMITED] = 1.0 if limited else 0.0
    # Integrate only while the command is free, or when the error unwinds the integral:
    # an integral wound up against the q-alpha limit later drives alpha the wrong way.
    if not limited or e * fs[S.AC_E_INT] < 0.0:
        fs[S.AC_E_INT] = e_int
    return fade * max(-lim, min(lim, alpha_c))


class AlphaCommand:
    """The command on a state vector of its own, for analysis and tests: the flight software
    runs ``alpha_command_step`` on its state's slots inside the steering cycle (core.py)."""

    def __init__(self, kst_scale: float = 1.0, qalpha_limit_deg_psf: float = 10_000.0,
                 t_start_s: float = 12.0, fade_s: float = 0.0):
        self.fs = S.new_state()
        init_alpha_command_state(self.fs, kst_scale, qalpha_limit_deg_psf, t_start_s, fade_s)
        self._cv = S.new_cycle_values()

    def step(self, t_s: float, gamma_c: float, gamma: float, veh, speed_fps: float,
             t_go_s: float, in_tailoff: bool, Ts: float = 0.1) -> float:
        """``veh``: a vehicle_estimate.VehicleEstimate."""
        self._cv[S.V_MASS:S.V_INERTIA + 1] = dataclasses.astuple(veh)
        return float(alpha_command_step(self.fs, self._cv, t_s, gamma_c, gamma, speed_fps,
                                        t_go_s, in_tailoff, Ts))

    @property
    def e_int(self) -> float:
        return float(self.fs[S.AC_E_INT])

    @property
    def limited(self) -> bool:
        return bool(self.fs[S.AC_LIMITED])
