"""Angle-of-attack estimator: complementary filter at 4 rad/s, pitch and yaw (Sec. 6.1 item 5).

Low frequencies: the aerodynamic normal force the accelerometers see. At the CG, normal
specific force a_n = (F' delta - q S CN_alpha alpha) / m (pitch, body z down), so
alpha_lf = (F' delta - m a_n) / (q S CN_alpha); the IMU's reading is moved to the CG with the
estimated angular acceleration times L_imu. This is the *air-relative* angle of attack, the one
that loads the vehicle. While q is too low for that ratio to mean anything (the pad, the first
seconds), the low-frequency input is the earth-relative theta - gamma from navigation.
High frequencies: alpha' = theta' - gamma', from delta-theta and the navigation velocity.

Yaw uses the same filter on alpha_y = -beta, positive with the nose right of the velocity.
State: state.ALPHA, PATH, HAVE_PATH, ALPHA_LF.
"""
from __future__ import annotations

from numba import njit

from flight_sw import state as S
from flight_sw.navigation import wrap_pi
from flight_sw.vehicle_model import REF_AREA_FT2
from links.jit import KERNEL

CROSSOVER_RPS = 4.0
MIN_QBAR_PSF = 40.0       # below this the normal-force route is mostly noise and model error


@njit(**KERNEL)
def alpha_update(fs, cv, T, dtheta_pitch, dtheta_yaw, dv_y, dv_z, nozzle_pitch, nozzle_yaw):
    """One cycle, after the rate estimator (its angular accelerations move the IMU's reading
    to the CG); navigation angles and the vehicle estimate come from the cycle values."""
    theta, psi = cv[S.C_THETA], cv[S.C_PSI]
    gamma, chi = cv[S.C_GAMMA], cv[S.C_CHI]
    if fs[S.HAVE_PATH] == 0.0:
        fs[S.ALPHA] = wrap_pi(theta - gamma)
        fs[S.ALPHA + 1] = wrap_pi(psi - chi)
        fs[S.PATH] = gamma
        fs[S.PATH + 1] = chi
        fs[S.HAVE_PATH] = 1.0
    dgam = wrap_pi(gamma - fs[S.PATH])
    dchi = wrap_pi(chi - fs[S.PATH + 1])
    fs[S.PATH] = gamma
    fs[S.PATH + 1] = chi
    qbar = cv[S.V_QBAR]
    qsc = qbar * REF_AREA_FT2 * cv[S.V_CNA]
    if qbar >= MIN_QBAR_PSF and qsc > 0.0:
        # normal specific force at the CG (tangential lever-arm term removed)
        a_z = dv_z / T + fs[S.ACC] * cv[S.V_LIMU]
        a_y = dv_y / T - fs[S.ACC + 1] * cv[S.V_LIMU]
        lf_p = (cv[S.V_F] * nozzle_pitch - cv[S.V_MASS] * a_z) / qsc
        lf_y = (cv[S.V_MASS] * a_y + cv[S.V_F] * nozzle_yaw) / qsc
    else:
        lf_p = wrap_pi(theta - gamma)
        lf_y = wrap_pi(psi - chi)
    fs[S.ALPHA_LF] = lf_p
    fs[S.ALPHA_LF + 1] = lf_y
    fs[S.ALPHA] += (dtheta_pitch - dgam) + CROSSOVER_RPS * T * (lf_p - fs[S.ALPHA])
    fs[S.ALPHA + 1] += (dtheta_yaw - dchi) + CROSSOVER_RPS * T * (lf_y - fs[S.ALPHA + 1])
