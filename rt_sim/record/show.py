"""Showing a flight: the viewer a run starts by default, the live recorder a linked flight
streams to (``open_live``), and serving a web viewer until Ctrl-C (``serve_viewer``); a batch
flight is recorded once flown (rt_sim/api.py)."""
from __future__ import annotations

from pathlib import Path

from rt_sim.record.live import PlantRecorder
from rt_sim.record.viewer import start_viewer


def _say(line: str) -> None:
    print(line, flush=True)              # stdout may be a pipe: a line must not wait in a buffer


def default_viewer_mode() -> str:
    """``spawn`` (the web viewer on a headless machine) when run from a terminal, else none:
    a script or a test calling ``rtsim fly`` must not be left serving a viewer."""
    import sys
    return "spawn" if (sys.stdin.isatty() and sys.stdout.isatty()) else "none"


def serve_viewer(viewer, announce=_say, serve_s: float | None = None, serve: bool = True) -> None:
    """Say where the viewer is; a web viewer keeps serving until Ctrl-C or SIGTERM (or
    ``serve_s``), then stops with one line, ``rtsim: viewer stopped``. The interrupt ends
    the serving only: the caller's exit status stays that of the flight. ``serve=False``
    (an interrupted flight): stop the web viewer now, with the same line."""
    web = viewer.mode == "web"
    if web and not serve:
        viewer.wait_until_interrupted(0.0)
        return
    if not web:
        announce(viewer.describe())
        return
    viewer.wait_until_interrupted(serve_s, ready=lambda: announce(
        viewer.describe() + "  (Ctrl-C to stop)"))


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
