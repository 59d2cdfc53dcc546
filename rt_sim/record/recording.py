"""Rerun recordings of flights: batch (``record_flight``) and linked modes (``PlantRecorder``).

Layout: truth under ``/plant/...`` (PLANT_GROUPS, every column of the truth row), flight
software under ``/fsw/...`` (flight_sw/recorder.py), link timing under ``/link/...``, static
metadata under ``/meta/...``; timelines ``frame`` and ``sim_time`` (links/rr_log.py).

One recording from two processes: the plant picks the recording id and writes its own file
at the final path; the flight-software process writes ``<path stem>.fsw.rrd`` with the same
id; ``PlantRecorder.close`` merges the part into the final file and compacts its chunks
(``rerun rrd optimize``). With a live viewer, both processes also stream to the viewer's
gRPC server on 127.0.0.1.

Interrupted runs: the file sink writes chunks as they are sent (every ``FLUSH_ROWS``
frames), so a killed run leaves a loadable file without the footer (``rerun rrd verify
--check-footers false`` passes, the viewer and ``read_scalars`` load it;
``merge_recordings([f], f)`` rewrites it with a footer); a Ctrl-C'd run closes normally.
"""
from __future__ import annotations

import datetime as _dt
import math
import platform
import uuid
from dataclasses import asdict
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
import rerun as rr

from flight_sw.recorder import (APP_ID, FSW_GROUPS, PHASE_LOG_ENTITY, declare_predictive,
                                log_predictive_updates, make_stream, phase_changes)
from links.messages import COMMAND_DELAY_NS, FRAME_S, STEERING_DIVIDER
from links.rr_log import (FLUSH_ROWS, FSW_COLORS, LINK_COLORS, QALPHA_LINES, RAD2DEG,
                          TRUTH_COLORS, DictRowRecorder, ReferenceLines, RowRecorder, SendQueue,
                          colored, declare_series, frames_of, group, log_reference_lines,
                          log_text_events, ns_of, send_rows, time_columns, warm_up)
from rt_sim.plant.vehicle import ACT_POS_LIMIT_RAD
from rt_sim.run.summary import format_summary
from rt_sim.plant import kernel as P
from rt_sim.provenance import git_commit, versions
# the file tools live in files.py; recording.py uses merge_recordings, and names the readers
# here too because tests and tools have always found them here
from rt_sim.record.files import (chunk_count, entity_paths, merge_recordings,  # noqa: F401
                                 read_scalars, recording_ids, verify_recording)
from rt_sim.record.blueprint import send_blueprint

RECORDINGS_DIR = Path("recordings")

D = RAD2DEG
PLANT_GROUPS = colored((
    group("/plant/trajectory", ("alt_ft", P.T_ALT), ("downrange_ft", P.T_DOWNRANGE),
          ("crossrange_ft", P.T_CROSSRANGE)),
    group("/plant/speed", ("vel_fps", P.T_VEL), ("vair_fps", P.T_VAIR)),
    group("/plant/wind", ("wind_fps", P.T_WIND)),
    group("/plant/mach", ("mach", P.T_MACH)),
    group("/plant/gamma", ("gamma_deg", P.T_GAMMA, D)),
    group("/plant/attitude", ("theta_deg", P.T_THETA, D), ("psi_deg", P.T_PSI, D)),
    group("/plant/rates", ("rate_q_dps", P.T_RATE_Q, D), ("rate_r_dps", P.T_RATE_R, D)),
    group("/plant/aero/alpha", ("alpha_deg", P.T_ALPHA, D), ("beta_deg", P.T_BETA, D)),
    group("/plant/aero/alpha_total", ("alpha_total_deg", P.T_ALPHA_TOT, D)),
    group("/plant/aero/q", ("qbar_psf", P.T_QBAR)),
    group("/plant/aero/qalpha", ("qalpha_deg_psf", P.T_QALPHA)),
    group("/plant/nozzle", ("pitch_deg", P.T_NOZ_P, D), ("yaw_deg", P.T_NOZ_Y, D)),
    group("/plant/propulsion/thrust", ("thrust_vac_lbf", P.T_FVAC),
          ("thrust_delivered_lbf", P.T_FDEL)),
    group("/plant/propulsion/mass", ("mass_slug", P.T_MASS)),
    group("/plant/propulsion/xcg", ("xcg_ft", P.T_XCG)),
    group("/plant/atmosphere/rho", ("rho_slug_ft3", P.T_RHO)),
    group("/plant/atmosphere/pressure", ("pressure_psf", P.T_PRESS)),
), TRUTH_COLORS)
TRUTH_SOURCES = tuple(range(P.N_TRUTH))

