"""Showing a flight: start the viewer, record the flight (streaming to it), say where both
are, and serve a web viewer until Ctrl-C; the batch path (``record_and_show``) and the
linked modes' (``open_live``, ``serve_viewer``)."""
from __future__ import annotations

from pathlib import Path

from rt_sim.record.batch import record_flight
from rt_sim.record.live import PlantRecorder
from rt_sim.record.viewer import start_viewer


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
