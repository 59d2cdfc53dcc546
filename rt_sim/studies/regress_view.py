"""``rtsim regress --view``: every failing golden in one viewer, beside the flight that failed.

A recording written for the occasion (app ``rtsim``), a tab per failing golden: for each
compared signal, ``/<golden>/<signal>`` holds the golden, the flown signal and the tolerance
band's edges (golden +- (abs + rel |golden|)), and ``/<golden>/<signal>/deviation`` the
deviation with the band about zero. The tab opens on the first signal out of tolerance (the
large view on top, the worst beside it).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from links.messages import FRAME_S
from rt_sim.studies.regress import Report, unit_of
from rt_sim.studies.regress_plots import band

GOLDEN_COLOR = (230, 230, 230)
FLOWN_COLOR = (214, 39, 40)
BAND_COLOR = (120, 200, 100)
NS = 1_000_000_000
SERIES = ("golden - tol", "golden + tol", "golden", "flown")      # each signal's series


def _entity(rep: Report, signal: str) -> str:
    return f"/{rep.name}/{signal}"


def failing_order(rep: Report) -> list[str]:
    """The report's signals, the first out of tolerance first, the worst next, the rest as
    compared."""
    first = [rep.first.signal] + ([rep.worst.signal] if rep.worst.signal != rep.first.signal
                                  else [])
    return first + [s for s in rep.curves.names if s not in first]


def write_failures(reports: Sequence[Report], out: Path) -> Path:
    """The recording of the failing ``reports`` (module docstring), whole or not at all."""
    import rerun as rr

    from links.rr_log import send_rows
    from rt_sim.record.files import recording_file
    failing = [r for r in reports if not r.passed and r.curves is not None]
    with recording_file(out, "rtsim") as rec:
        rec.send_blueprint(failures_blueprint(failing), make_active=True, make_default=True)
        for rep in failing:
            c = rep.curves
            t_ns = np.round(c.t_golden * NS).astype(np.int64)
            frames = np.round(c.t_golden / FRAME_S).astype(np.int64)
            for j, sig in enumerate(c.names):
                g = c.golden[:, j]
                f = np.interp(c.t_golden, c.t_flown, c.flown[:, j], left=np.nan, right=np.nan)
                half = band(g, c.tolerances[sig])
                ent = _entity(rep, sig)
                # the band first, so the golden is drawn over it and the flown over both
                rec.log(ent, rr.SeriesLines(
                    names=list(SERIES),
                    colors=[BAND_COLOR, BAND_COLOR, GOLDEN_COLOR, FLOWN_COLOR],
                    widths=[1.0, 1.0, 2.0, 1.5]), static=True)
                send_rows(rec, ent, frames, t_ns, np.column_stack([g - half, g + half, g, f]))
                rec.log(f"{ent}/deviation", rr.SeriesLines(
                    names=["flown - golden", "-tol", "+tol"],
                    colors=[FLOWN_COLOR, BAND_COLOR, BAND_COLOR]), static=True)
                send_rows(rec, f"{ent}/deviation", frames, t_ns,
                          np.column_stack([f - g, -half, half]))
            rec.log(f"/{rep.name}/report", rr.TextDocument(
                "\n".join(rep.table()), media_type=rr.MediaType.TEXT), static=True)
    return out


def failures_blueprint(failing: Sequence[Report]):
    """A tab per failing golden, opened on its first signal out of tolerance."""
    import rerun.blueprint as rrb

    def view(rep: Report, sig: str, what: str = ""):
        unit = unit_of(sig)
        return rrb.TimeSeriesView(
            name=f"{what}{sig}" + (f" ({unit})" if unit else ""), origin="/",
            contents=[_entity(rep, sig)], plot_legend=rrb.PlotLegend(rrb.Corner2D.LeftTop))

    def deviation(rep: Report, sig: str):
        return rrb.TimeSeriesView(name=f"{sig}: flown - golden, tolerance band",
                                  origin="/", contents=[f"{_entity(rep, sig)}/deviation"])

    tabs = []
    for rep in failing:
        order = failing_order(rep)
        top = rrb.Horizontal(
            rrb.Vertical(view(rep, order[0], "first out of tolerance: "),
                         deviation(rep, order[0]), row_shares=[2, 1]),
            rrb.Vertical(view(rep, order[1], "worst: ") if order[1] == rep.worst.signal
                         else view(rep, order[1]),
                         rrb.TextDocumentView(name="Report", origin=f"/{rep.name}/report"),
                         row_shares=[2, 1]),
            column_shares=[3, 2])
        rest = rrb.Grid(*[view(rep, s) for s in order[2:]], grid_columns=5)
        tabs.append(rrb.Vertical(top, rest, row_shares=[3, 2], name=rep.name))
    return rrb.Blueprint(rrb.Tabs(*tabs, active_tab=0) if tabs else rrb.Grid(),
                         rrb.BlueprintPanel(state="collapsed"),
                         rrb.SelectionPanel(state="collapsed"),
                         rrb.TimePanel(timeline="sim_time", state="collapsed"),
                         auto_views=False)


def view_failures(reports: Sequence[Report], web: bool, *, duration_s: float | None = None,
                  announce=print) -> None:
    """The failing reports in one viewer, served until Ctrl-C; the file removed after."""
    from rt_sim.record.viewer import view_temporary
    viewer = view_temporary(lambda path: write_failures(reports, path), web, "rtsim-regress-")
    names = [r.name for r in reports if not r.passed]
    viewer.wait_until_interrupted(duration_s, ready=lambda: announce(
        f"{viewer.describe()}  (failing: {', '.join(names)}; Ctrl-C to stop)"))
