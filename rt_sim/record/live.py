"""The plant's recorder in the linked modes (``PlantRecorder``): one ``add_frame`` per frame
while the flight runs, the flight software's part merged in at the end.

With a live viewer, both processes also stream to the viewer's gRPC server on 127.0.0.1.
Interrupted runs: the file sink writes chunks as they are sent (every ``FLUSH_ROWS``
frames), so a killed run leaves a loadable file without the footer (``rerun rrd verify
--check-footers false`` passes, the viewer and ``read_scalars`` load it;
``merge_recordings([f], f)`` rewrites it with a footer); a Ctrl-C'd run closes normally.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from links.messages import FRAME_S
from links.rr_log import (FLUSH_ROWS, RowRecorder, SendQueue, declare_series,
                          log_reference_lines, warm_up)
from rt_sim.plant import kernel as P
from rt_sim.record.batch import log_fsw_telemetry
from rt_sim.record.derived import log_estimate_errors
from rt_sim.record.entities import (ERROR_GROUP, LINK_GROUPS, LINK_SOURCES, PLANT_GROUPS,
                                    TRUTH_SOURCES, reference_lines)
from rt_sim.record.files import merge_recordings
from rt_sim.record.meta import (default_record_path, fsw_part_path, log_summary,
                                new_recording_id, open_recording)
from rt_sim.record.space import ARROW_EVERY, PATH_EVERY, log_ghost_axes, log_path, log_vehicle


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
        parts = [Path(p) for p in (parts if parts is not None else [self.fsw_part])]
        parts = [p for p in parts if p.is_file() and p.stat().st_size > 0]
        if record is not None:
            if not parts:
                # a flight software that wrote no part of its own (one of the user's): its
                # signals are what its TELEMETRY frames carried (links/PROTOCOL.md)
                log_fsw_telemetry(self.rec, record)
            log_estimate_errors(self.rec, record)
            log_ghost_axes(self.rec, record.truth_t_s, record.truth)
            log_summary(self.rec, record.summary)
        self.rec.flush()
        self.rec.disconnect()
        self.closed = True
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
