"""Rerun files on disk: merge and compact (the ``rerun`` CLI's ``rrd merge`` / ``rrd
optimize``), verify, and read back (entity paths, recording ids, chunk counts, scalar
series) with rerun's own reader, no extra packages.

``read_recording`` is the checked reader for files a user hands in (``rtsim export``,
``rtsim compare``): a missing, empty, truncated or foreign file is a ``RecordingError``, one
line naming the file, and a file without its footer (a killed run) is read as a stream and
says so (``Recording.has_footer``)."""
from __future__ import annotations

import os
import re
import subprocess
import uuid
import warnings
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Sequence

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.chunk as rc

from rt_sim.record.binary import child_env, rerun_binary


def _rerun(*args: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([rerun_binary(), *args], capture_output=True, text=True,
                          timeout=timeout_s, env=child_env())


@contextmanager
def written_whole(out: str | Path) -> Iterator[Path]:
    """A temporary path beside ``out`` to write to, renamed to ``out`` when the block ends
    without an exception and removed in any case: ``out`` is never half-written."""
    out = Path(out)
    tmp = out.with_name(f".{out.name}.{os.getpid()}.part")
    try:
        yield tmp
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)


@contextmanager
def recording_file(out: str | Path, app_id: str) -> Iterator[rr.RecordingStream]:
    """A new Rerun recording of ``app_id`` written to ``out``, whole or not at all
    (``written_whole``): flushed and closed when the block ends."""
    with written_whole(out) as tmp:
        rec = rr.RecordingStream(app_id, recording_id=uuid.uuid4().hex)
        rec.set_sinks(rr.FileSink(str(tmp)))
        yield rec
        rec.flush()
        rec.disconnect()


def merge_recordings(parts: Sequence[str | Path], out: str | Path, compact: bool = False) -> Path:
    """Merge .rrd files (same recording id: one recording) into ``out`` (may be a part).

    ``compact``: also merge the many small chunks a linked flight streams (one per entity
    every ``FLUSH_ROWS`` frames) into a few large ones (``rerun rrd optimize``, about 0.2 s
    for a nominal flight): the web viewer ingests a bounded number of chunks per frame, and
    a 3,372-chunk flight took it over 40 s to load where the compacted file (under 300
    chunks) loads at once. ``--continue-on-error``: a part cut short by a killed process
    still contributes what it holds. Written to a temporary file and renamed, so ``out`` is
    never half-written.
    """
    out = Path(out)
    tmp = out.with_name(out.name + ".merging")
    how = ("optimize", "--profile", "live") if compact else ("merge",)
    res = _rerun("rrd", *how, "--continue-on-error", *[str(p) for p in parts], "-o", str(tmp))
    if res.returncode != 0 or not tmp.is_file():
        tmp.unlink(missing_ok=True)
        raise RuntimeError(f"rerun rrd {how[0]} failed: {res.stderr.strip()[-500:]}")
    os.replace(tmp, out)
    return out


def chunk_count(path: str | Path) -> int:
    """Chunks in the recording's data store (what a viewer ingests one by one)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return len(rc.RrdReader(str(path)).stream().to_chunks())


def verify_recording(path: str | Path, check_footers: bool = True) -> tuple[bool, str]:
    """``rerun rrd verify``: (passed, its output)."""
    res = _rerun("rrd", "verify", "--check-footers", "true" if check_footers else "false", str(path))
    return res.returncode == 0, (res.stdout + res.stderr).strip()


def read_scalars(path: str | Path, prefix: str = "/") -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{entity: (sim_time s, values rows x series)}`` of every scalar entity under ``prefix``,
    read with rerun's own reader (no extra packages), sorted by time."""
    parts: dict[str, list] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")           # footer-less files: a whole-file scan, fine
        reader = rc.RrdReader(str(path))
        chunks = reader.stream().to_chunks()
    for ch in chunks:
        ent = ch.entity_path
        if ch.is_static or not ent.startswith(prefix):
            continue
        rb = ch.to_record_batch()
        names = rb.schema.names
        col = next((n for n in names if n.endswith("Scalars:scalars")), None)
        if col is None or "sim_time" not in names:
            continue
        t = rb.column("sim_time").cast(pa.int64()).to_numpy(zero_copy_only=False) * 1e-9
        vals = rb.column(col).to_pylist()
        parts.setdefault(ent, []).append((t, np.array(vals, dtype=np.float64)))
    out = {}
    for ent, lst in parts.items():
        t = np.concatenate([a for a, _ in lst])
        v = np.concatenate([b for _, b in lst])
        order = np.argsort(t, kind="stable")
        out[ent] = (t[order], v[order])
    return out


