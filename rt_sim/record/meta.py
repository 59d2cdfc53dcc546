"""A recording's ids, paths and static metadata, and the stream that opens it.

One recording from two processes: the plant picks the recording id and writes its own file
at the final path; the flight-software process writes ``<path stem>.fsw.rrd`` with the same
id (``fsw_part_path``); the plant's recorder merges the part into the final file when it
closes (rt_sim/record/live.py). Static ``/meta`` documents: run, scenario TOML, flight-software
parameters, versions and, at the end, the summary.
"""
from __future__ import annotations

import datetime as _dt
import platform
import uuid
from dataclasses import asdict
from pathlib import Path
from typing import Mapping

import rerun as rr

from flight_sw.recorder import APP_ID, make_stream
from rt_sim.provenance import git_commit, versions
from rt_sim.record.blueprint import send_blueprint
from rt_sim.record.space import declare_space, log_scale_axes
from rt_sim.record.summary_text import format_summary

RECORDINGS_DIR = Path("recordings")
FSW_PART_SUFFIX = ".fsw.rrd"         # the flight software's part beside the plant's file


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
    return p.with_name(p.stem + FSW_PART_SUFFIX)


def fsw_params_text(scenario) -> str:
    from flight_sw import core
    from flight_sw.config import FswConfig
    cfg = FswConfig.from_options(scenario.values)
    lines = [f"{k} = {v!r}" for k, v in asdict(cfg).items()]
    lines += ["", "# fixed by the flight software",
              f"control_period_s = {core.T_CONTROL_S}", f"steering_period_s = {core.STEER_PERIOD_S}",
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