LINK_SOURCES = ("lateness_us", "compute_us", "round_trip_us", "late", "dropped",
                "cmd_pitch_rad", "cmd_yaw_rad")
LINK_GROUPS = colored((
    group("/link/timing", ("lateness_us", "lateness_us"), ("compute_us", "compute_us"),
          ("round_trip_us", "round_trip_us")),
    group("/link/counts", ("late", "late"), ("dropped", "dropped")),
    group("/link/cmd_applied", ("cmd_pitch_deg", "cmd_pitch_rad", D),
          ("cmd_yaw_deg", "cmd_yaw_rad", D)),
), LINK_COLORS)
ERROR_GROUP = group("/fsw/estimate/error_pct", ("thrust_err_pct", 0), ("mass_err_pct", 1),
                    colors=FSW_COLORS)

Q_TARGET_ENTITY = "/plant/aero/q_target"
NOZZLE_LIMITS_ENTITY = "/plant/nozzle_limits"
DEADLINE_ENTITY = "/link/deadline"


def reference_lines(scenario, linked: bool) -> tuple[ReferenceLines, ...]:
    """The lines each view is checked against: q-alpha's limits, the targeted q at burnout
    (the scenario's fsw.q_desired_psf), the nozzle's stops and, linked, the command deadline."""
    stop = math.degrees(ACT_POS_LIMIT_RAD)
    red = (220, 40, 40)
    lines = [QALPHA_LINES,
             ReferenceLines(NOZZLE_LIMITS_ENTITY, (f"stop_+{stop:g}_deg", f"stop_-{stop:g}_deg"),
                            (stop, -stop), (red, red))]
    if scenario is not None:
        lines.append(ReferenceLines(Q_TARGET_ENTITY, ("q_desired_psf",),
                                    (float(scenario["fsw.q_desired_psf"]),), ((150, 150, 150),)))
    if linked:
        lines.append(ReferenceLines(DEADLINE_ENTITY, ("command_deadline_us",),
                                    (COMMAND_DELAY_NS / 1000.0,), (red,)))
    return tuple(lines)


SPACE = "/plant/space"
ARROW_FT = 6000.0                 # body-axis arrow length: visible at the path's 80 kft scale
GHOST_EVERY_S = 5.0
PATH_COLOR = (80, 160, 255)
ARROW_COLOR = (255, 120, 40)
PATH_EVERY = 5                    # frames per 3D path point (20 Hz is smooth at this scale)
ARROW_EVERY = 10                  # frames per body-axis arrow (10 Hz)


# ---- ids, paths, metadata -------------------------------------------------------------------

def new_recording_id() -> str:
    return uuid.uuid4().hex


def default_record_path(scenario: str, steering: str, now: _dt.datetime | None = None) -> Path:
    """``recordings/20261212-053000-nominal-predictive.rrd`` (recordings/ is git-ignored)."""
    now = now or _dt.datetime.now()
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in scenario)
    return RECORDINGS_DIR / f"{now:%Y%m%d-%H%M%S}-{safe}-{steering}.rrd"


def fsw_part_path(path: str | Path) -> Path:
    """Where the flight-software process writes its part of the recording."""
    p = Path(path)
    return p.with_name(p.stem + ".fsw.rrd")