def recording_ids(path: str | Path) -> list[str]:
    """The recording ids (data stores, blueprints excluded) in an .rrd file."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return [s.recording_id for s in rc.RrdReader(str(path)).recordings()]


def entity_paths(path: str | Path) -> set[str]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {ch.entity_path for ch in rc.RrdReader(str(path)).stream().to_chunks()}


# ---- the checked reader ------------------------------------------------------------------------

class RecordingError(ValueError):
    """A recording that cannot be used: ``str()`` is the one line for the user (exit 2)."""


class TruncatedRecording(RecordingError):
    """A file cut short inside a message (``salvage_recording`` reads what precedes it)."""


@dataclass
class Recording:
    """What an .rrd file holds, as ``read_recording`` found it.

    ``scalars``: ``{entity: (sim_time ns int64, values rows x series)}``, sorted by time;
    ``series``: the series names each scalar entity declared (its static ``SeriesLines`` or
    ``SeriesPoints``); ``texts``: static text documents by entity (``/meta/...``)."""

    path: Path
    application_id: str
    recording_id: str
    has_footer: bool
    scalars: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    series: dict[str, tuple[str, ...]] = field(default_factory=dict)
    texts: dict[str, str] = field(default_factory=dict)


def _reader_error(path: Path, exc: Exception) -> RecordingError:
    """rerun's words for a broken file, as one line naming it."""
    msg = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
    if "Not an RRD file" in msg:
        return RecordingError(f"recording {path}: not a Rerun recording (.rrd) file")
    if "too small" in msg:
        return RecordingError(f"recording {path}: empty or too small to be a recording")
    m = re.search(r"start (\d+), length (\d+)\) exceeds file size \((\d+)\)", msg)
    if m:
        return TruncatedRecording(f"recording {path}: truncated (a message at byte {m[1]} "
                                  f"runs past the end of the file, {m[3]} bytes)")
    return RecordingError(f"recording {path}: cannot be read "
                          f"({msg.removeprefix(f'Failed to read RRD file at {path}: ')[:160]})")


def read_recording(path: str | Path, prefix: str = "/", app_id: str | None = None) -> Recording:
    """Every scalar entity under ``prefix``, its series names and the static texts of one
    recording file, with rerun's own reader.

    Refused (``RecordingError``, one line): a missing file, an empty, truncated or non-Rerun
    one, one with no recording or several, and, with ``app_id``, a recording of another
    application. A file without its footer (a killed process: rerun falls back to a
    whole-file scan) is read as a stream, ``has_footer`` False."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"recording {path}: not found")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            reader = rc.RrdReader(str(path))
            stores = list(reader.recordings())
            chunks = reader.stream().to_chunks() if len(stores) == 1 else []
        except (RuntimeError, ValueError, OSError) as exc:
            raise _reader_error(path, exc) from None
    if len(stores) != 1:
        raise RecordingError(f"recording {path}: holds {len(stores)} recordings, expected one")
    store = stores[0]
    if app_id is not None and store.application_id != app_id:
        raise RecordingError(f"recording {path}: a recording of {store.application_id!r}, "
                             f"not of {app_id!r}")
    footer = not any("no footer" in str(w.message) for w in caught)
    out = Recording(path, store.application_id, store.recording_id, footer)
    parts: dict[str, list] = {}
    for ch in chunks:
        ent = ch.entity_path
        if not ent.startswith(prefix):
            continue
        rb = ch.to_record_batch()
        names = rb.schema.names
        if ch.is_static:
            for n in names:
                if n.endswith(("SeriesLines:names", "SeriesPoints:names")):
                    got = rb.column(n).to_pylist()[-1]
                    if got:
                        out.series[ent] = tuple(got)
                elif n.endswith("TextDocument:text"):
                    got = rb.column(n).to_pylist()[-1]
                    if got:
                        out.texts[ent] = got[0]
            continue
        col = next((n for n in names if n.endswith("Scalars:scalars")), None)
        if col is None or "sim_time" not in names:
            continue
        t = rb.column("sim_time").cast(pa.int64()).to_numpy(zero_copy_only=False)
        vals = rb.column(col).to_pylist()
        parts.setdefault(ent, []).append((t, np.array(vals, dtype=np.float64)))
    for ent, lst in parts.items():
        t = np.concatenate([a for a, _ in lst])
        v = np.concatenate([b for _, b in lst])
        order = np.argsort(t, kind="stable")
        out.scalars[ent] = (t[order], v[order])
    return out


def salvage_recording(path: str | Path, prefix: str = "/", app_id: str | None = None) -> Recording:
    """``read_recording`` of what precedes the cut of a truncated file: ``rerun rrd merge
    --continue-on-error`` copies the whole messages into a temporary file, read in its place
    (``has_footer`` False: the file as it was had none)."""
    import tempfile
    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="rtsim-salvage-") as tmp:
        whole = Path(tmp) / path.name
        try:
            merge_recordings([path], whole)
        except RuntimeError as exc:
            raise RecordingError(f"recording {path}: truncated, and nothing could be "
                                 f"salvaged ({str(exc).splitlines()[0][:120]})") from None
        got = read_recording(whole, prefix, app_id)
    got.path = path
    got.has_footer = False
    return got
