"""Angle-of-attack command from the flight path angle error (Sec. 3.5-3.7, Eq. 3.19-3.22, D.17).

    E = gamma_c - gamma;  E_int += E Ts;  alpha_c = K'_st K_st (E + K_int E_int)
    K'_st = m V / [q S (CN_alpha - CA) + F' + q S CN_alpha l_cp / l_cg]          (D.15-D.17)

K'_st turns a wanted gamma rate into the alpha that produces it, so the steering loop keeps the
same dynamics (K_st = 0.5 /s) all along the boost. |q alpha_c| is limited to 10,000 deg psf.
K_st ramps from zero to its value over the first second of steering (Sec. 3.6), and alpha_c is
zero for the last 3 s before burnout and through tailoff (Sec. 2.5.1, 6.4): a step, or with
``fade_s`` (fsw.transitions = "bumpless") a linear fade over the fade_s before. Sideslip
command 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from flight_sw.vehicle_model import REF_AREA_FT2

K_ST = 0.5          # 1/s
K_INT = 0.5         # 1/s
RAMP_S = 1.0        # steering-gain ramp after the launch maneuver
T_GO_ZERO_S = 3.0
FADE_S = 1.0        # the bumpless fade into the terminal phase


def k_prime_st(veh, speed_fps: float) -> float:
    """Eq. D.17: alpha per unit gamma rate, s."""
    qs = veh.qbar_psf * REF_AREA_FT2
    denom = qs * (veh.cn_alpha - veh.ca) + veh.thrust_lbf + qs * veh.cn_alpha * veh.l_cp_ft / veh.l_cg_ft
    return veh.mass_slug * speed_fps / max(denom, 1.0)


@dataclass
class AlphaCommand:
    kst_scale: float = 1.0
    qalpha_limit_deg_psf: float = 10_000.0
    t_start_s: float = 12.0
    fade_s: float = 0.0
    e_int: float = 0.0
    last_error: float = 0.0
    last_kprime: float = 0.0
    limited: bool = False

    def step(self, t_s: float, gamma_c: float, gamma: float, veh, speed_fps: float,
             t_go_s: float, in_tailoff: bool, Ts: float = 0.1) -> float:
        e = gamma_c - gamma
        self.last_error = e
        if in_tailoff or t_go_s < T_GO_ZERO_S:
            self.limited = False
            return 0.0
        ramp = min(max((t_s - self.t_start_s) / RAMP_S, 0.0), 1.0)
        fade = min((t_go_s - T_GO_ZERO_S) / self.fade_s, 1.0) if self.fade_s > 0.0 else 1.0
        kp = k_prime_st(veh, speed_fps)
        self.last_kprime = kp
        gain = ramp * kp * K_ST * self.kst_scale
        lim = math.radians(self.qalpha_limit_deg_psf / max(veh.qbar_psf, 1.0))
        e_int = self.e_int + e * Ts
        alpha_c = gain * (e + K_INT * e_int)
        self.limited = abs(alpha_c) > lim
        # Integrate only while the command is free, or when the error unwinds the integral:
        # an integral wound up against the q-alpha limit later drives alpha the wrong way.
        if not self.limited or e * self.e_int < 0.0:
            self.e_int = e_int
        return fade * max(-lim, min(lim, alpha_c))
