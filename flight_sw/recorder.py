"""Rerun recording of the flight software's telemetry, under ``/fsw/...``.

Used by the flight-software process in the linked modes (``FswRecorder``) and, for the layout
only (``FSW_GROUPS``, ``log_predictive_updates``), by the plant's batch recording, so both
modes produce the same entities. Knows nothing of the plant: it imports only ``links``.

Two processes, one recording: the plant chooses the recording id and passes it here with the
path of this process's part file (and, with a live viewer, the viewer's gRPC URL). Both
processes write their own ``.rrd`` with the same recording id; the plant merges the parts at
the end (``rt_sim.record.files.merge_recordings``). Streaming live, both also send to the one
viewer server, which shows them as one recording because the ids match.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import rerun as rr

from flight_sw.state import PHASE_NAMES
from links.rr_log import (FLUSH_ROWS, FROM_ENV, FSW_COLORS, RAD2DEG, DictRowRecorder, Group,
                          SendQueue, TeeStream, colored, declare_series, frames_of, group,
                          log_text_events, ns_of, send_rows, warm_up)

APP_ID = "rtsim"

D = RAD2DEG
FSW_GROUPS: tuple[Group, ...] = colored((
    group("/fsw/nav", ("gamma_deg", "gamma_rad", D), ("theta_deg", "theta_rad", D)),
    group("/fsw/steering", ("gamma_cmd_deg", "gamma_cmd_rad", D), ("gamma_p_deg", "gamma_p_rad", D),
          mask_by="gamma_cmd_rad"),
    group("/fsw/alpha", ("alpha_cmd_deg", "alpha_cmd_rad", D), ("alpha_est_deg", "alpha_est_rad", D),
          ("alpha_y_est_deg", "alpha_y_est_rad", D)),
    group("/fsw/rates", ("rate_q_est_dps", "rate_q_est_rps", D), ("rate_r_est_dps", "rate_r_est_rps", D)),
    group("/fsw/nozzle_cmd", ("pitch_cmd_deg", "nozzle_cmd_pitch_rad", D),
          ("yaw_cmd_deg", "nozzle_cmd_yaw_rad", D)),
    group("/fsw/estimate/thrust", ("thrust_est_lbf", "thrust_est_lbf")),
    group("/fsw/estimate/mass", ("mass_est_slug", "mass_est_slug")),
    group("/fsw/estimate/qbar", ("qbar_est_psf", "qbar_est_psf")),
    group("/fsw/estimate/t_burnout", ("t_burnout_est_s", "t_burnout_est_s")),
    group("/fsw/estimate/drag_scale", ("drag_scale_est", "drag_scale_est")),
    group("/fsw/estimate/wind", ("wind_x_est_fps", "wind_x_est_fps"), ("wind_y_est_fps", "wind_y_est_fps")),
    group("/fsw/estimate/sounding_factor", ("sounding_factor", "sounding_factor")),
    group("/fsw/control/kc", ("kc", "kc")),
    group("/fsw/phase", ("phase", "phase")),
), FSW_COLORS)

# Predictive updates: discrete, one row per update, drawn as markers. Sources are attributes
# of flight_sw.predictive.PredictiveUpdate; the tlm dict carries the first eight (the last
# update applied), under the keys of PRED_TLM_KEYS.
PRED_GROUPS: tuple[Group, ...] = colored((
    group("/fsw/predictive/gamma", ("gamma_sim1_deg", "gamma_sim1", D), ("gamma_sim2_deg", "gamma_sim2", D),
          ("gamma_sim_a_deg", "gamma_sim_a", D), ("gamma_sim_b_deg", "gamma_sim_b", D), points=True),
    group("/fsw/predictive/q", ("q1_psf", "q1_psf"), ("q2_psf", "q2_psf"), points=True),
    group("/fsw/predictive/kb", ("kb", "kb"), points=True),
    group("/fsw/predictive/altitude", ("h1_ft", "h1_ft"), ("h2_ft", "h2_ft"), ("h_b_ft", "h_b_ft"),
          points=True),
    group("/fsw/predictive/t_burnout", ("t_burnout_s", "t_burnout_s"), points=True),
), FSW_COLORS)
PRED_TLM_KEYS = {"gamma_sim1": "gamma_sim1_rad", "gamma_sim2": "gamma_sim2_rad", "q1_psf": "q1_psf",
                 "q2_psf": "q2_psf", "gamma_sim_a": "gamma_sim_a_rad",
                 "gamma_sim_b": "gamma_sim_b_rad", "kb": "kb"}
PHASE_LOG_ENTITY = "/fsw/phase_log"

# tlm keys deliberately not logged as their own series: t_s is the time itself.
UNLOGGED_TLM_KEYS = frozenset({"t_s"})


def logged_tlm_keys() -> set[str]:
    keys = {s for g in FSW_GROUPS for s in g.sources}
    return keys | set(PRED_TLM_KEYS.values()) | UNLOGGED_TLM_KEYS


def declare_predictive(rec: rr.RecordingStream) -> None:
    for g in PRED_GROUPS:
        declare_series(rec, g)


def log_predictive_rows(rec: rr.RecordingStream, t_s: Sequence[float],
                        rows: Sequence[Mapping[str, float]], groups=PRED_GROUPS) -> None:
    """Predictive updates as rows of ``{attribute: value}`` stamped ``t_s`` (point A)."""
    if not rows:
        return
    t = np.asarray(t_s, dtype=np.float64)
    for g in groups:
        vals = np.array([[r.get(s, math.nan) * sc for s, sc in zip(g.sources, g.scales)]
                         for r in rows])
        send_rows(rec, g.entity, frames_of(t), ns_of(t), vals)


def update_row(upd) -> dict[str, float]:
    """A PredictiveUpdate (or anything with its attributes) as a dict."""
    return {s: float(getattr(upd, s, math.nan)) for g in PRED_GROUPS for s in g.sources}


def log_predictive_updates(rec: rr.RecordingStream, updates: Sequence) -> None:
    """Every update at its point-A time ``t_a_s`` (batch: ``FlightRecord.predictive_updates``)."""
    log_predictive_rows(rec, [u.t_a_s for u in updates], [update_row(u) for u in updates])


def phase_changes(t_s: np.ndarray, phase: np.ndarray) -> tuple[list[float], list[str]]:
    """(times, texts) of each steering-phase change, the first phase included."""
    times, texts, prev = [], [], None
    for t, p in zip(t_s, phase):
        if not math.isfinite(p) or p == prev:
            continue
        times.append(float(t))
        texts.append(f"phase: {phase_name(p)}")
        prev = p
    return times, texts


def phase_name(p: float) -> str:
    i = int(p)
    return PHASE_NAMES[i] if 0 <= i < len(PHASE_NAMES) else f"phase {i}"


def make_stream(recording_id: str, path: str | Path | None, live_url: str | None,
                app_id: str = APP_ID, live_set=FROM_ENV) -> rr.RecordingStream | TeeStream:
    """A stream of the shared recording id to a file part and/or a live viewer's gRPC server:
    with a viewer, a TeeStream of two (the viewer's gets every LIVE_EVERY-th frame's rows of
    the entities in ``live_set``: RTSIM_LIVE's, or None for every one)."""
    file = live = None
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        file = rr.RecordingStream(app_id, recording_id=recording_id)
        file.set_sinks(rr.FileSink(str(path)))
    if live_url:
        live = rr.RecordingStream(app_id, recording_id=recording_id)
        live.set_sinks(rr.GrpcSink(live_url))
    if live is None:
        return file if file is not None else rr.RecordingStream(app_id, recording_id=recording_id)
    return TeeStream(file, live, live_set)


class FswRecorder:
    """The flight-software process's recorder: one ``add_step`` per control cycle.

    ``recording_id``: chosen by the plant. ``path``: this process's part file (the plant merges
    it). ``live_url``: ``rerun+http://127.0.0.1:PORT/proxy`` of a live viewer, or None.
    Cost per step: a dict -> vector copy (a few us) and at most one ``send_columns`` (the
    entities of every ``flush_rows`` steps, and rare events - predictive updates, phase
    changes - wait in one queue and go one per step).
    """

    def __init__(self, recording_id: str, path: str | Path | None = None,
                 live_url: str | None = None, *, app_id: str = APP_ID,
                 flush_rows: int = FLUSH_ROWS, stream: rr.RecordingStream | None = None):
        self.rec = stream if stream is not None else make_stream(recording_id, path, live_url, app_id)
        warm_up()
        self.queue = SendQueue()            # every send of this process, one per step
        self.flush_rows = flush_rows
        self.rows = DictRowRecorder(self.rec, FSW_GROUPS, flush_rows=flush_rows, queue=self.queue)
        declare_predictive(self.rec)
        self._phase = None
        self._n_updates = 0
        self._last_pred: tuple | None = None
        self.closed = False

    def add_step(self, k: int, t_s: float, tlm: Mapping[str, float], updates: Sequence | None = None) -> None:
        """Log step ``k`` (stamped ``t_s``, the sensor frame's time).

        ``updates``: the list of PredictiveUpdate (``FlightSoftware.predictive_updates()``) if
        available: new entries are logged at their point-A time. Without it, a change of the
        predictive values in ``tlm`` is logged at this step (when the update is applied).
        """
        self.rows.add_dict(t_s, tlm)
        phase = tlm.get("phase")
        if phase is not None and phase != self._phase:
            self._phase = phase
            self.queue.put(lambda t=t_s, p=phase: log_text_events(
                self.rec, PHASE_LOG_ENTITY, [t], [f"phase: {phase_name(p)}"]))
        if updates is not None:
            while self._n_updates < len(updates):
                u = updates[self._n_updates]
                self._n_updates += 1
                self._defer_rows([u.t_a_s], [update_row(u)], PRED_GROUPS)
        else:
            self._check_tlm_update(t_s, tlm)
        self.queue.pump(1, backlog=self.flush_rows)

    def _check_tlm_update(self, t_s: float, tlm: Mapping[str, float]) -> None:
        vals = tuple(tlm.get(k, math.nan) for k in PRED_TLM_KEYS.values())
        if not math.isfinite(vals[0]) or vals == self._last_pred:
            return
        self._last_pred = vals
        row = {attr: tlm[key] for attr, key in PRED_TLM_KEYS.items()}
        self._defer_rows([t_s], [row], PRED_GROUPS[:3])

    def _defer_rows(self, t_s, rows, groups) -> None:
        for g in groups:
            self.queue.put(lambda g=g: log_predictive_rows(self.rec, t_s, rows, (g,)))

    def flush(self) -> None:
        self.rows.flush()                   # drains the shared queue too
        self.rec.flush()

    def close(self) -> None:
        """Send what is buffered, write the file footer and disconnect (idempotent)."""
        if self.closed:
            return
        self.flush()
        self.rec.disconnect()
        self.closed = True

    def __enter__(self) -> "FswRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
