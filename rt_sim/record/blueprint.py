"""The Rerun blueprint sent with every rtsim recording: the flight at a glance.

Tab "Flight" (active): altitude and downrange, the 3D path with the body axis, gamma vs its
command and gamma_p, alpha truth/estimate/command, q, q-alpha vs the 10,000 / 12,000 deg psf
lines, nozzle commanded vs actual, thrust and mass estimate vs truth and their % errors, and
link timing (linked modes) or Mach and wind (batch). Further tabs: steering detail (predictive
updates, phase), vehicle detail, link, run metadata.

Views include whole entities (see links/rr_log.py for why signals are grouped as they are);
tests check every path named here exists in a recorded flight.
"""
from __future__ import annotations

from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb

APP_ID = "rtsim"


def _ts(name: str, *entities: str, y_range: tuple[float, float] | None = None) -> rrb.TimeSeriesView:
    kwargs = {}
    if y_range is not None:
        kwargs["axis_y"] = rrb.ScalarAxis(range=y_range)
    return rrb.TimeSeriesView(name=name, origin="/", contents=list(entities),
                              plot_legend=rrb.PlotLegend(rrb.Corner2D.LeftTop), **kwargs)


def _path3d() -> rrb.Spatial3DView:
    # latest-at: the path logged up to the cursor and the arrow at it (space.log_path);
    # seen from the side of the pitch plane (-y), z up, framing a nominal 80 kft boost
    return rrb.Spatial3DView(
        name="3D path and body axis", origin="/plant/space",
        eye_controls=rrb.EyeControls3D(position=(20_000.0, -110_000.0, 38_000.0),
                                       look_target=(20_000.0, 0.0, 38_000.0), eye_up=(0.0, 0.0, 1.0)),
    )


def flight_tab(linked: bool) -> rrb.Grid:
    last = (_ts("Frame timing vs the 5 ms command deadline (us)", "/link/timing",
                "/link/deadline") if linked
            else _ts("Mach and wind", "/plant/mach", "/plant/wind", "/fsw/estimate/wind"))
    return rrb.Grid(
        _ts("Altitude and downrange (ft)", "/plant/trajectory"),
        _path3d(),
        _ts("Gamma vs command (deg)", "/plant/gamma", "/fsw/steering"),
        _ts("Alpha vs command (deg)", "/plant/aero/alpha", "/fsw/alpha"),
        _ts("Dynamic pressure q vs its burnout target (psf)", "/plant/aero/q",
            "/fsw/estimate/qbar", "/plant/aero/q_target"),
        _ts("q-alpha (deg psf)", "/plant/aero/qalpha"),
        _ts("q-alpha vs limits (deg psf)", "/plant/aero/qalpha", "/plant/aero/qalpha_limits"),
        _ts("Nozzle commanded vs actual, stops at +-6 deg (deg)", "/plant/nozzle",
            "/fsw/nozzle_cmd", "/plant/nozzle_limits"),
        _ts("Thrust estimate vs truth (lbf)", "/plant/propulsion/thrust", "/fsw/estimate/thrust"),
        _ts("Mass estimate vs truth (slug)", "/plant/propulsion/mass", "/fsw/estimate/mass"),
        _ts("Estimate errors, after the flight (%)", "/fsw/estimate/error_pct"),
        last,
        grid_columns=4, name="Flight",        # 12 views; the phase log is the Steering tab's
    )


def steering_tab() -> rrb.Grid:
    return rrb.Grid(
        _ts("Gamma, gamma_p and predictive updates (deg)", "/plant/gamma", "/fsw/steering",
            "/fsw/predictive/gamma"),
        _ts("Predicted q at burnout Q1/Q2 (psf)", "/fsw/predictive/q"),
        _ts("Thrust scale KB", "/fsw/predictive/kb"),
        _ts("Predicted altitudes (ft)", "/fsw/predictive/altitude"),
        _ts("Burnout time: estimate and prediction (s)", "/fsw/estimate/t_burnout",
            "/fsw/predictive/t_burnout"),
        _ts("Steering phase", "/fsw/phase"),
        _ts("Control gain K_c", "/fsw/control/kc"),
        _ts("Drag factor KD on the stored drag (estimated)", "/fsw/estimate/drag_scale"),
        rrb.TextLogView(name="Phase changes", origin="/fsw/phase_log"),
        grid_columns=4, name="Steering",
    )


