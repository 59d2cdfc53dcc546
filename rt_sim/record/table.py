"""A flight's telemetry as one table: a column per scalar signal on the ``sim_time`` index.

The vocabulary is the recording's: a column is named ``<entity path>/<series>``, the entity
and series name the viewer shows (``plant/trajectory/alt_ft``, ``fsw/nav/gamma_deg``; the
series names carry their units, links/rr_log.py); ``column_name`` (rt_sim/record/names.py) is
its one definition.
Both sources give the same table:

* ``recording_table(path)``: an .rrd read back (``rt_sim.record.files.read_recording``),
  the series names each entity declared in the file itself;
* ``flight_table(record)``: a ``FlightRecord``, through the groups the recorder sends
  (PLANT_GROUPS, LINK_GROUPS, ERROR_GROUP, FSW_GROUPS, PRED_GROUPS) and the same arithmetic,
  so a batch flight's table equals its recording's, value for value.

Rows: the union of every signal's stamps (truth rows at t_{k+1}, flight-software rows at t_k,
steering-cycle signals every 10th frame), ``frame`` (the 10 ms tick) and ``sim_time_s``; a
signal without a sample at a row is NaN there. The reference lines (q-alpha limits, targeted
q, nozzle stops, command deadline) are constants, not signals: they go into the metadata
beside the run's (scenario, flight-software parameters, commit, run id).

``write_table`` writes CSV (the metadata as ``#`` comment lines before the header: pandas
``read_csv(path, comment="#")``, or pyarrow with ``skip_rows`` = the count the first line
gives) or Parquet (the metadata in the schema's, each column's entity, series and unit in its
field's), through pyarrow, to a temporary file renamed into place.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
import pyarrow as pa

from flight_sw.recorder import FSW_GROUPS, PRED_GROUPS, update_row
from links.messages import FRAME_PERIOD_NS
from links.rr_log import QALPHA_LIMITS_ENTITY, ns_of
from rt_sim.record.files import (Recording, RecordingError, TruncatedRecording, read_recording,
                                 salvage_recording, written_whole)
from rt_sim.record.batch import timing_block
from rt_sim.record.derived import recorded_estimate_errors
from rt_sim.record.entities import (DEADLINE_ENTITY, ERROR_GROUP, LINK_GROUPS, LINK_SOURCES,
                                    NOZZLE_LIMITS_ENTITY, PLANT_GROUPS, Q_TARGET_ENTITY,
                                    TRUTH_SOURCES, reference_lines)
from rt_sim.record.meta import fsw_part_path, fsw_params_text
from rt_sim.record.names import column_name, unit_of

APP_ID = "rtsim"
INDEX_COLUMNS = ("frame", "sim_time_s")
FORMATS = ("csv", "parquet")
FRAME_NS = FRAME_PERIOD_NS
REFERENCE_ENTITIES = (QALPHA_LIMITS_ENTITY, Q_TARGET_ENTITY, NOZZLE_LIMITS_ENTITY,
                      DEADLINE_ENTITY)
# the groups a flight is recorded with, in the table's column order
SIGNAL_GROUPS = (*PLANT_GROUPS, *LINK_GROUPS, *FSW_GROUPS, ERROR_GROUP, *PRED_GROUPS)
_ENTITY_ORDER = {g.entity: i for i, g in enumerate(SIGNAL_GROUPS)}
_SERIES = {g.entity: g.series for g in SIGNAL_GROUPS}
# the metadata every table carries (empty when its source does not know one)
META_KEYS = ("source", "complete", "notes", "run_id", "recording_id", "mode", "git_commit",
             "scenario", "steering", "started", "host", "scenario_toml", "fsw_params",
             "versions", "summary", "reference_lines")

@dataclass
class FlightTable:
    """Signals on one time index. ``t_ns``: the rows' sim times; ``columns``: name -> float64
    values (NaN: no sample there), in vocabulary order; ``entity``/``series``: each column's;
    ``meta``: META_KEYS -> text."""

    t_ns: np.ndarray
    columns: dict[str, np.ndarray]
    entity: dict[str, str]
    series: dict[str, str]
    meta: dict[str, str] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return self.meta.get("complete", "true") == "true"

    def to_arrow(self, with_field_meta: bool = True) -> pa.Table:
        frame = np.round(self.t_ns / FRAME_NS).astype(np.int64)
        fields = [pa.field("frame", pa.int64()), pa.field("sim_time_s", pa.float64())]
        arrays = [pa.array(frame), pa.array(self.t_ns / 1e9)]
        for name, vals in self.columns.items():
            md = None
            if with_field_meta:
                md = {"entity": self.entity[name], "series": self.series[name],
                      "unit": unit_of(self.series[name])}
            fields.append(pa.field(name, pa.float64(), metadata=md))
            arrays.append(pa.array(vals, type=pa.float64()))
        meta = {f"rtsim.{k}": v for k, v in self.meta.items()}
        return pa.Table.from_arrays(arrays, schema=pa.schema(fields, metadata=meta))


def _assemble(signals: Iterable[tuple[str, Iterable[str], np.ndarray, np.ndarray]],
              meta: Mapping[str, str]) -> FlightTable:
    """(entity, series names, t_ns, rows x series) per entity -> one table on the union of
    the stamps, columns in vocabulary order (entities it does not know after, by path)."""
    signals = sorted(signals, key=lambda s: (_ENTITY_ORDER.get(s[0], len(_ENTITY_ORDER)), s[0]))
    stamps = [np.asarray(t, dtype=np.int64) for _e, _n, t, _v in signals]
    t_all = np.unique(np.concatenate(stamps)) if stamps else np.empty(0, np.int64)
    columns, entity, series = {}, {}, {}
    for (ent, names, _t, vals), t in zip(signals, stamps):
        vals = np.asarray(vals, dtype=np.float64).reshape(len(t), -1)
        # a stamp sent twice (a linked run's reference lines, re-sent): the last one holds
        t_u, last = np.unique(t[::-1], return_index=True)
        rows = len(t) - 1 - last
        at = np.searchsorted(t_all, t_u)
        for j, name in enumerate(names):
            col = np.full(t_all.size, math.nan)
            col[at] = vals[rows, j]
            cname = column_name(ent, name)
            columns[cname], entity[cname], series[cname] = col, ent, name
    return FlightTable(t_all, columns, entity, series, dict(meta))


# ---- from a FlightRecord ------------------------------------------------------------------------

def _group_block(groups, sources, src: np.ndarray):
    """(group, rows x series) of each group from a (rows, sources) block, as
    ``RowRecorder.send_block`` computes it (the same products, the same masks)."""
    pos = {s: i for i, s in enumerate(sources)}
    for g in groups:
        vals = np.stack([src[:, pos[s]] * sc for s, sc in zip(g.sources, g.scales)], 1)
        if g.mask_by is not None:
            vals[np.isnan(src[:, pos[g.mask_by]])] = math.nan
        yield g, vals


def flight_table(record, run_id: str = "", reference: bool = True) -> FlightTable:
    """The table of a ``FlightRecord``: every signal its recording (``record_flight``) holds,
    from the same groups and arithmetic."""
    from rt_sim.provenance import git_commit
    signals = []
    n = len(record.fsw_t_s)
    truth_ns, fsw_ns = ns_of(record.truth_t_s), ns_of(record.fsw_t_s)
    if len(record.truth_t_s):
        for g, vals in _group_block(PLANT_GROUPS, TRUTH_SOURCES, np.asarray(record.truth)):
            signals.append((g.entity, g.series, truth_ns, vals))
    keys = sorted({s for g in FSW_GROUPS for s in (*g.sources, g.mask_by) if s is not None})
    if n:
        fsw = np.stack([np.asarray(record.fsw[k], dtype=np.float64) if k in record.fsw
                        else np.full(n, math.nan) for k in keys], 1)
        for g, vals in _group_block(FSW_GROUPS, keys, fsw):
            signals.append((g.entity, g.series, fsw_ns, vals))
    if record.timing and n:
        for g, vals in _group_block(LINK_GROUPS, LINK_SOURCES, timing_block(record)):
            signals.append((g.entity, g.series, fsw_ns, vals))
    t_err, f_err, m_err = recorded_estimate_errors(record)
    if t_err.size:
        signals.append((ERROR_GROUP.entity, ERROR_GROUP.series, ns_of(t_err),
                        np.stack([f_err, m_err], 1)))
    ups = record.predictive_updates
    if ups:
        rows = [update_row(u) for u in ups]
        t_up = ns_of([u.t_a_s for u in ups])
        for g in PRED_GROUPS:
            vals = np.array([[r.get(s, math.nan) * sc for s, sc in zip(g.sources, g.scales)]
                             for r in rows])
            signals.append((g.entity, g.series, t_up, vals))
    scn = record.scenario
    lines = reference_lines(scn, bool(record.timing)) if reference else ()
    meta = {"source": "FlightRecord", "complete": "true", "notes": "", "run_id": run_id,
            "mode": str(record.summary.get("mode", "")), "git_commit": git_commit(),
            "scenario": scn.name, "steering": str(scn["fsw.steering"]),
            "scenario_toml": scn.to_toml(), "fsw_params": fsw_params_text(scn),
            "reference_lines": _reference_text(
                (column_name(rl.entity, nm), v) for rl in lines
                for nm, v in zip(rl.names, rl.values))}
    return _assemble(signals, meta)


def _reference_text(pairs) -> str:
    return json.dumps({k: float(v) for k, v in pairs}, sort_keys=True)


# ---- from a recording ----------------------------------------------------------------------------

_RUN_LINE = re.compile(r"^- \*\*(\w+)\*\*: `(.*)`$")


def run_fields(markdown: str) -> dict[str, str]:
    """``/meta/run``'s ``- **key**: `value` `` lines as a dict."""
    out = {}
    for line in markdown.splitlines():
        m = _RUN_LINE.match(line.strip())
        if m:
            out[m[1]] = m[2]
    return out


