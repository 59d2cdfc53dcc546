"""Body-rate estimator: complementary filter at 4 rad/s, pitch and yaw (Sec. 1.3, 6.1 item 4).

Low frequencies: the attitude-change rate, delta-theta / T. It is the mean rate over the last
cycle, i.e. the rate half a cycle ago, so it is compared with the estimate propagated to that
instant. High frequencies: angular acceleration from the measured nozzle deflection and the
angle-of-attack estimate through the moment model, (M_alpha alpha + M_delta delta) / I.
State: state.RATE, state.ACC, and state.ACC_PREV, the cycle before's (the alpha estimator
averages the two over the frame).
"""
from __future__ import annotations

from numba import njit

from flight_sw import state as S
from links.jit import KERNEL

CROSSOVER_RPS = 4.0


@njit(**KERNEL)
def rate_update(fs, T, dtheta_pitch, dtheta_yaw, nozzle_pitch, nozzle_yaw, m_alpha, m_delta,
                inertia):
    """One cycle; uses the alpha estimate of the previous cycle (state.ALPHA)."""
    for i in range(2):
        meas = (dtheta_pitch if i == 0 else dtheta_yaw) / T
        nozzle = nozzle_pitch if i == 0 else nozzle_yaw
        acc = (m_alpha * fs[S.ALPHA + i] + m_delta * nozzle) / inertia
        mid = fs[S.RATE + i] + 0.5 * T * acc
        # propagate with the model, pull toward the measurement at the crossover
        fs[S.RATE + i] += T * acc + CROSSOVER_RPS * T * (meas - mid)
        fs[S.ACC_PREV + i] = fs[S.ACC + i]
        fs[S.ACC + i] = acc
