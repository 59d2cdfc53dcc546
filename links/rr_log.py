"""Batched Rerun logging, shared by the plant and the flight-software processes.

Why this exists: one ``rr.log`` per signal per frame costs 0.5-1 ms a frame (PLATFORM-NOTES;
``bench/logging_bench.py`` measures it beside ours), too much for a 10 ms real-time frame.
Here a frame's row of scalars is copied into a preallocated buffer (a few us); every
``flush_rows`` rows (0.5 s) the block goes out as Arrow record batches of several entities
each (``send_record_batch``: one call for six entities costs about one ``send_columns``), and
those sends wait in a ``SendQueue`` that runs one per frame, so no frame pays for a whole
flush.

Signals are grouped into wide entities (one ``Group`` = one entity with named series, the
names sent once as static ``SeriesLines``) chosen so a blueprint can plot meaningful pairs by
including whole entities. Angles are converted to degrees for display and named ``*_deg``.

Every call takes a ``rr.RecordingStream`` explicitly: no global recording, so each process (or
a test) owns its own streams. Timelines: ``frame`` (sequence, the 10 ms tick of the row's sim
time, so both processes agree) and ``sim_time`` (duration, ns).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from collections import deque
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np
import pyarrow as pa
import rerun as rr

from links.messages import FRAME_S   # the one frame period

RAD2DEG = 180.0 / math.pi
FLUSH_ROWS = round(0.5 / FRAME_S)  # 0.5 s of frames (50): a flush twice a second
# The live viewer gets the per-frame signals of every LIVE_EVERY-th frame (frame % 25 == 0:
# 4 Hz, the same frames from both processes), sent every LIVE_BLOCKS blocks of FLUSH_ROWS
# rows (2: once a second), of the key signals only (LIVE_KEY), each recorder's merged into one
# entity (live_entity): one chunk per recorder per send. The recording keeps every frame of
# every signal. Why (docs/performance.md has the figures): the web viewer takes in data only
# in its frames, about 10 ms of it a frame, and on software rendering it draws 0.2-1 frames a
# second; so its cost is per chunk (one per entity per send) and per view drawn, not per
# row. The whole stream (about 50 chunks a second, 12 views) trails a realtime flight by
# about 5 s; the key signals merged (3 chunks a second, 5 views) stay within the 1 s of a
# send from the first second (the page opened before the clock: --viewer-wait).
# RTSIM_LIVE_EVERY=N and RTSIM_LIVE_BLOCKS=M override the rate in both processes (1 and 1:
# every frame), RTSIM_LIVE the entities (live_set_of).
LIVE_EVERY = max(1, int(os.environ.get("RTSIM_LIVE_EVERY") or 25))
LIVE_BLOCKS = max(1, int(os.environ.get("RTSIM_LIVE_BLOCKS") or 2))
# The entities the live stream carries (their per-frame rows and every other time-stamped
# send; static data goes to both streams): LIVE_KEY, or every entity (None).
LIVE_KEY = frozenset((
    "/plant/trajectory", "/plant/gamma", "/fsw/steering", "/plant/aero/qalpha",
    "/plant/nozzle", "/fsw/nozzle_cmd", "/link/timing",
))


def live_set_of(text: str | None) -> frozenset | None:
    """``RTSIM_LIVE``: ``key`` (or unset) the key signals, ``all`` every entity, or entity
    paths separated by commas."""
    text = (text or "key").strip()
    if text == "all":
        return None
    if text == "key":
        return LIVE_KEY
    return frozenset(x.strip() for x in text.split(",") if x.strip())


LIVE_ENTITIES = live_set_of(os.environ.get("RTSIM_LIVE"))
LIVE_DOCUMENTS = "/meta/"               # the run's documents: always live (the Run tab)
FROM_ENV = "RTSIM_LIVE"                # a TeeStream's live set: LIVE_ENTITIES (the default)
# the q-alpha lines drawn: the flight software's command limit (fsw.qalpha_limit_deg_psf's
# default) and the airframe's design load (rt_sim/plant/vehicle.py); links imports neither
# side, so tests/record/test_viewer.py holds these to them
QALPHA_LIMITS_DEG_PSF = (10_000.0, 12_000.0)
QALPHA_LIMITS_ENTITY = "/plant/aero/qalpha_limits"


@dataclass(frozen=True)
class Group:
    """One wide entity: ``series[i]`` = ``scales[i]`` * source ``sources[i]``.

    A source is whatever the row producer indexes by: an int (a truth-row column) or a str
    (a telemetry key); ``RowRecorder`` turns either into positions of a flat vector.
    """

    entity: str
    series: tuple[str, ...]
    sources: tuple
    scales: tuple[float, ...]
    points: bool = False            # discrete updates: markers rather than lines
    mask_by: object = None          # a source: while it is NaN the whole row is a gap
    colors: tuple | None = None     # RGB per series; None: the viewer's automatic colors


def group(entity: str, *specs: tuple, points: bool = False, mask_by=None,
          colors: Sequence | None = None) -> Group:
    """``group("/plant/gamma", ("gamma_deg", T_GAMMA, RAD2DEG))``; scale defaults to 1.

    ``mask_by``: a source that is NaN while the group means nothing yet (gamma_p before the
    first steering cycle is a placeholder 0, which would squash the plot's axis)."""
    series, sources, scales = [], [], []
    for spec in specs:
        series.append(spec[0])
        sources.append(spec[1])
        scales.append(float(spec[2]) if len(spec) > 2 else 1.0)
    if colors is not None:
        colors = tuple(tuple(c) for c in colors)[:len(series)]
    return Group(entity, tuple(series), tuple(sources), tuple(scales), points, mask_by, colors)


# Colour convention of every view: truth in blues and greens, flight software in oranges and
# reds, so "estimate vs truth" and "command vs actual" read the same way everywhere.
TRUTH_COLORS = ((31, 119, 180), (44, 160, 44), (23, 190, 207))
FSW_COLORS = ((255, 127, 14), (214, 39, 40), (227, 119, 194), (140, 86, 75))
LINK_COLORS = ((148, 103, 189), (188, 189, 34), (23, 190, 207))


def colored(groups: Iterable[Group], palette: Sequence) -> tuple[Group, ...]:
    """The groups with series colours from ``palette`` (where none were given)."""
    return tuple(g if g.colors else replace(g, colors=tuple(tuple(c) for c in palette[:len(g.series)]))
                 for g in groups)


def ns_of(t_s) -> np.ndarray:
    """Seconds -> integer nanoseconds, rounded (rerun's float path truncates 0.29 s to ...99 ns)."""
    return np.round(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64)


def frames_of(t_s) -> np.ndarray:
    """The ``frame`` timeline value of a sim time: its 10 ms tick, so both processes agree."""
    return np.round(np.asarray(t_s, dtype=np.float64) / FRAME_S).astype(np.int64)


def time_columns(frames: np.ndarray, t_ns: np.ndarray) -> list:
    return [rr.TimeColumn("frame", sequence=frames),
            rr.TimeColumn("sim_time", duration=t_ns.astype("timedelta64[ns]"))]


def declare_series(rec: rr.RecordingStream, g: Group) -> None:
    """The series names (and style), once, as static data: not repeated with every row."""
    colors = [list(c) for c in g.colors] if g.colors else None
    if g.points:
        rec.log(g.entity, rr.SeriesPoints(names=list(g.series), colors=colors,
                                          marker_sizes=[4.0] * len(g.series)), static=True)
    else:
        rec.log(g.entity, rr.SeriesLines(names=list(g.series), colors=colors), static=True)


def send_rows(rec: rr.RecordingStream, entity: str, frames, t_ns, values: np.ndarray,
              indexes: list | None = None) -> None:
    """Send ``values`` (rows x series) of one entity as columns."""
    vals = np.ascontiguousarray(values, dtype=np.float64)
    if vals.ndim == 1:
        vals = vals[:, None]
    rec.send_columns(entity, indexes=indexes or time_columns(np.asarray(frames), np.asarray(t_ns)),
                     columns=rr.Scalars.columns(scalars=vals))


class TeeStream:
    """One recording to two RecordingStreams of the same recording id: ``file`` (its .rrd
    part, every frame) and ``live`` (the viewer's gRPC server), either None. Everything is
    logged to both (``tee.log(...)`` and every other stream method), except the per-frame rows
    of a ``RowRecorder``, which the live stream gets for every LIVE_EVERY-th frame only."""

    def __init__(self, file: rr.RecordingStream | None, live: rr.RecordingStream | None,
                 live_set: frozenset | None | str = FROM_ENV):
        self.file, self.live = file, live
        self._streams = tuple(r for r in (file, live) if r is not None)
        # the entities whose time-stamped data the live stream carries; None: every one
        self.live_set = LIVE_ENTITIES if live_set == FROM_ENV else live_set

    def wants(self, entity) -> bool:
        """Does the live stream carry ``entity``'s time-stamped data?"""
        return self.live_set is None or str(entity) in self.live_set

    def send_columns(self, entity_path, **kwargs) -> None:
        """To the file; to the live stream if it carries the entity."""
        if self.file is not None:
            self.file.send_columns(entity_path, **kwargs)
        if self.live is not None and self.wants(entity_path):
            self.live.send_columns(entity_path, **kwargs)

    def log(self, entity_path, *args, static: bool = False, **kwargs) -> None:
        """To the file; to the live stream too if it carries the entity, or it is one of the
        run's documents (``/meta/...``): every static declaration is one more chunk for the
        page to take in, in its first seconds."""
        if self.file is not None:
            self.file.log(entity_path, *args, static=static, **kwargs)
        if self.live is not None and (self.wants(entity_path) or
                                      str(entity_path).startswith(LIVE_DOCUMENTS)):
            self.live.log(entity_path, *args, static=static, **kwargs)

    def __getattr__(self, name: str):
        methods = [getattr(r, name) for r in self._streams]

        def call(*args, **kwargs):
            out = None
            for m in methods:
                out = m(*args, **kwargs)
            return out
        return call


@dataclass(frozen=True)
class LiveEntity:
    """The one entity a recorder's live rows go to while the live stream carries a chosen
    set (``/live/plant``, ``/live/link``, ``/live/fsw``): the series of its groups in that
    set, one after the other, so that a send is one chunk whatever the number of groups."""

    group: Group                       # the merged entity: its path, series and colours
    parts: tuple[tuple[str, slice], ...]   # (source group's entity, its series in ``group``)

    @property
    def entity(self) -> str:
        return self.group.entity

    def visible(self, entities) -> list[bool]:
        """``visible_series`` of the merged entity showing the series of ``entities``."""
        mask = [False] * len(self.group.series)
        for e, sl in self.parts:
            if e in entities:
                mask[sl] = [True] * (sl.stop - sl.start)
        return mask


def live_entity(groups: Sequence[Group], wants) -> LiveEntity | None:
    """The merged live entity of ``groups`` (those ``wants(entity)``), None if none is wanted;
    named ``/live/`` + the first group's top level (``/plant/...`` -> ``/live/plant``)."""
    live = [g for g in groups if wants(g.entity)]
    if not live:
        return None
    series, colors, parts = [], [], []
    for g in live:
        parts.append((g.entity, slice(len(series), len(series) + len(g.series))))
        series += g.series
        colors += list(g.colors or ((128, 128, 128),) * len(g.series))
    name = "/live/" + live[0].entity.strip("/").split("/")[0]
    return LiveEntity(Group(name, tuple(series), tuple(series), (1.0,) * len(series),
                            colors=tuple(colors)), tuple(parts))


def split_stream(rec) -> tuple:
    """(file stream, live stream) of a TeeStream; a plain stream is (itself, None)."""
    return (rec.file, rec.live) if isinstance(rec, TeeStream) else (rec, None)


def live_rows(frames: np.ndarray) -> np.ndarray:
    """The rows of a block that the live viewer gets (a boolean mask)."""
    return frames % LIVE_EVERY == 0


class SendQueue:
    """Sends waiting their turn: ``pump()`` runs one per frame, so a frame pays for at most one
    ``send_columns`` (about 60-150 us) whatever the number of entities flushed together."""

    def __init__(self):
        self._q: deque[Callable[[], None]] = deque()

    def put(self, fn: Callable[[], None]) -> None:
        self._q.append(fn)

    def pump(self, n: int = 1, backlog: int | None = None) -> None:
        """Run ``n`` queued sends (twice as many while more than ``backlog`` wait)."""
        q = self._q
        if backlog is not None and len(q) > backlog:
            n *= 2
        while n > 0 and q:
            q.popleft()()
            n -= 1

    def drain(self) -> None:
        while self._q:
            self._q.popleft()()

    def __len__(self) -> int:
        return len(self._q)


class ColumnLogger:
    """Buffers rows of one wide entity and sends them as columns every ``flush_rows`` rows."""

    def __init__(self, rec: rr.RecordingStream, entity: str, names: Sequence[str], *,
                 flush_rows: int = FLUSH_ROWS, points: bool = False):
        self.rec = rec
        self.entity = entity
        self.flush_rows = flush_rows
        declare_series(rec, Group(entity, tuple(names), tuple(names), (1.0,) * len(names), points))
        self._vals = np.empty((flush_rows, len(names)))
        self._frames = np.empty(flush_rows, np.int64)
        self._t_ns = np.empty(flush_rows, np.int64)
        self._n = 0

    def add(self, t_s: float, values: Sequence[float]) -> None:
        n = self._n
        self._vals[n] = values
        self._t_ns[n] = round(t_s * 1e9)
        self._frames[n] = round(t_s / FRAME_S)
        self._n = n + 1
        if self._n == self.flush_rows:
            self.flush()

    def flush(self) -> None:
        n = self._n
        if n:
            send_rows(self.rec, self.entity, self._frames[:n].copy(), self._t_ns[:n].copy(),
                      self._vals[:n].copy())
            self._n = 0


def _scalar_field(entity: str) -> pa.Field:
    meta = {b"rerun:entity_path": entity.encode(), b"rerun:kind": b"data",
            b"rerun:component": b"Scalars:scalars", b"rerun:archetype": b"rerun.archetypes.Scalars",
            b"rerun:component_type": b"rerun.components.Scalar"}
    return pa.field(f"{entity}:Scalars:scalars", pa.list_(pa.float64()), metadata=meta)


_INDEX_FIELDS = (
    pa.field("frame", pa.int64(), metadata={b"rerun:kind": b"index", b"rerun:index_name": b"frame"}),
    pa.field("sim_time", pa.duration("ns"),
             metadata={b"rerun:kind": b"index", b"rerun:index_name": b"sim_time"}),
)


class RowRecorder:
    """Rows of a flat source vector -> several wide entities (``Group``s), batched.

    ``sources``: the order of the flat vector ``add`` takes (truth-row indices, telemetry keys,
    ...). Each group's series are picked and scaled out of it with one fancy-index per row.

    Every ``flush_rows`` rows the block is sent as Arrow record batches holding several
    entities each (``send_record_batch``; rerun splits them into one chunk per entity): one
    call for ``pack`` entities costs about what ``send_columns`` costs for one, measured 3x
    cheaper over 17 entities. The packs wait in ``queue``: with its own queue (the default)
    each ``add`` sends at most one; a shared queue is pumped by its owner, so several recorders
    together still cost one send a frame.
    """

    def __init__(self, rec: rr.RecordingStream, groups: Sequence[Group], sources: Sequence,
                 *, flush_rows: int = FLUSH_ROWS, queue: SendQueue | None = None, pack: int = 6):
        self.rec = rec
        self.groups = tuple(groups)
        self.flush_rows = flush_rows
        self.queue = queue if queue is not None else SendQueue()
        self._own_queue = queue is None
        pos = {s: i for i, s in enumerate(sources)}
        idx, scale, self._slices = [], [], []
        for g in self.groups:
            start = len(idx)
            for src, sc in zip(g.sources, g.scales):
                idx.append(pos[src])
                scale.append(sc)
            self._slices.append(slice(start, len(idx)))
            declare_series(rec, g)
        self._masks = [(pos[g.mask_by], sl) for g, sl in zip(self.groups, self._slices)
                       if g.mask_by is not None]
        self._idx = np.array(idx, dtype=np.int64)
        self._scale = np.array(scale)
        self._ncol = len(idx)
        ids = list(range(len(self.groups)))
        # (packs, their schemas) for the file; the live stream: every entity the same way
        # (RTSIM_LIVE=all), or the chosen ones merged into one entity (``live_entity``)
        self._layouts = [self._packing(ids, pack), self._packing(ids, pack)]
        self.live = None
        live_stream = split_stream(rec)[1]
        if live_stream is not None and rec.live_set is not None:
            self.live = live_entity(self.groups, rec.wants)
            self._layouts[1] = ([], [])
            if self.live is not None:
                by_entity = {g.entity: sl for g, sl in zip(self.groups, self._slices)}
                self._live_cols = np.concatenate([np.arange(by_entity[e].start, by_entity[e].stop)
                                                  for e, _sl in self.live.parts])
                declare_series(live_stream, self.live.group)
        self._offsets: dict[tuple[int, int], pa.Array] = {}
        self._live_pending: list[tuple] = []     # live rows waiting for LIVE_BLOCKS blocks
        self._new_buffers()

    def _packing(self, ids: list[int], pack: int) -> tuple[list, list]:
        packs = [ids[i:i + pack] for i in range(0, len(ids), pack)]
        return packs, [pa.schema([*_INDEX_FIELDS, *(_scalar_field(self.groups[i].entity)
                                                     for i in p)]) for p in packs]

    def _new_buffers(self) -> None:
        # fresh arrays per block: the queued sends keep referring to the previous ones
        self._vals = np.empty((self.flush_rows, self._ncol))
        self._frames = np.empty(self.flush_rows, np.int64)
        self._t_ns = np.empty(self.flush_rows, np.int64)
        self._n = 0

    def add(self, t_s: float, src: np.ndarray) -> None:
        n = self._n
        vals = self._vals
        np.multiply(src[self._idx], self._scale, out=vals[n])
        for m, sl in self._masks:
            if src[m] != src[m]:                          # NaN
                vals[n, sl] = math.nan
        self._t_ns[n] = round(t_s * 1e9)
        self._frames[n] = round(t_s / FRAME_S)
        self._n = n + 1
        if self._own_queue:
            self.queue.pump()
        if self._n == self.flush_rows:
            self._hand_over()

    def _hand_over(self, final: bool = False) -> None:
        """Queue one record-batch send per pack of entities for the rows buffered so far."""
        n = self._n
        if n:
            vals, frames, t_ns = self._vals[:n], self._frames[:n], self._t_ns[:n]
            self._queue_block(frames, t_ns, vals, self.queue.put, final)
            self._new_buffers()
        elif final:
            self._queue_block(self._frames[:0], self._t_ns[:0], self._vals[:0],
                              self.queue.put, final)

    def _queue_block(self, frames, t_ns, vals, put, final: bool = True) -> None:
        """``put`` the sends of one block: every row to the file stream; the live viewer's
        rows (``live_rows``) to the live one, every LIVE_BLOCKS blocks (and at ``final``)."""
        file, live = split_stream(self.rec)
        targets = [] if file is None or not len(frames) else [(file, 0, frames, t_ns, vals)]
        if live is not None and (self._layouts[1][0] or self.live is not None):
            keep = live_rows(frames)
            if keep.any():
                self._live_pending.append((frames[keep], t_ns[keep], vals[keep]))
            if self._live_pending and (final or len(self._live_pending) >= LIVE_BLOCKS):
                parts, self._live_pending = self._live_pending, []
                f, t, v = (np.concatenate(c) for c in zip(*parts))
                if self.live is not None:        # one chunk: every live series of the recorder
                    ent, cols = self.live.entity, self._live_cols
                    put(lambda f=f, t=t, v=v: send_rows(live, ent, f, t, v[:, cols]))
                else:
                    targets.append((live, 1, f, t, v))
        for rec, lay, f, t, v in targets:
            for p in range(len(self._layouts[lay][0])):
                put(lambda p=p, rec=rec, lay=lay, f=f, t=t, v=v:
                    self._send_pack(p, f, t, v, rec, lay))

    def _send_pack(self, p: int, frames: np.ndarray, t_ns: np.ndarray, vals: np.ndarray,
                   rec=None, layout: int = 0) -> None:
        n = len(frames)
        packs, schemas = self._layouts[layout]
        arrays = [pa.array(frames), pa.array(t_ns.astype("timedelta64[ns]"))]
        for i in packs[p]:
            block = np.ascontiguousarray(vals[:, self._slices[i]])
            w = block.shape[1]
            off = self._offsets.get((n, w))
            if off is None:
                off = self._offsets[(n, w)] = pa.array(np.arange(0, n * w + 1, w, dtype=np.int32))
            arrays.append(pa.ListArray.from_arrays(off, pa.array(block.ravel())))
        (rec or self.rec).send_record_batch(
            pa.RecordBatch.from_arrays(arrays, schema=schemas[p]))

    def flush(self) -> None:
        """Send everything buffered now (end of run, or before a viewer must see it)."""
        self._hand_over(final=True)
        self.queue.drain()

    def send_block(self, t_s: np.ndarray, src: np.ndarray) -> None:
        """A whole history at once (batch mode): ``src`` is (rows, sources)."""
        t_s = np.asarray(t_s, dtype=np.float64)
        src = np.asarray(src, dtype=np.float64)
        vals = src[:, self._idx] * self._scale
        for m, sl in self._masks:
            vals[np.isnan(src[:, m]), sl] = math.nan
        self._queue_block(frames_of(t_s), ns_of(t_s), vals, lambda send: send())


class DictRowRecorder(RowRecorder):
    """A ``RowRecorder`` fed with dicts (telemetry): missing keys become NaN (gaps)."""

    def __init__(self, rec: rr.RecordingStream, groups: Sequence[Group], *,
                 flush_rows: int = FLUSH_ROWS, queue: SendQueue | None = None):
        keys: list = []
        for g in groups:
            for k in (*g.sources, *(() if g.mask_by is None else (g.mask_by,))):
                if k not in keys:
                    keys.append(k)
        self.keys = tuple(keys)
        super().__init__(rec, groups, self.keys, flush_rows=flush_rows, queue=queue)
        self._row = np.empty(len(self.keys))

    def add_dict(self, t_s: float, d: Mapping[str, float]) -> None:
        row = self._row
        get = d.get
        for i, k in enumerate(self.keys):
            row[i] = get(k, math.nan)
        self.add(t_s, row)

    def block_from_columns(self, cols: Mapping[str, np.ndarray], n: int) -> np.ndarray:
        """(n, keys) matrix from per-key arrays (FlightRecord.fsw); missing keys NaN."""
        out = np.full((n, len(self.keys)), math.nan)
        for i, k in enumerate(self.keys):
            if k in cols:
                out[:, i] = cols[k]
        return out


_warm = False


def warm_up() -> None:
    """Pay rerun's and pyarrow's first-call costs (about 20 ms) before frame 0, not in it."""
    global _warm
    if _warm:
        return
    f = np.zeros(2, np.int64)
    time_columns(f, f)
    rr.Scalars.columns(scalars=np.zeros((2, 2)))
    rr.LineStrips3D.columns(strips=[np.zeros((2, 3))])
    rr.Arrows3D.columns(origins=np.zeros((2, 3)), vectors=np.zeros((2, 3)))
    rr.TextLog.columns(text=["x"], level=["INFO"])
    _warm = True


@dataclass(frozen=True)
class ReferenceLines:
    """Constant lines an engineer checks a signal against (a limit, a target, a deadline),
    drawn in the signal's view: ``names[i]`` at ``values[i]``."""

    entity: str
    names: tuple[str, ...]
    values: tuple[float, ...]
    colors: tuple[tuple[int, int, int], ...]


QALPHA_LINES = ReferenceLines(
    QALPHA_LIMITS_ENTITY, tuple(f"limit_{int(v)}_deg_psf" for v in QALPHA_LIMITS_DEG_PSF),
    QALPHA_LIMITS_DEG_PSF, ((230, 160, 0), (220, 40, 40)))


def log_reference_lines(rec: rr.RecordingStream, lines: ReferenceLines, t_start_s: float,
                        t_end_s: float, declare: bool = True) -> None:
    """``lines`` as a two-point constant series from ``t_start_s`` to ``t_end_s``.

    Static scalars are not drawn by a time-series view, so the lines are logged at the start
    and at the end of the flight (call again, ``declare=False``, with a later end to extend
    them live)."""
    if declare:
        rec.log(lines.entity, rr.SeriesLines(names=list(lines.names),
                                             colors=[list(c) for c in lines.colors],
                                             widths=[1.5] * len(lines.names)), static=True)
    t = np.array([t_start_s, t_end_s] if t_end_s > t_start_s else [t_start_s])
    send_rows(rec, lines.entity, frames_of(t), ns_of(t),
              np.tile(np.array(lines.values), (t.size, 1)))


def log_qalpha_limits(rec: rr.RecordingStream, t_start_s: float, t_end_s: float) -> None:
    """The 10,000 / 12,000 deg psf q-alpha lines (:func:`log_reference_lines`)."""
    log_reference_lines(rec, QALPHA_LINES, t_start_s, t_end_s)


def log_text_events(rec: rr.RecordingStream, entity: str, t_s: Iterable[float],
                    texts: Iterable[str], level: str = "INFO") -> None:
    """Rare events (steering phase changes) as a text log, stamped on both timelines."""
    t = np.asarray(list(t_s), dtype=np.float64)
    texts = list(texts)
    if not texts:
        return
    rec.send_columns(entity, indexes=time_columns(frames_of(t), ns_of(t)),
                     columns=rr.TextLog.columns(text=texts, level=[level] * len(texts)))
