"""Flight summaries: the numbers the thesis tabulates, from the recorded histories.

Q_err = q at burnout - Q_desired; max q-alpha and its time; burnout state; thrust and mass
estimation errors for t > 16 s (Table 4-2), up to the start of tailoff, where a percentage of
a vanishing thrust stops meaning anything.
"""
from __future__ import annotations

import math

import numpy as np

from links.messages import FRAME_S, STEERING_DIVIDER
from rt_sim.plant import kernel as plant


EST_WINDOW_START_S = 16.0


def interp_at(times: np.ndarray, values: np.ndarray, t: float) -> float:
    return float(np.interp(t, times, values))


def signed_max(err: np.ndarray) -> float:
    if err.size == 0:
        return math.nan
    return float(err[int(np.argmax(np.abs(err)))])


def flight_summary(times_s: np.ndarray, truth: np.ndarray, fsw_t_s: np.ndarray,
                   thrust_est: np.ndarray, mass_est: np.ndarray, t_burnout_s: float,
                   t_tailoff_s: float, q_desired_psf: float) -> dict:
    """``truth`` rows are stamped ``times_s``; estimator columns are stamped ``fsw_t_s``."""
    flown = times_s <= t_burnout_s + 1e-9
    qa = truth[flown, plant.T_QALPHA]
    i_max = int(np.argmax(qa))
    q_bo = interp_at(times_s, truth[:, plant.T_QBAR], t_burnout_s)
    out = {
        "q_burnout_psf": q_bo,
        "q_err_psf": q_bo - q_desired_psf,
        "max_qalpha_deg_psf": float(qa[i_max]),
        "t_max_qalpha_s": float(times_s[flown][i_max]),
        "t_burnout_s": float(t_burnout_s),
        "alt_burnout_ft": interp_at(times_s, truth[:, plant.T_ALT], t_burnout_s),
        "v_burnout_fps": interp_at(times_s, truth[:, plant.T_VEL], t_burnout_s),
        "gamma_burnout_deg": math.degrees(interp_at(times_s, truth[:, plant.T_GAMMA], t_burnout_s)),
        "downrange_burnout_ft": interp_at(times_s, truth[:, plant.T_DOWNRANGE], t_burnout_s),
        "max_qbar_psf": float(np.max(truth[flown, plant.T_QBAR])),
    }
    _t, ef, em = estimate_errors(fsw_t_s, thrust_est, mass_est, times_s, truth, t_tailoff_s,
                                 EST_WINDOW_START_S)
    out["thrust_est_max_err_pct"] = signed_max(ef)
    out["mass_est_max_err_pct"] = signed_max(em)
    return out


def estimate_errors(fsw_t_s: np.ndarray, thrust_est: np.ndarray, mass_est: np.ndarray,
                    truth_t_s: np.ndarray, truth: np.ndarray, t_tailoff_s: float,
                    t_start_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """THE thrust and mass estimate error metric, %: (t, thrust, mass) at each update in
    (``t_start_s``, ``t_tailoff_s``). The summary, the campaign's Table 4-2 and the recording's
    error plot use it with their own start.

    Estimates are updated every steering cycle and describe the cycle just ended: the thrust
    is its mean (compared with truth half a cycle earlier), the mass its end value. Between
    updates they are held, so only the update instants are compared."""
    frame = np.round(fsw_t_s / FRAME_S).astype(np.int64)
    win = (frame % STEERING_DIVIDER == 0) & (fsw_t_s > t_start_s) & (fsw_t_s < t_tailoff_s)
    t_w = fsw_t_s[win]
    f_true = np.interp(t_w - 0.5 * STEERING_DIVIDER * FRAME_S, truth_t_s, truth[:, plant.T_FVAC])
    m_true = np.interp(t_w, truth_t_s, truth[:, plant.T_MASS])
    return (t_w, 100.0 * (thrust_est[win] - f_true) / f_true,
            100.0 * (mass_est[win] - m_true) / m_true)
