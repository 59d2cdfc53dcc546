"""Signals the recorder derives from a flight: the thrust and mass estimate errors, %, at
each steering update (``/fsw/estimate/error_pct``)."""
from __future__ import annotations

import numpy as np
import rerun as rr

from links.messages import FRAME_S, STEERING_DIVIDER
from links.rr_log import declare_series, frames_of, ns_of, send_rows
from rt_sim.plant import kernel as P
from rt_sim.record.entities import ERROR_GROUP


def estimate_errors(record) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, thrust %, mass %) at each steering update, as rt_sim.run.metrics compares them (estimate_errors, from t = 1 s)."""
    fsw_t = np.asarray(record.fsw_t_s)
    if "thrust_est_lbf" not in record.fsw:
        return np.empty(0), np.empty(0), np.empty(0)
    update = (np.round(fsw_t / FRAME_S).astype(np.int64) % STEERING_DIVIDER) == 0
    t_tailoff = float(record.model.thrust_tab[-2, 0])
    win = update & (fsw_t > 1.0) & (fsw_t < t_tailoff)
    t = fsw_t[win]
    f_true = np.interp(t - 0.5 * STEERING_DIVIDER * FRAME_S, record.truth_t_s, record.truth[:, P.T_FVAC])
    m_true = np.interp(t, record.truth_t_s, record.truth[:, P.T_MASS])
    f_err = 100.0 * (record.fsw["thrust_est_lbf"][win] - f_true) / f_true
    m_err = 100.0 * (record.fsw["mass_est_slug"][win] - m_true) / m_true
    return t, f_err, m_err


def log_estimate_errors(rec: rr.RecordingStream, record) -> None:
    t, f_err, m_err = estimate_errors(record)
    declare_series(rec, ERROR_GROUP)
    if t.size:
        send_rows(rec, ERROR_GROUP.entity, frames_of(t), ns_of(t), np.stack([f_err, m_err], 1))
