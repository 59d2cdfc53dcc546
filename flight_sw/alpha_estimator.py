"""Angle-of-attack estimator: complementary filter at 4 rad/s, pitch and yaw (Sec. 6.1 item 5);
with load relief its crossover rises with q (XOVER_Q_PSF below).

Low frequencies: the aerodynamic normal force the accelerometers see. At the CG, normal
specific force a_n = (F' delta - q S CN_alpha alpha) / m (pitch, body z down), so
alpha_lf = (F' delta - m a_n) / (q S CN_alpha); the IMU's reading is moved to the CG with the
estimated angular acceleration times L_imu, averaged over the frame as the IMU's delta-v is
(the mean of this cycle's and the last). This is the *air-relative* angle of attack, the one
that loads the vehicle. While q is too low for that ratio to mean anything (the pad, the first
seconds), the low-frequency input is the earth-relative theta - gamma from navigation.
High frequencies: alpha' = theta' - gamma', from delta-theta and the navigation velocity.

Yaw uses the same filter on alpha_y = -beta, positive with the nose right of the velocity.
State: state.ALPHA, PATH, HAVE_PATH, ALPHA_LF; it reads the rate estimator's ACC and ACC_PREV.
"""
from __future__ import annotations

from numba import njit

from flight_sw import state as S
from flight_sw.navigation import wrap_pi
from flight_sw.vehicle_model import REF_AREA_FT2
from links.jit import KERNEL

CROSSOVER_RPS = 4.0
MIN_QBAR_PSF = 40.0       # below this the normal-force route is mostly noise and model error
# With load relief the crossover rises with q: the thesis's 4 rad/s up to XOVER_Q_PSF, then
# in proportion to q, up to fs[AE_XOVER_SCALE] times it (fsw.crossover_scale_relieved: 32
# rad/s from 3,000 psf). The normal-force route sees the air-relative alpha a shear or a gust
# makes at once; the filter passes it with the lag of its crossover, and what loads the
# vehicle is that alpha times q. The route's model errors (the nozzle's force and the lever
# arm over q S CN_alpha) are the larger the lower q, so the crossover follows q. Its limit
# was the lever arm's timing: moved to the CG with the angular acceleration of the frame's
# end, not its mean, the route set the nozzle chattering at its rate limit from 8 rad/s on
# (docs/gnc.md, "The alpha estimate at the accelerometer's speed").
XOVER_Q_PSF = 375.0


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
        # the frame's mean angular acceleration: delta-v is the frame's integral
        a_z = dv_z / T + 0.5 * (fs[S.ACC] + fs[S.ACC_PREV]) * cv[S.V_LIMU]
        a_y = dv_y / T - 0.5 * (fs[S.ACC + 1] + fs[S.ACC_PREV + 1]) * cv[S.V_LIMU]
        lf_p = (cv[S.V_F] * nozzle_pitch - cv[S.V_MASS] * a_z) / qsc
        lf_y = (cv[S.V_MASS] * a_y + cv[S.V_F] * nozzle_yaw) / qsc
    else:
        lf_p = wrap_pi(theta - gamma)
        lf_y = wrap_pi(psi - chi)
    fs[S.ALPHA_LF] = lf_p
    fs[S.ALPHA_LF + 1] = lf_y
    w = CROSSOVER_RPS
    if fs[S.AE_XOVER_SCALE] > 1.0:
        w *= min(max(qbar / XOVER_Q_PSF, 1.0), fs[S.AE_XOVER_SCALE])
    fs[S.ALPHA] += (dtheta_pitch - dgam) + w * T * (lf_p - fs[S.ALPHA])
    fs[S.ALPHA + 1] += (dtheta_yaw - dchi) + w * T * (lf_y - fs[S.ALPHA + 1])