def fsw_params_text(scenario) -> str:
    from flight_sw import core
    from flight_sw.config import FswConfig
    cfg = FswConfig.from_options(scenario.values)
    lines = [f"{k} = {v!r}" for k, v in asdict(cfg).items()]
    lines += ["", "# fixed by the flight software",
              f"control_period_s = {core.T_CONTROL_S}", f"steering_period_s = {core.T_STEER_S}",
              f"flare_cycles = {core.FLARE_CYCLES}", f"kick_end_s = {core.T_KICK_S}"]
    return "\n".join(lines) + "\n"


def log_meta(rec: rr.RecordingStream, run_id: str, scenario=None, mode: str = "",
             extra: Mapping[str, str] | None = None) -> None:
    """Static ``/meta`` documents: run, scenario TOML, flight-software parameters, versions."""
    run = {"run_id": run_id, "recording_id": rec.get_recording_id() or "", "mode": mode,
           "git_commit": git_commit(), "host": platform.node(),
           "started": _dt.datetime.now().isoformat(timespec="seconds")}
    run.update(extra or {})
    md = rr.MediaType.MARKDOWN
    rec.log("/meta/run", rr.TextDocument("\n".join(f"- **{k}**: `{v}`" for k, v in run.items()),
                                         media_type=md), static=True)
    rec.log("/meta/versions", rr.TextDocument(
        "\n".join(f"- {k}: {v}" for k, v in versions().items()), media_type=md), static=True)
    if scenario is not None:
        rec.log("/meta/scenario", rr.TextDocument(scenario.to_toml(), media_type=rr.MediaType.TEXT),
                static=True)
        rec.log("/meta/fsw_params", rr.TextDocument(fsw_params_text(scenario),
                                                    media_type=rr.MediaType.TEXT), static=True)


def log_summary(rec: rr.RecordingStream, summary: Mapping) -> None:
    """The flight summary as ``rtsim fly`` prints it, then every key of its JSON."""
    text = (format_summary(summary) + "\n\n" +
            "\n".join(f"{k} = {v!r}" for k, v in sorted(summary.items())))
    rec.log("/meta/summary", rr.TextDocument(text, media_type=rr.MediaType.TEXT), static=True)


def open_recording(run_id: str, recording_id: str, path: str | Path | None, viewer=None, *,
                   scenario=None, mode: str = "", linked: bool = True,
                   live_all: bool = False) -> rr.RecordingStream:
    """A stream of app ``rtsim`` and ``recording_id`` to ``path`` and, if given, a viewer.

    ``viewer``: an ``rt_sim.record.viewer.Viewer``, a gRPC URL, or None. Sends the blueprint and the
    static metadata. The FSW process joins the same recording with the same id
    (flight_sw.recorder.FswRecorder). ``live_all``: the viewer gets every entity (a batch
    flight is sent whole, one chunk per entity), not RTSIM_LIVE's (links/rr_log.py).
    """
    url = viewer if isinstance(viewer, str) else getattr(viewer, "grpc_url", None)
    rec = make_stream(recording_id, path, url, APP_ID, **({"live_set": None} if live_all else {}))
    rec.send_recording_name(f"{getattr(scenario, 'name', 'rtsim')} {mode} {run_id}".strip())
    send_blueprint(rec, linked)           # a live viewer gets the live layout
    declare_space(rec)
    log_meta(rec, run_id, scenario, mode)
    log_scale_axes(rec)
    return rec


SCALE_FT = 20_000.0


def log_scale_axes(rec: rr.RecordingStream) -> None:
    """The 3-D view's scale: 20,000 ft arrows downrange, crossrange and up from the pad."""
    rec.log(f"{SPACE}/scale", rr.Arrows3D(
        origins=np.zeros((3, 3)), vectors=np.eye(3) * SCALE_FT,
        labels=[f"downrange {SCALE_FT:,.0f} ft", f"crossrange {SCALE_FT:,.0f} ft",
                f"up {SCALE_FT:,.0f} ft"],
        colors=[[200, 60, 60], [60, 160, 60], [60, 90, 220]]), static=True)


# ---- derived signals -------------------------------------------------------------------------