def _scenario_fields(toml_text: str) -> tuple[str, str]:
    import tomllib
    try:
        table = tomllib.loads(toml_text)
    except tomllib.TOMLDecodeError:
        return "", ""
    return str(table.get("name", "")), str(table.get("fsw", {}).get("steering", ""))


def _read(path: Path, salvage: bool) -> tuple[Recording, bool]:
    """(the recording, whether it was cut short and salvaged)."""
    try:
        return read_recording(path, "/", app_id=APP_ID), False
    except TruncatedRecording as exc:
        if not salvage:
            raise TruncatedRecording(f"{exc}; --salvage reads what precedes the cut") from None
        return salvage_recording(path, "/", app_id=APP_ID), True


def recording_table(path: str | Path, prefix: str = "/", salvage: bool = False) -> FlightTable:
    """The table of an rtsim recording: every scalar signal under ``prefix`` of both
    processes, and the run's metadata.

    A killed run is exported as far as it got: its file without a footer, and the flight
    software's part (``<stem>.fsw.rrd``) still beside it, unmerged, read too (salvaged if its
    process was killed inside a message, as the plant's merge would). A file cut inside a
    message is refused unless ``salvage``: then what precedes the cut. What is missing is
    said in ``meta["notes"]`` and ``meta["complete"]`` is "false". Bad input: a
    ``RecordingError`` (one line)."""
    path = Path(path)
    main, cut = _read(path, salvage)
    parts = [main]
    notes = [f"{path.name} is cut short (what precedes the cut was read)"] if cut else []
    part = fsw_part_path(path)
    if part.is_file():
        got, part_cut = _read(part, True)
        if got.recording_id != main.recording_id:
            raise RecordingError(f"recording {part}: of recording {got.recording_id}, not "
                                 f"{main.recording_id} ({path}'s)")
        parts.append(got)
        notes.append(f"the flight software's part {part.name} was never merged (read too"
                     f"{', cut short' if part_cut else ''})")
    if not main.has_footer and not cut:
        notes.append(f"{path.name} has no footer (its process did not close it)")
    if "/meta/summary" not in main.texts:
        notes.append("no flight summary recorded (the flight did not finish recording)")
    signals, refs = [], []
    held: dict[str, list] = {}                # an entity in both files: its rows joined
    for rec in parts:
        for ent, (t, vals) in rec.scalars.items():
            held.setdefault(ent, []).append((rec, t, vals))
    for ent, pieces in held.items():
        pieces = [p for p in pieces if p[2].shape[1:] == pieces[0][2].shape[1:]]
        t = np.concatenate([p[1] for p in pieces])
        vals = np.concatenate([p[2] for p in pieces])
        order = np.argsort(t, kind="stable")
        t, vals = t[order], vals[order]
        # the file's own names; a file cut short may hold the rows but not the static names
        # (sent later): then the recorder's
        names = next((p.series[ent] for p in parts if ent in p.series), None)
        if names is None and ent in _SERIES:
            names = _SERIES[ent]
        if names is None or len(names) != vals.shape[1]:
            names = tuple(f"{ent.rsplit('/', 1)[-1]}_{j}" for j in range(vals.shape[1]))
        if ent in REFERENCE_ENTITIES:
            refs += [(column_name(ent, nm), v) for nm, v in zip(names, vals[-1])]
        elif ent.startswith(prefix):
            signals.append((ent, names, t, vals))
    if not signals:
        raise RecordingError(f"recording {path}: no scalar signal under {prefix}")
    run = run_fields(main.texts.get("/meta/run", ""))
    scn_toml = main.texts.get("/meta/scenario", "")
    name, steering = _scenario_fields(scn_toml)
    complete = not notes
    meta = {"source": str(path), "complete": "true" if complete else "false",
            "notes": "; ".join(notes), "run_id": run.get("run_id", ""),
            "recording_id": main.recording_id, "mode": run.get("mode", ""),
            "git_commit": run.get("git_commit", ""), "scenario": name, "steering": steering,
            "started": run.get("started", ""), "host": run.get("host", ""),
            "scenario_toml": scn_toml, "fsw_params": main.texts.get("/meta/fsw_params", ""),
            "versions": main.texts.get("/meta/versions", ""),
            "summary": main.texts.get("/meta/summary", ""),
            "reference_lines": _reference_text(refs)}
    return _assemble(signals, meta)


