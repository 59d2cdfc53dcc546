"""``rtsim compare``: flights side by side, from their recordings.

``plot_runs`` draws the main signals of every run overlaid, one colour a run (named by its
scenario, steering law and commit), for a report or a pull request: q against the targeted q
at burnout, q-alpha against its limits, alpha and gamma against their commands, the nozzle
against its stops, and the thrust and mass estimates against the truth. The runs are read
as tables (rt_sim/record/table.py): the same columns ``rtsim export`` writes.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from links.messages import FRAME_PERIOD_NS
from rt_sim.record.files import recording_file, written_whole
from rt_sim.record.table import FlightTable, recording_table

PLOT_SUFFIXES = (".png", ".pdf", ".svg")


@dataclass(frozen=True)
class Panel:
    """One plot: ``signals`` are (column, role) drawn per run (role: its line style and its
    legend word), ``references`` the reference-line columns drawn as horizontal lines."""

    title: str
    signals: tuple[tuple[str, str], ...]
    references: tuple[str, ...] = ()


# the main signals: the Flight tab's views a GNC engineer compares first
PANELS = (
    Panel("Dynamic pressure q vs its burnout target (psf)",
          (("plant/aero/q/qbar_psf", "truth"),),
          ("plant/aero/q_target/q_desired_psf",)),
    Panel("q-alpha vs limits (deg psf)", (("plant/aero/qalpha/qalpha_deg_psf", "truth"),),
          ("plant/aero/qalpha_limits/limit_10000_deg_psf",
           "plant/aero/qalpha_limits/limit_12000_deg_psf")),
    Panel("Alpha vs command (deg)", (("plant/aero/alpha/alpha_deg", "truth"),
                                     ("fsw/alpha/alpha_cmd_deg", "command"))),
    # the command is the velocity's elevation; the pitch-plane angle lies above it when the
    # velocity leaves the plane (a cross wind's drift), and is all a recording before the
    # elevation was logged has
    Panel("Gamma vs command (deg)", (("plant/gamma/gamma_elev_deg", "truth"),
                                     ("plant/gamma/gamma_deg", "pitch plane"),
                                     ("fsw/steering/gamma_cmd_deg", "command"))),
    Panel("Nozzle pitch, commanded vs actual (deg)",
          (("plant/nozzle/pitch_deg", "truth"), ("fsw/nozzle_cmd/pitch_cmd_deg", "command")),
          ("plant/nozzle_limits/stop_+6_deg", "plant/nozzle_limits/stop_-6_deg")),
    Panel("Vacuum thrust, estimate vs truth (lbf)",
          (("plant/propulsion/thrust/thrust_vac_lbf", "truth"),
           ("fsw/estimate/thrust/thrust_est_lbf", "estimate"))),
    Panel("Mass, estimate vs truth (slug)",
          (("plant/propulsion/mass/mass_slug", "truth"),
           ("fsw/estimate/mass/mass_est_slug", "estimate"))),
    Panel("Estimate errors (%)", (("fsw/estimate/error_pct/thrust_err_pct", "thrust"),
                                  ("fsw/estimate/error_pct/mass_err_pct", "mass"))),
)
STYLE = {"truth": "-", "pitch plane": ":", "command": "--", "estimate": "--", "thrust": "-",
         "mass": ":"}


def run_label(table: FlightTable) -> str:
    """``scenario/steering/commit`` (the commit's first 8 digits, ``+`` if modified)."""
    m = table.meta
    commit = m.get("git_commit", "") or "unknown"
    short = commit.split()[0][:8] + ("+" if "modified" in commit else "")
    return f"{m.get('scenario') or '?'}/{m.get('steering') or '?'}/{short}"


def run_labels(tables: Sequence[FlightTable], paths: Sequence[Path]) -> list[str]:
    """Each run's label; where two would read the same, the file's name is added."""
    labels = [run_label(t) for t in tables]
    return [f"{lab} ({Path(p).name})" if labels.count(lab) > 1 else lab
            for lab, p in zip(labels, paths)]


def read_runs(paths: Sequence[str | Path]) -> list[FlightTable]:
    """The recordings as tables; any bad one refused (RecordingError, one line) before
    anything is drawn."""
    return [recording_table(p) for p in paths]


def check_plot_path(out: Path) -> None:
    if out.suffix.lower() not in PLOT_SUFFIXES:
        raise ValueError(f"--plot {out}: expected a {', '.join(PLOT_SUFFIXES)} file")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise ValueError(f"--plot {out}: directory {parent} does not exist")


def save_figure(fig, out: Path) -> Path:
    """``fig`` to ``out`` (format from its suffix), whole or not at all, and closed."""
    from rt_sim.plotting import pyplot
    try:
        with written_whole(out) as tmp:
            fig.savefig(tmp, dpi=110, format=out.suffix.lstrip(".").lower())
    finally:
        pyplot().close(fig)
    return out


def plot_runs(tables: Sequence[FlightTable], labels: Sequence[str], out: str | Path) -> Path:
    """The PANELS of every run overlaid, into ``out`` (.png, .pdf or .svg)."""
    from rt_sim.plotting import pyplot
    out = Path(out)
    check_plot_path(out)
    plt = pyplot()
    from matplotlib.lines import Line2D
    cols = 2
    rows = (len(PANELS) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(13, 3.1 * rows), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, panel in zip(axes.flat, PANELS):
        refs: dict[float, str] = {}
        roles: dict[str, str] = {}
        for i, (tab, label) in enumerate(zip(tables, labels)):
            t = tab.t_ns / 1e9
            for col, role in panel.signals:
                v = tab.columns.get(col)
                if v is None:
                    continue
                ok = np.isfinite(v)
                ax.plot(t[ok], v[ok], STYLE.get(role, "-"), color=colors[i % len(colors)],
                        lw=1.2, label=f"{label} {role}")
                roles.setdefault(role, STYLE.get(role, "-"))
            lines = json.loads(tab.meta.get("reference_lines") or "{}")
            for ref in panel.references:
                if ref in lines:
                    refs.setdefault(lines[ref], ref.rsplit("/", 1)[-1])
        for value, name in refs.items():
            ax.axhline(value, color="0.45", lw=0.9, ls=":")
            ax.annotate(name, (0.0, value), xycoords=("axes fraction", "data"), fontsize=7,
                        color="0.35", va="bottom")
        ax.set_title(panel.title, fontsize=10)
        ax.grid(alpha=0.3)
        if len(roles) > 1:                         # which line is which; colours: the runs
            ax.legend([Line2D([], [], color="0.2", ls=ls) for ls in roles.values()],
                      list(roles), fontsize=7, loc="best")
    for ax in axes.flat[len(PANELS):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("sim time (s)")
    fig.suptitle("rtsim compare", fontsize=11, y=0.995)
    fig.legend([Line2D([], [], color=colors[i % len(colors)], lw=2) for i in range(len(labels))],
               list(labels), loc="upper center", ncol=min(len(labels), 3), fontsize=9,
               bbox_to_anchor=(0.5, 0.98))
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return save_figure(fig, out)


# ---- one viewer, the flights overlaid -------------------------------------------------------------

# a family of shades per run (run 1 blues, run 2 oranges, run 3 greens, run 4 purples): the
# series of one run read as one flight, the runs apart
RUN_PALETTES = (
    ((31, 119, 180), (107, 174, 214), (8, 69, 148), (158, 202, 225)),
    ((255, 127, 14), (253, 174, 107), (217, 72, 1), (253, 208, 162)),
    ((44, 160, 44), (116, 196, 118), (0, 109, 44), (161, 217, 155)),
    ((148, 103, 189), (188, 189, 220), (84, 39, 143), (218, 218, 235)),
)
REFERENCE_COLOR = (150, 150, 150)


def run_prefix(i: int) -> str:
    return f"/run{i + 1}"


def write_overlay(tables: Sequence[FlightTable], labels: Sequence[str], out: Path) -> Path:
    """One recording (app ``rtsim``) with every run's signals under its ``run_prefix``, each
    series named ``<series> <run label>`` in its run's shades, the reference lines of each
    run, the runs' metadata, and the overlay blueprint (blueprint.overlay_blueprint)."""
    import rerun as rr

    from links.rr_log import send_rows
    from rt_sim.record.blueprint import overlay_blueprint
    from rt_sim.record.table import APP_ID, FRAME_NS, SIGNAL_GROUPS
    points = {g.entity for g in SIGNAL_GROUPS if g.points}
    linked = any(any(e.startswith("/link/") for e in t.entity.values()) and
                 t.meta.get("mode") in ("realtime", "lockstep") for t in tables)
    prefixes = [run_prefix(i) for i in range(len(tables))]
    with recording_file(out, APP_ID) as rec:
        rec.send_blueprint(overlay_blueprint(prefixes, linked), make_active=True,
                           make_default=True)
        rec.log("/runs", rr.TextDocument("\n".join(
            f"- **{p.strip('/')}**: {lab} (`{t.meta.get('source', '')}`)"
            for p, lab, t in zip(prefixes, labels, tables)),
            media_type=rr.MediaType.MARKDOWN), static=True)
        for i, (tab, label, prefix) in enumerate(zip(tables, labels, prefixes)):
            shades = RUN_PALETTES[i % len(RUN_PALETTES)]
            by_entity: dict[str, list[str]] = {}
            for name, ent in tab.entity.items():
                by_entity.setdefault(ent, []).append(name)
            frames = np.round(tab.t_ns / FRAME_NS).astype(np.int64)
            for ent, names in by_entity.items():
                block = np.column_stack([tab.columns[n] for n in names])
                rows = np.isfinite(block).any(axis=1)
                if not rows.any():
                    continue
                series = [f"{tab.series[n]} {label}" for n in names]
                colors = [list(shades[j % len(shades)]) for j in range(len(names))]
                kind = rr.SeriesPoints if ent in points else rr.SeriesLines
                rec.log(f"{prefix}{ent}", kind(names=series, colors=colors), static=True)
                send_rows(rec, f"{prefix}{ent}", frames[rows], tab.t_ns[rows], block[rows])
            _log_references(rec, prefix, tab, label)
            rec.log(f"{prefix}/meta/run", rr.TextDocument(
                "\n".join(f"- **{k}**: `{tab.meta.get(k, '')}`" for k in
                          ("source", "scenario", "steering", "git_commit", "run_id", "mode",
                           "complete", "notes")), media_type=rr.MediaType.MARKDOWN),
                static=True)
    return out


def _log_references(rec, prefix: str, tab: FlightTable, label: str) -> None:
    """Each run's reference lines (limits, targeted q, stops) over its flight, in grey."""
    import rerun as rr

    from links.rr_log import send_rows
    lines = json.loads(tab.meta.get("reference_lines") or "{}")
    by_entity: dict[str, list[tuple[str, float]]] = {}
    for col, value in lines.items():
        ent, name = col.rsplit("/", 1)
        by_entity.setdefault("/" + ent, []).append((name, value))
    if not tab.t_ns.size:
        return
    t = np.array([tab.t_ns[0], tab.t_ns[-1]], dtype=np.int64)
    for ent, pairs in by_entity.items():
        rec.log(f"{prefix}{ent}", rr.SeriesLines(
            names=[f"{n} {label}" for n, _v in pairs],
            colors=[list(REFERENCE_COLOR)] * len(pairs), widths=[1.0] * len(pairs)),
            static=True)
        send_rows(rec, f"{prefix}{ent}", np.round(t / FRAME_PERIOD_NS).astype(np.int64), t,
                  np.tile([v for _n, v in pairs], (2, 1)))


def view_runs(tables: Sequence[FlightTable], labels: Sequence[str], web: bool, *,
              duration_s: float | None = None, announce=print) -> int:
    """``rtsim compare A.rrd B.rrd [--web]``: the overlay (``write_overlay``) in one viewer,
    served until Ctrl-C; the overlay file is removed when the viewer stops."""
    from rt_sim.record.viewer import view_temporary
    viewer = view_temporary(lambda path: write_overlay(tables, labels, path), web,
                            "rtsim-compare-")
    line = (f"{viewer.describe()}  ({len(tables)} runs: "
            + ", ".join(f"{run_prefix(i).strip('/')} {lab}" for i, lab in enumerate(labels))
            + "; Ctrl-C to stop)")
    viewer.wait_until_interrupted(duration_s, ready=lambda: announce(line))
    return 0