def estimate_errors(record) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, thrust %, mass %) at each steering update, as rt_sim.run.summary compares them."""
    fsw_t = np.asarray(record.fsw_t_s)
    if "thrust_est_lbf" not in record.fsw:
        return np.empty(0), np.empty(0), np.empty(0)
    update = (np.round(fsw_t / FRAME_S).astype(np.int64) % STEERING_DIVIDER) == 0
    t_tailoff = float(record.model.thrust_tab[-2, 0])
    win = update & (fsw_t > 1.0) & (fsw_t < t_tailoff)
    t = fsw_t[win]
    f_true = np.interp(t - 0.05, record.truth_t_s, record.truth[:, P.T_FVAC])
    m_true = np.interp(t, record.truth_t_s, record.truth[:, P.T_MASS])
    f_err = 100.0 * (record.fsw["thrust_est_lbf"][win] - f_true) / f_true
    m_err = 100.0 * (record.fsw["mass_est_slug"][win] - m_true) / m_true
    return t, f_err, m_err


def log_estimate_errors(rec: rr.RecordingStream, record) -> None:
    t, f_err, m_err = estimate_errors(record)
    declare_series(rec, ERROR_GROUP)
    if t.size:
        send_rows(rec, ERROR_GROUP.entity, frames_of(t), ns_of(t), np.stack([f_err, m_err], 1))


def positions(truth: np.ndarray) -> np.ndarray:
    """Earth-frame points (x downrange, y crossrange, z up), ft."""
    return np.stack([truth[:, P.T_DOWNRANGE], truth[:, P.T_CROSSRANGE], truth[:, P.T_ALT]], 1)


def body_axes(truth: np.ndarray) -> np.ndarray:
    """Unit body x axis in the earth frame from theta (pitch plane) and psi (out of it)."""
    th, ps = truth[:, P.T_THETA], truth[:, P.T_PSI]
    return np.stack([np.cos(ps) * np.cos(th), np.sin(ps), np.cos(ps) * np.sin(th)], 1)


def log_path(rec: rr.RecordingStream, t_s: float, pts: np.ndarray) -> None:
    """The path flown up to ``t_s``, as one strip stamped ``t_s``: the 3D view's latest-at
    query then shows the path up to the time cursor, and the arrow the pose at it."""
    rec.send_columns(f"{SPACE}/path", indexes=time_columns(frames_of([t_s]), ns_of([t_s])),
                     columns=rr.LineStrips3D.columns(strips=[pts]))


def log_vehicle(rec: rr.RecordingStream, t_s: np.ndarray, pts: np.ndarray, axes: np.ndarray) -> None:
    """The body axis as an arrow at each given time (one arrow per row)."""
    rec.send_columns(f"{SPACE}/vehicle", indexes=time_columns(frames_of(t_s), ns_of(t_s)),
                     columns=rr.Arrows3D.columns(origins=pts, vectors=axes * ARROW_FT))


def declare_space(rec: rr.RecordingStream) -> None:
    rec.log(SPACE, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(f"{SPACE}/path", rr.LineStrips3D.from_fields(radii=[-1.5], colors=[PATH_COLOR]),
            static=True)
    rec.log(f"{SPACE}/vehicle", rr.Arrows3D.from_fields(radii=[-2.5], colors=[ARROW_COLOR]),
            static=True)


def log_path_batch(rec: rr.RecordingStream, t_s: np.ndarray, truth: np.ndarray) -> None:
    pts, axes = positions(truth), body_axes(truth)
    sub = np.arange(0, len(t_s), PATH_EVERY)                   # 20 points a second
    per_s = int(round(1.0 / FRAME_S))
    ends = list(range(per_s - 1, len(t_s), per_s))
    if not ends or ends[-1] != len(t_s) - 1:
        ends.append(len(t_s) - 1)
    for i in ends:                                              # the path so far, each second
        log_path(rec, float(t_s[i]), np.vstack([pts[sub[sub < i]], pts[i]]))
    every = 10                                                  # the arrow each 0.1 s
    log_vehicle(rec, t_s[::every], pts[::every], axes[::every])
    log_ghost_axes(rec, t_s, truth)


def log_ghost_axes(rec: rr.RecordingStream, t_s: np.ndarray, truth: np.ndarray) -> None:
    """The body axis every GHOST_EVERY_S along the whole path (static: needs the flight)."""
    if len(t_s) == 0:
        return
    pts, axes = positions(truth), body_axes(truth)
    ghost = np.unique(np.searchsorted(t_s, np.arange(0.0, t_s[-1] + 1e-9, GHOST_EVERY_S)))
    ghost = ghost[ghost < len(t_s)]
    rec.log(f"{SPACE}/axes_every_5s", rr.Arrows3D(origins=pts[ghost], vectors=axes[ghost] * ARROW_FT,
                                                  colors=[[170, 170, 170]], radii=[-1.5]),
            static=True)


# ---- batch -------------------------------------------------------------------------------------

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
        fsw = DictRowRecorder(rec, FSW_GROUPS)
        n = len(record.fsw_t_s)
        fsw.send_block(record.fsw_t_s, fsw.block_from_columns(record.fsw, n))
        declare_predictive(rec)
        log_predictive_updates(rec, record.predictive_updates)
        if "phase" in record.fsw:
            log_text_events(rec, PHASE_LOG_ENTITY, *phase_changes(record.fsw_t_s, record.fsw["phase"]))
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


# ---- linked modes ------------------------------------------------------------------------------

class PlantRecorder:
    """The plant's recorder in the realtime and lockstep modes: one ``add_frame`` per frame.

    Construct before frame 0 (it opens the file, sends the blueprint and metadata, and warms
    rerun up so the first flush is not slow); pass ``recording_id``, ``fsw_part`` and
    ``viewer_url`` to the flight-software process for its ``FswRecorder``; ``close()`` after
    the flight software has exited (it merges the FSW part into ``path``).
    """

    def __init__(self, run_id: str, recording_id: str | None = None, path: str | Path | None = None,
                 viewer=None, *, scenario=None, mode: str = "realtime",
                 flush_rows: int = FLUSH_ROWS):
        self.run_id = run_id
        self.recording_id = recording_id or new_recording_id()
        if path is None:
            name = getattr(scenario, "name", "flight")
            steering = scenario["fsw.steering"] if scenario is not None else "fsw"
            path = default_record_path(name, steering)
        self.path = Path(path)
        self.fsw_part = fsw_part_path(self.path)
        self.viewer_url = viewer if isinstance(viewer, str) else getattr(viewer, "grpc_url", None)
        self.rec = open_recording(run_id, self.recording_id, self.path, self.viewer_url,
                                  scenario=scenario, mode=mode, linked=True)
        warm_up()
        self.queue = SendQueue()            # every send of the plant, one per frame
        self.truth = RowRecorder(self.rec, PLANT_GROUPS, TRUTH_SOURCES, flush_rows=flush_rows,
                                 queue=self.queue)
        self.link = RowRecorder(self.rec, LINK_GROUPS, LINK_SOURCES, flush_rows=flush_rows,
                                queue=self.queue)
        self.flush_rows = flush_rows
        self._link_row = np.full(len(LINK_SOURCES), math.nan)
        cap = int(60.0 / FRAME_S / PATH_EVERY) + 8           # grows if a flight runs longer
        self._path = np.empty((cap, 3))
        self._npath = 0
        self._arrows: list[tuple[float, tuple, tuple]] = []
        self._frames_seen = 0
        self._last_pose: tuple | None = None
        self.closed = False
        self.lines = reference_lines(scenario, linked=True)
        for lines in self.lines:
            log_reference_lines(self.rec, lines, 0.0, 0.0)
        declare_series(self.rec, ERROR_GROUP)
        self.rec.flush()

    def fsw_recorder_args(self) -> dict:
        """Keyword arguments for ``FswRecorder`` in the flight-software process."""
        return {"recording_id": self.recording_id, "path": str(self.fsw_part),
                "live_url": self.viewer_url}

    def add_frame(self, k: int, t_s: float, truth_row: np.ndarray, cmd_pitch_yaw,
                  link_stats: Mapping[str, float]) -> None:
        """Frame ``k``: the truth row stamped ``t_s`` (t_{k+1}), the command applied during it
        (pitch, yaw rad), and its link statistics, stamped t_k: ``lateness_us``,
        ``compute_us``, ``round_trip_us`` and the cumulative ``late`` and ``dropped`` counts so
        far (LINK_SOURCES; a missing key is a gap). Cost: a few us, plus one ``send_columns``
        in some of the frames after every ``flush_rows``-th (see links/rr_log.py)."""
        self.truth.add(t_s, truth_row)
        row = self._link_row
        get = link_stats.get
        for i in range(5):
            row[i] = get(LINK_SOURCES[i], math.nan)
        row[5] = cmd_pitch_yaw[0]
        row[6] = cmd_pitch_yaw[1]
        self.link.add(k * FRAME_S, row)
        pos = (truth_row[P.T_DOWNRANGE], truth_row[P.T_CROSSRANGE], truth_row[P.T_ALT])
        th, ps = truth_row[P.T_THETA], truth_row[P.T_PSI]
        self._last_pose = (t_s, pos, (math.cos(ps) * math.cos(th), math.sin(ps),
                                      math.cos(ps) * math.sin(th)))
        self._frames_seen += 1
        if (self._frames_seen - 1) % PATH_EVERY == 0:
            if self._npath == len(self._path):
                self._path = np.vstack([self._path, np.empty_like(self._path)])
            self._path[self._npath] = pos
            self._npath += 1
        if self._frames_seen % ARROW_EVERY == 0:
            self._arrows.append(self._last_pose)
        if self._frames_seen % self.flush_rows == 0:
            self._queue_space()
        self.queue.pump(1, backlog=self.flush_rows)

    def on_frame(self, k: int, t_s: float, truth_row: np.ndarray, cmd, stats) -> None:
        """``run_frames``'s ``on_frame`` hook (rt_sim/run/loop.py): ``add_frame`` with the
        loop's per-frame numbers (lateness, compute, round trip, cumulative late and dropped
        counts)."""
        self.add_frame(k, t_s, truth_row, cmd, stats)

    def _queue_space(self) -> None:
        """Queue the 3D path so far, the arrows since the last time and the extended limit
        lines: sent one per following frame."""
        if self._last_pose is None:
            return
        t_end, pos_end, _ax = self._last_pose
        pts = np.vstack([self._path[:self._npath], np.asarray(pos_end)[None, :]])
        arrows, self._arrows = self._arrows, []
        self.queue.put(lambda: log_path(self.rec, t_end, pts))
        if arrows:
            t = np.array([a[0] for a in arrows])
            o = np.array([a[1] for a in arrows])
            v = np.array([a[2] for a in arrows])
            self.queue.put(lambda: log_vehicle(self.rec, t, o, v))
        self.queue.put(lambda: self._extend_lines(t_end))

    def _extend_lines(self, t_end: float) -> None:
        """Carry every reference line on to ``t_end`` (the sender's thread)."""
        for lines in self.lines:
            log_reference_lines(self.rec, lines, t_end, t_end, declare=False)

    def flush(self) -> None:
        self.truth.flush()
        self.link.flush()
        self._queue_space()
        self.queue.drain()
        self.rec.flush()

    def close(self, record=None, parts: Iterable[str | Path] | None = None) -> Path:
        """Flush, add what needs the whole flight, write the footer, merge the FSW part(s).

        ``record``: the flight's FlightRecord, if available: adds the thrust and mass
        estimate errors and the summary. ``parts``: files to merge (default: the FSW part,
        if the flight software wrote one). Idempotent; returns the final path.
        """
        if self.closed:
            return self.path
        self.flush()
        if record is not None:
            log_estimate_errors(self.rec, record)
            log_ghost_axes(self.rec, record.truth_t_s, record.truth)
            log_summary(self.rec, record.summary)
        self.rec.flush()
        self.rec.disconnect()
        self.closed = True
        parts = [Path(p) for p in (parts if parts is not None else [self.fsw_part])]
        parts = [p for p in parts if p.is_file() and p.stat().st_size > 0]
        # compacted as it is merged: the flight went out in chunks of FLUSH_ROWS rows per
        # entity (about 3,400 for a nominal flight), and a viewer pays per chunk
        merge_recordings([self.path, *parts], self.path, compact=True)
        for p in parts:
            p.unlink()
        return self.path

    def __enter__(self) -> "PlantRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _say(line: str) -> None:
    print(line, flush=True)              # stdout may be a pipe: a line must not wait in a buffer


# ---- the CLI's batch path ---------------------------------------------------------------------

def default_viewer_mode() -> str:
    """``spawn`` (the web viewer on a headless machine) when run from a terminal, else none:
    a script or a test calling ``rtsim fly`` must not be left serving a viewer."""
    import sys
    return "spawn" if (sys.stdin.isatty() and sys.stdout.isatty()) else "none"


def record_and_show(record, path: str | Path | None, viewer_mode: str | None,
                    announce=_say, serve_s: float | None = None) -> Path:
    """After a batch flight: start the viewer, record (streaming to it), print the path; with
    the web viewer, keep serving until Ctrl-C (or ``serve_s`` seconds)."""
    from rt_sim.record.viewer import start_viewer
    viewer = start_viewer(viewer_mode or default_viewer_mode())
    try:
        out = record_flight(record, path, viewer)
        _announce_and_serve(out, viewer, announce, serve_s)
    except BaseException:
        if viewer is not None:
            viewer.stop()
        raise
    return out


# ---- the CLI's linked-mode path (for rt_sim/run/linked.py) ------------------------------------------

def _announce_and_serve(out: Path, viewer, announce, serve_s: float | None) -> None:
    """Print where the recording is and, with the web viewer, serve it until Ctrl-C."""
    announce(f"recording: {out}")
    if viewer is not None:
        serve_viewer(viewer, announce, serve_s)


def serve_viewer(viewer, announce=_say, serve_s: float | None = None, serve: bool = True) -> None:
    """Say where the viewer is; a web viewer keeps serving until Ctrl-C or SIGTERM (or
    ``serve_s``), then stops with one line, ``rtsim: viewer stopped``. The interrupt ends
    the serving only: the caller's exit status stays that of the flight. ``serve=False``
    (an interrupted flight): stop the web viewer now, with the same line."""
    web = viewer.mode == "web"
    if web and not serve:
        viewer.wait_until_interrupted(0.0)
        return
    announce(viewer.describe() + ("  (Ctrl-C to stop)" if web else ""))
    if web:
        viewer.wait_until_interrupted(serve_s)


def open_live(run_id: str, recording_id: str, scenario, mode: str, record_path=None,
              viewer_mode: str | None = None, announce=_say):
    """Start the viewer (if any) and the plant's recorder for a realtime/lockstep flight.

    The viewer's URL is announced as soon as it answers, before the flight software starts
    and the clock runs, so a browser can be opened on the flight from its first second.
    Returns ``(plant_recorder, viewer)``. Hand ``plant_recorder.fsw_recorder_args()``
    (recording id, part path, live URL) to the flight-software process; give
    ``plant_recorder.on_frame`` to ``run_frames``; after the flight software has exited,
    ``plant_recorder.close(record=...)`` merges its part (rt_sim/run/linked.py).
    """
    from rt_sim.record.viewer import start_viewer
    viewer = start_viewer(viewer_mode or default_viewer_mode())
    if viewer is not None:
        announce(viewer.describe())
    try:
        pr = PlantRecorder(run_id, recording_id, record_path, viewer, scenario=scenario, mode=mode)
    except BaseException:
        if viewer is not None:
            viewer.stop()
        raise
    return pr, viewer