# ---- writing -------------------------------------------------------------------------------------

def csv_header(table: FlightTable) -> list[str]:
    """The comment lines before a CSV's header row: the count first, then the metadata (one
    ``# key: value`` line each; multi-line texts under ``# key:``, indented)."""
    lines = []
    for key in META_KEYS:
        text = table.meta.get(key, "")
        if "\n" in text.strip():
            lines.append(f"# {key}:")
            lines += [f"#   {ln}" if ln else "#" for ln in text.rstrip("\n").splitlines()]
        else:
            lines.append(f"# {key}: {text.strip()}")
    units = ", ".join(f"{name} [{unit_of(table.series[name]) or '-'}]" for name in table.columns)
    lines.append(f"# units: frame [10 ms tick], sim_time_s [s], {units}")
    first = f"# rtsim export: {len(lines) + 1} comment lines, then the header row and " \
            f"{table.t_ns.size} rows"
    return [first, *lines]


def write_table(table: FlightTable, out: str | Path, fmt: str) -> Path:
    """``table`` as CSV or Parquet at ``out``, written whole or not at all (a temporary file
    beside it, renamed)."""
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq
    if fmt not in FORMATS:
        raise ValueError(f"--to {fmt}: expected one of {', '.join(FORMATS)}")
    out = Path(out)
    with written_whole(out) as tmp:
        if fmt == "csv":
            with open(tmp, "wb") as f:
                f.write(("\n".join(csv_header(table)) + "\n").encode())
                pcsv.write_csv(table.to_arrow(with_field_meta=False), f)
        else:
            pq.write_table(table.to_arrow(), tmp)
    return out


def read_csv(path: str | Path) -> pa.Table:
    """An exported CSV back as a pyarrow table (the comment lines skipped, every signal
    float64 even where it is NaN throughout)."""
    import pyarrow.csv as pcsv
    path = Path(path)
    with open(path, "rb") as f:
        first = f.readline().decode(errors="replace")
        m = re.match(r"# rtsim export: (\d+) comment lines", first)
        if not m:
            raise RecordingError(f"{path}: not an rtsim export (no '# rtsim export' line)")
        n = int(m[1])
        for _ in range(n - 1):
            f.readline()
        header = f.readline().decode().strip()
    names = [h.strip('"') for h in header.split(",")]
    types = {nm: (pa.int64() if nm == "frame" else pa.float64()) for nm in names}
    return pcsv.read_csv(path, read_options=pcsv.ReadOptions(skip_rows=n),
                         convert_options=pcsv.ConvertOptions(column_types=types))
