"""Rerun files on disk: merge and compact (the ``rerun`` CLI's ``rrd merge`` / ``rrd
optimize``), verify, and read back (entity paths, recording ids, chunk counts, scalar
series) with rerun's own reader, no extra packages."""
from __future__ import annotations

import os
import subprocess
import warnings
from pathlib import Path
from typing import Sequence

import numpy as np
import pyarrow as pa
import rerun.chunk as rc

from rt_sim.record.viewer import child_env, rerun_binary


def _rerun(*args: str, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([rerun_binary(), *args], capture_output=True, text=True,
                          timeout=timeout_s, env=child_env())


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
