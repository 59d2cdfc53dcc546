"""Recording a batch flight (``record_flight``): a ``FlightRecord``'s every truth and
telemetry signal, the predictive updates, the timing of a linked flight's record, the 3-D
path, the reference lines and the summary, sent in blocks after the flight."""
from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path

import numpy as np
import rerun as rr

from flight_sw.recorder import (FSW_GROUPS, PHASE_LOG_ENTITY, declare_predictive,
                                log_predictive_updates, phase_changes)
from links.rr_log import DictRowRecorder, RowRecorder, log_reference_lines, log_text_events
from rt_sim.record.derived import log_estimate_errors
from rt_sim.record.entities import (LINK_GROUPS, LINK_SOURCES, PLANT_GROUPS, TRUTH_SOURCES,
                                    reference_lines)
from rt_sim.record.meta import default_record_path, log_summary, new_recording_id, open_recording
from rt_sim.record.space import log_path_batch


def record_flight(record, path: str | Path | None = None, viewer=None, run_id: str | None = None,
                  recording_id: str | None = None) -> Path:
    """Record a batch FlightRecord: every truth and telemetry signal, updates, 3D path.

    ``viewer``: a running ``rt_sim.record.viewer.Viewer`` (or gRPC URL) to stream to as well, or None.
    Returns the path written.
    """
    scn = record.scenario
    if isinstance(viewer, str) and not viewer.startswith("rerun"):
        if viewer != "none":
            raise TypeError("record_flight: pass a started rt_sim.record.viewer.Viewer, not a mode name")
        viewer = None
    path = Path(path) if path is not None else default_record_path(scn.name, scn["fsw.steering"])
    run_id = run_id or f"{_dt.datetime.now():%Y%m%d-%H%M%S}-{scn.name}"
    timing = getattr(record, "timing", None) or {}
    rec = open_recording(run_id, recording_id or new_recording_id(), path, viewer,
                         scenario=scn, mode=record.summary.get("mode", "batch"),
                         linked=bool(timing), live_all=True)
    try:
        RowRecorder(rec, PLANT_GROUPS, TRUTH_SOURCES).send_block(record.truth_t_s, record.truth)
        log_fsw_telemetry(rec, record)
        if len(record.truth_t_s) == 0:
            return path                       # interrupted before frame 0: metadata only
        for lines in reference_lines(scn, bool(timing)):
            log_reference_lines(rec, lines, 0.0, float(record.truth_t_s[-1]))
        if timing:
            log_timing_batch(rec, record)
        log_estimate_errors(rec, record)
        log_path_batch(rec, record.truth_t_s, record.truth)
        log_summary(rec, record.summary)
    finally:
        rec.flush()
        rec.disconnect()
    return path


def log_fsw_telemetry(rec: rr.RecordingStream, record) -> None:
    """The flight software's signals as the record holds them (in process: every one; over the
    link: its TELEMETRY frames), its predictive updates and its phase changes."""
    fsw = DictRowRecorder(rec, FSW_GROUPS)
    n = len(record.fsw_t_s)
    fsw.send_block(record.fsw_t_s, fsw.block_from_columns(record.fsw, n))
    declare_predictive(rec)
    log_predictive_updates(rec, record.predictive_updates)
    if "phase" in record.fsw:
        log_text_events(rec, PHASE_LOG_ENTITY, *phase_changes(record.fsw_t_s, record.fsw["phase"]))


def log_timing_batch(rec: rr.RecordingStream, record) -> None:
    """FlightRecord.timing (per frame: compute_ns, lateness_ns, late) under /link, stamped t_k,
    with the commands as applied; counts are cumulative, as in the linked modes."""
    RowRecorder(rec, LINK_GROUPS, LINK_SOURCES).send_block(record.fsw_t_s, timing_block(record))


def timing_block(record) -> np.ndarray:
    """(frames, LINK_SOURCES) of a FlightRecord's timing: what ``log_timing_batch`` sends."""
    tm = record.timing
    n = len(record.fsw_t_s)
    nan = np.full(n, math.nan)

    def col(key, scale=1.0):
        v = tm.get(key)
        return nan if v is None else np.asarray(v, dtype=np.float64)[:n] * scale

    late = tm.get("late")
    block = np.stack([col("lateness_ns", 1e-3), col("compute_ns", 1e-3), col("round_trip_ns", 1e-3),
                      nan if late is None else np.cumsum(np.asarray(late, dtype=np.float64)[:n]),
                      nan if tm.get("dropped") is None else np.cumsum(col("dropped")),
                      record.nozzle_cmd[:n, 0], record.nozzle_cmd[:n, 1]], 1)
    return block