def vehicle_tab() -> rrb.Grid:
    return rrb.Grid(
        _ts("Attitude truth (deg)", "/plant/attitude"),
        _ts("Attitude and gamma, flight software (deg)", "/fsw/nav"),
        _ts("Body rates truth vs estimate (deg/s)", "/plant/rates", "/fsw/rates"),
        _ts("Total angle of attack (deg)", "/plant/aero/alpha_total"),
        _ts("Speed (ft/s)", "/plant/speed"),
        _ts("Mach", "/plant/mach"),
        _ts("Wind truth vs estimate (ft/s)", "/plant/wind", "/fsw/estimate/wind"),
        _ts("Delivered thrust and CG", "/plant/propulsion/thrust", "/plant/propulsion/xcg"),
        _ts("Density (slug/ft3)", "/plant/atmosphere/rho"),
        _ts("Pressure (psf)", "/plant/atmosphere/pressure"),
        grid_columns=4, name="Vehicle",
    )


def link_tab() -> rrb.Grid:
    return rrb.Grid(
        _ts("Frame lateness, compute, round trip (us)", "/link/timing"),
        _ts("Late and dropped commands (cumulative count)", "/link/counts"),
        _ts("Command applied by the plant (deg)", "/link/cmd_applied", "/fsw/nozzle_cmd"),
        grid_columns=3, name="Link",
    )


def meta_tab() -> rrb.Grid:
    return rrb.Grid(
        rrb.TextDocumentView(name="Run", origin="/meta/run"),
        rrb.TextDocumentView(name="Flight summary (at the end of the flight)",
                             origin="/meta/summary"),
        rrb.TextDocumentView(name="Scenario (resolved)", origin="/meta/scenario"),
        rrb.TextDocumentView(name="Flight-software parameters", origin="/meta/fsw_params"),
        rrb.TextDocumentView(name="Versions", origin="/meta/versions"),
        grid_columns=3, name="Run",
    )


def build_blueprint(linked: bool = True) -> rrb.Blueprint:
    """The rtsim layout; ``linked`` (frame timing recorded under /link) puts the timing view in
    the first tab and adds the Link tab; without it Mach and wind take its place."""
    tabs = [flight_tab(linked), steering_tab(), vehicle_tab()]
    if linked:
        tabs.append(link_tab())
    tabs.append(meta_tab())
    return _layout(tabs)


def _layout(tabs: list) -> rrb.Blueprint:
    """``tabs`` as rtsim's layout: the first one shown, the side panels and the time panel
    collapsed, following sim_time, no views of the viewer's own choosing."""
    return rrb.Blueprint(
        rrb.Tabs(*tabs, active_tab=0),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="sim_time", play_state="following", state="collapsed"),
        auto_views=False,
    )


def _entities_of(view) -> list[str]:
    contents = getattr(view, "contents", None)
    paths = [str(c) for c in contents] if isinstance(contents, (list, tuple)) else []
    origin = str(getattr(view, "origin", ""))
    if origin and origin != "/":
        paths += [origin, origin + "/path"]     # the 3D view: its path is what moves
    return paths


def live_blueprint(linked: bool = True, wants=None) -> rrb.Blueprint:
    """The layout sent to a live viewer: ``build_blueprint``'s views that show an entity the
    live stream carries (``wants(path)``; None: every entity, the whole layout) that no view
    before them shows, drawing the merged live entities (links/rr_log.py ``live_entity``)
    with only those series visible; the run's documents; nothing else. The web viewer's cost
    is per view drawn and per chunk taken in, the blueprint's own included."""
    if wants is None:
        return build_blueprint(linked)
    merged = live_entities(wants)
    tabs, shown = [], []
    for tab in [flight_tab(linked), steering_tab(), vehicle_tab()] + (
            [link_tab()] if linked else []):
        views = []
        for v in tab.contents:
            live = {e for e in _entities_of(v) if wants(e)}
            if live and not any(live <= s for s in shown):     # nothing a view above shows
                views.append(_live_view(v, live, merged))
                shown.append(live)
        if views:
            tabs.append(rrb.Grid(*views, grid_columns=_columns(len(views)), name=tab.name))
    tabs.append(meta_tab())
    return _layout(tabs)


