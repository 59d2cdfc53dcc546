"""The thrust and mass estimate errors, %, at each steering update: the one definition of the
metric (``estimate_errors``), and the signals the recorder derives with it
(``/fsw/estimate/error_pct``, from ``RECORDED_FROM_S``)."""
from __future__ import annotations

import numpy as np
import rerun as rr

from links.messages import FRAME_S, STEER_PERIOD_S, STEERING_DIVIDER
from links.rr_log import declare_series, frames_of, ns_of, send_rows
from rt_sim.plant import kernel as P
from rt_sim.record.entities import ERROR_GROUP

RECORDED_FROM_S = 1.0             # the recording's error plot: from 1 s, past the launch transient


def estimate_errors(fsw_t_s: np.ndarray, thrust_est: np.ndarray, mass_est: np.ndarray,
                    truth_t_s: np.ndarray, truth: np.ndarray, t_tailoff_s: float,
                    t_start_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """THE thrust and mass estimate error metric, %: (t, thrust, mass) at each update in
    (``t_start_s``, ``t_tailoff_s``). The summary (rt_sim/run/metrics.py), the campaign's
    Table 4-2 and the recording's error plot use it with their own start; it is defined here,
    with its lowest user, the recorder.

    Estimates are updated every steering cycle and describe the cycle just ended: the thrust
    is its mean (compared with truth half a cycle earlier), the mass its end value. Between
    updates they are held, so only the update instants are compared."""
    frame = np.round(fsw_t_s / FRAME_S).astype(np.int64)
    win = (frame % STEERING_DIVIDER == 0) & (fsw_t_s > t_start_s) & (fsw_t_s < t_tailoff_s)
    t_w = fsw_t_s[win]
    f_true = np.interp(t_w - 0.5 * STEER_PERIOD_S, truth_t_s, truth[:, P.T_FVAC])
    m_true = np.interp(t_w, truth_t_s, truth[:, P.T_MASS])
    return (t_w, 100.0 * (thrust_est[win] - f_true) / f_true,
            100.0 * (mass_est[win] - m_true) / m_true)


def recorded_estimate_errors(record) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, thrust %, mass %) of a ``FlightRecord`` from RECORDED_FROM_S to the start of tailoff,
    as its recording plots them; empty without the flight software's estimates."""
    if "thrust_est_lbf" not in record.fsw:
        return np.empty(0), np.empty(0), np.empty(0)
    return estimate_errors(np.asarray(record.fsw_t_s), np.asarray(record.fsw["thrust_est_lbf"]),
                           np.asarray(record.fsw["mass_est_slug"]), record.truth_t_s,
                           record.truth, float(record.model.thrust_tab[-2, 0]), RECORDED_FROM_S)


def log_estimate_errors(rec: rr.RecordingStream, record) -> None:
    t, f_err, m_err = recorded_estimate_errors(record)
    declare_series(rec, ERROR_GROUP)
    if t.size:
        send_rows(rec, ERROR_GROUP.entity, frames_of(t), ns_of(t), np.stack([f_err, m_err], 1))
