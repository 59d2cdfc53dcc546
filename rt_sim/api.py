"""rtsim from Python: ``fly``, ``montecarlo`` and ``regress``, the one way in.

    import rt_sim
    rec = rt_sim.fly("nominal", set={"wind.profile": "thesis99"})
    rec.summary.q_err_psf, rec.summary.outcome, rec.fsw["alpha_est_rad"]

``rtsim fly`` is a thin layer over ``fly_scenario`` (rt_sim/cli/main.py): the command line and
a script fly one path, the mode's wiring (rt_sim/run/wiring.py). A flight returns its
``FlightRecord`` (rt_sim/run/flight.py): the typed summary (``FlightSummary``, its
``outcome``), truth by frame (``truth``, columns ``rt_sim.plant.kernel.T_*``) and the flight
software's telemetry as named numpy columns (``fsw``). Options are ``FlyOptions`` and
``LinkOptions`` (rt_sim/run/options.py). Errors are what the command line prints as one
line: ``OptionError`` / ``ValueError`` for bad input, ``StartFault`` for a linked run that
never reached frame 0. The recording and the viewer (rerun) are loaded only when asked for.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from rt_sim.run import wiring
from rt_sim.run.flight import FlightRecord
from rt_sim.run.options import VIEWER_SETTLE_S, VIEWER_WAIT_S, FlyOptions, LinkOptions
from rt_sim.scenario import Scenario, load_scenario

DRILL_KEYS = ("fault.kill_fsw_at_s", "fault.stop_fsw_at_s")


def scenario_of(scenario: str | Path | Scenario, steering: str | None = None,
                set: Mapping[str, Any] | Iterable[str] | None = None) -> Scenario:
    """A scenario: a built-in name or a .toml path with ``set`` over it (``{key: value}`` or
    ``["key=value", ...]``, as ``--set``) and ``steering`` (``fsw.steering``) last; a
    ``Scenario`` as it is (then neither may be given)."""
    if isinstance(scenario, Scenario):
        if set or steering:
            raise ValueError("set and steering apply to a scenario by name or path, not to "
                             "a Scenario already loaded")
        return scenario
    if isinstance(set, Mapping):
        overrides: dict | list = dict(set)
        if steering:
            overrides["fsw.steering"] = steering
    else:
        if isinstance(set, str):
            raise ValueError(f"set {set!r}: a mapping {{key: value}} or a list of "
                             "'key=value' strings, not one string")
        overrides = list(set or [])
        if steering:
            overrides.append(f"fsw.steering={steering}")
    return load_scenario(str(scenario), overrides)


def check_flight(scn: Scenario, opts: FlyOptions) -> None:
    """What a flight's options cannot do together: refused before anything starts."""
    if opts.no_record and (opts.record or opts.viewer not in (None, "none")):
        flag = f"--record {opts.record}" if opts.record else f"--viewer {opts.viewer}"
        raise ValueError(f"{flag} and --no-record: choose one (--no-record: no recording, "
                         "no viewer)")
    linked = wiring.wiring_of(opts.mode).linked
    for key in DRILL_KEYS:
        if scn[key] > 0.0 and not linked:
            raise ValueError(f"{key}: a fault drill needs a flight-software process "
                             f"(--mode {' or '.join(wiring.linked_modes())}), not --mode "
                             f"{opts.mode}")
        if scn[key] > 0.0 and opts.fsw == "external":
            raise ValueError(f"{key}: a fault drill needs a flight software rtsim starts, "
                             "not --fsw external")


def _live_sink(scn: Scenario, opts: FlyOptions):
    """The recorder a linked flight streams to, opened when the run has its ids."""
    def open_sink(run_id: str, recording_id: str):
        from rt_sim.record.show import open_live            # rerun: only when recording
        return open_live(run_id, recording_id, scn, opts.mode, opts.record, opts.viewer)
    return open_sink


def _record_whole(rec: FlightRecord, opts: FlyOptions) -> None:
    """A flight in this process, recorded after it flew (streamed to the viewer, if any)."""
    from rt_sim.record.batch import record_flight
    from rt_sim.record.show import default_viewer_mode
    from rt_sim.record.viewer import start_viewer
    viewer = start_viewer(opts.viewer or default_viewer_mode())
    try:
        out = record_flight(rec, opts.record, viewer)
    except BaseException:
        if viewer is not None:
            viewer.stop()
        raise
    print(f"recording: {out}", flush=True)
    rec.summary.recording = str(out)
    rec.viewer = viewer


def fly_scenario(scn: Scenario, opts: FlyOptions) -> FlightRecord:
    """Fly ``scn`` as ``opts`` say, recorded unless ``opts.no_record``: a linked flight live
    (its viewer, if any, from frame 0), a batch one once flown. A viewer left running is
    ``rec.viewer`` (``rt_sim.record.show.serve_viewer`` serves or stops it)."""
    check_flight(scn, opts)
    linked = wiring.wiring_of(opts.mode).linked
    sink = _live_sink(scn, opts) if linked and not opts.no_record else None
    rec = wiring.fly(scn, opts, sink)
    if not linked and not opts.no_record:
        _record_whole(rec, opts)
    return rec