def live_entities(wants) -> list:
    """The merged live entities (links/rr_log.py ``live_entity``) of the plant's truth, its
    link timing and the flight software's telemetry, as their recorders send them."""
    from flight_sw.recorder import FSW_GROUPS
    from links.rr_log import live_entity
    from rt_sim.record.entities import LINK_GROUPS, PLANT_GROUPS
    return [m for m in (live_entity(g, wants) for g in (PLANT_GROUPS, LINK_GROUPS, FSW_GROUPS))
            if m is not None]


def _live_view(view, live: set, merged: list):
    """``view`` drawing ``live`` (its entities the live stream carries): a time series of
    group entities becomes the merged live entities with only those series visible."""
    if not isinstance(view, rrb.TimeSeriesView):
        return view
    contents, overrides = [], {}
    for m in merged:
        mine = {e for e, _sl in m.parts} & live
        if mine:
            contents.append(m.entity)
            overrides[m.entity] = rr.SeriesLines.from_fields(visible_series=m.visible(mine))
    merged_parts = {e for m in merged for e, _sl in m.parts}
    contents += [e for e in view.contents if e in live and e not in merged_parts]
    return rrb.TimeSeriesView(name=view.name, origin="/", contents=contents, overrides=overrides,
                              plot_legend=rrb.PlotLegend(rrb.Corner2D.LeftTop))


def _columns(n: int) -> int:
    return 1 if n == 1 else 2 if n <= 4 else 3 if n <= 9 else 4


def view_entities(bp_linked: bool = True) -> set[str]:
    """Every entity path the blueprint names (for tests: each must exist in a recording)."""
    paths: set[str] = set()
    for tab in (flight_tab(bp_linked), steering_tab(), vehicle_tab(), link_tab()):
        for view in tab.contents:
            contents = getattr(view, "contents", None)
            if isinstance(contents, (list, tuple)):
                paths.update(str(c) for c in contents)
            origin = str(getattr(view, "origin", ""))
            if origin and origin != "/":
                paths.add(origin)
    return paths


def save_blueprint(path: str | Path, linked: bool = True) -> Path:
    """The blueprint as an ``.rbl`` file (for ``rtsim view`` on a file without one)."""
    build_blueprint(linked).save(APP_ID, str(path))
    return Path(path)


def send_blueprint(rec: rr.RecordingStream, linked: bool = True) -> None:
    """The rtsim layout to ``rec``; a links.rr_log.TeeStream's live stream gets
    ``live_blueprint`` instead."""
    from links.rr_log import split_stream
    file, live = split_stream(rec)
    if file is not None:
        file.send_blueprint(build_blueprint(linked), make_active=True, make_default=True)
    if live is not None:
        live.send_blueprint(live_blueprint(linked, None if rec.live_set is None else rec.wants),
                            make_active=True, make_default=True)


def overlay_blueprint(prefixes, linked: bool = False) -> rrb.Blueprint:
    """The rtsim layout for several flights overlaid (``rtsim compare``): ``overlay_tabs``."""
    return rrb.Blueprint(
        rrb.Tabs(*overlay_tabs(prefixes, linked), active_tab=0),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="sim_time", state="collapsed"),
        auto_views=False,
    )


def overlay_tabs(prefixes, linked: bool = False) -> list[rrb.Grid]:
    """Every time-series view of the Flight, Steering and Vehicle tabs (and Link,
    ``linked``), holding the same entities of each run under its prefix (``/run1``,
    ``/run2``, ...); the 3D view gives its place to the list of runs (``/runs``); a last tab
    holds each run's metadata."""
    def expand(view):
        if isinstance(view, rrb.TimeSeriesView):
            return _ts(view.name, *[f"{p}{e}" for e in view.contents for p in prefixes])
        if isinstance(view, rrb.Spatial3DView):
            return rrb.TextDocumentView(name="Runs compared", origin="/runs")
        return None                                  # the phase log: one per run, left out

    tabs = [flight_tab(linked), steering_tab(), vehicle_tab()] + ([link_tab()] if linked else [])
    grids = []
    for tab in tabs:
        views = [v for v in (expand(v) for v in tab.contents) if v is not None]
        grids.append(rrb.Grid(*views, grid_columns=4 if len(views) > 3 else 3, name=tab.name))
    meta = [rrb.TextDocumentView(name=f"Run {p.strip('/')}", origin=f"{p}/meta/run")
            for p in prefixes]
    grids.append(rrb.Grid(*meta, grid_columns=min(3, len(meta)), name="Runs"))
    return grids