def fly(scenario: str | Path | Scenario = "nominal", mode: str = "batch", *,
        steering: str | None = None, set: Mapping[str, Any] | Iterable[str] | None = None,
        fsw: str | None = None, record: str | Path | bool | None = None,
        viewer: str | bool = False, mission: str | Path | None = None,
        link: LinkOptions | None = None, viewer_wait_s: float = VIEWER_WAIT_S,
        viewer_settle_s: float = VIEWER_SETTLE_S) -> FlightRecord:
    """Fly one scenario and return its ``FlightRecord``.

    ``mode``: batch (in this process, the fastest), lockstep or realtime (the flight software
    in its own process over zenoh; ``fsw``: builtin, a command, or external; ``link``: the
    rest of how it is reached, ``LinkOptions``). ``set``: scenario keys, ``{key: value}`` or
    ``["key=value"]``; ``steering``: ``fsw.steering``. ``record``: a recording's path (True:
    recordings/<time>-<scenario>-<steering>.rrd; None or False: none). ``viewer``: "spawn",
    "web" (127.0.0.1) or True (spawn from a terminal, else none): it is left running as
    ``rec.viewer``; with the web viewer a linked flight's clock waits up to ``viewer_wait_s``
    for a page to connect, then ``viewer_settle_s`` (0: no wait; ``rtsim fly --viewer-wait``).
    ``mission``: a mission data load file (docs/MISSION.md)."""
    scn = scenario_of(scenario, steering, set)
    if isinstance(viewer, bool):
        viewer_mode = None if viewer else "none"
    else:
        viewer_mode = viewer
    if fsw is not None and not wiring.wiring_of(mode).linked:
        raise ValueError(f"fsw {fsw!r}: a flight software process needs mode "
                         f"{' or '.join(wiring.linked_modes())}, not {mode}")
    no_record = record in (None, False) and viewer_mode == "none"
    if record in (None, False) and viewer_mode != "none":
        raise ValueError("viewer: a viewer shows a recording; give record= too")
    link = link or LinkOptions()
    if fsw is not None:
        link = dataclasses.replace(link, fsw=fsw)
    opts = FlyOptions(mode=mode, record=None if record in (None, True, False) else str(record),
                      no_record=no_record, viewer=viewer_mode,
                      mission=None if mission is None else str(mission),
                      viewer_wait_s=viewer_wait_s, viewer_settle_s=viewer_settle_s,
                      **dataclasses.asdict(link))
    return fly_scenario(scn, opts)


def montecarlo(runs: int | None = None, seed: int = 0, *, steering: str = "predictive",
               scenario: str = "nominal", set: Iterable[str] = (),
               dispersions=None, engine=None, scheduler: str = "inprocess",
               workers: int = 2, progress: bool = False):
    """Fly runs 0..runs-1 of Monte Carlo campaign ``seed`` (each reproducible from (seed,
    index): ``rtsim fly --montecarlo S:INDEX``) and return its ``MonteCarloResult``:
    ``.stats`` (the statistics), ``.records`` (each run's draws and summary). ``runs`` None: the standard 1,705. ``dispersions``: a dispersion TOML's
    path or a loaded ``DispersionSet`` (default the package's). On ``engine`` (a started
    rt_sim.studies.distributed.Engine), else one made from ``scheduler`` (default: this
    process, serially; None: an embedded loopback Dask cluster of ``workers``; or
    tcp://HOST:PORT)."""
    from rt_sim.studies import montecarlo as mc          # dask's engine: only here
    from rt_sim.studies.montecarlo_stats import STANDARD_RUNS
    from rt_sim.studies.dispersions import DispersionSet, load_dispersions
    from rt_sim.studies.distributed import Engine
    runs = STANDARD_RUNS if runs is None else runs
    dset = (dispersions if isinstance(dispersions, DispersionSet) else
            load_dispersions(None if dispersions is None else str(dispersions)))
    if engine is not None:
        return mc.run_campaign(runs, seed, steering, scenario, dset, engine, list(set))
    with Engine(scheduler, n_workers=workers, progress=progress) as own:
        return mc.run_campaign(runs, seed, steering, scenario, dset, own, list(set))


def regress(set: Iterable[str] = (), mode: str = "lockstep", only: Iterable[str] = ()):
    """Re-fly the golden runs (recordings/golden/) in ``mode`` with ``set`` over each and
    compare them signal by signal: one ``Report`` per golden (``.passed``, ``.first``,
    ``.worst``, ``.table()``)."""
    from rt_sim.studies import regress as rg
    return rg.regress(list(set), mode=mode, only=list(only) or None)
