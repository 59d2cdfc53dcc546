"""The thesis campaign's plots: predictive vs logarithmic steering over the main table, the
thrust-mass estimator's errors over Table 4-2's runs, and the Nsteer studies of Table 7-3."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from links.rr_log import QALPHA_LIMITS_DEG_PSF
from rt_sim.plotting import pyplot, save
from rt_sim.studies.thesis_tables import EST_T_START_S, Row, Table, flown_with, split_value

# the limits the recordings draw (links.rr_log), each with its color and its meaning
QALPHA_LIMITS = tuple(zip(QALPHA_LIMITS_DEG_PSF, ("tab:orange", "red"),
                          ("q-alpha limit of the steering", "design limit")))


def plot_all(result, out: Path) -> list[Path]:
    """The campaign's PNG files in ``out`` (result: a rt_sim.studies.campaign.CampaignResult);
    raises ImportError without matplotlib."""
    tabs = {t.id: t for t in result.tables}
    return [plot_pred_vs_log(tabs["main"], out / "pred_vs_log.png"),
            plot_estimator_errors(tabs["4-2"], result.case_results, out / "estimator_errors.png"),
            plot_nsteer(tabs["7-3"], out / "nsteer.png")]


# --------------------------------------------------------------------------- main table
def _first(rows: list[Row], src: str, mid: str) -> list:
    """The value (not its time) of metric ``mid`` in ``row.ours`` or ``row.thesis``."""
    return [split_value(getattr(r, src)[mid])[0] for r in rows]


def qalpha_limit_lines(ax) -> None:
    """The two q-alpha limits as labelled lines (in the legend and at the line's right end)."""
    for value, color, meaning in QALPHA_LIMITS:
        ax.axhline(value, color=color, ls="--", lw=1, label=f"{meaning}, {value:,.0f}")
        ax.annotate(f"{value:,.0f}", (1.0, value), xycoords=("axes fraction", "data"),
                    xytext=(-4, 2), textcoords="offset points", ha="right", fontsize=7,
                    color=color)


def _laws_axis(ax, rows: list[Row], x, metric: str, laws, ylabel: str) -> None:
    """Bars of ours and marks of the thesis's, for each ``(prefix, label, color, mark)``."""
    w = 0.8 / len(laws)
    for i, (prefix, label, color, mark) in enumerate(laws):
        dx = (i - (len(laws) - 1) / 2) * w
        mid = f"{prefix}_{metric}"
        ax.bar(x + dx, _first(rows, "ours", mid), w, label=f"{label} (ours)", color=color)
        ax.plot(x + dx, _first(rows, "thesis", mid), mark, color="k", ms=10, mew=1.5,
                label=f"{label} (thesis)")
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)
    ax.axhline(0, color="k", lw=0.6)
    ax.legend(fontsize=8, ncol=4)


PRED = ("pred", "predictive", "tab:blue", "_")
LOG = ("log", "logarithmic", "tab:orange", "x")


def plot_pred_vs_log(main: Table, path: Path) -> Path:
    """Predictive Q_err on an axis of its own (a few psf, invisible beside the logarithmic
    law's hundreds), logarithmic Q_err, and both laws' max q-alpha against the limits."""
    rows = [r for r in main.rows if "log" in r.cases]
    x = np.arange(len(rows))
    fig, axes = pyplot().subplots(3, 1, figsize=(13, 11), sharex=True)
    _laws_axis(axes[0], rows, x, "q_err", [PRED], "predictive Q_err, psf")
    _laws_axis(axes[1], rows, x, "q_err", [LOG], "logarithmic Q_err, psf")
    _laws_axis(axes[2], rows, x, "max_qalpha", [PRED, LOG], "max q-alpha, deg psf")
    qalpha_limit_lines(axes[2])
    axes[2].legend(fontsize=8, ncol=3)
    axes[2].set_xticks(x, [r.cond[0] for r in rows], rotation=35, ha="right", fontsize=8)
    return save(fig, "Predictive vs logarithmic steering (Tables 7-9 to 7-12)\n"
                     f"flown with {flown_with(rows)}", path)


# --------------------------------------------------------------------------- Table 4-2
def _estimator_history(axes, row: Row, history: dict) -> None:
    steer = {"predictive": "pred.", "logarithmic": "log."}[row.cond[1]]
    lab = f"{row.cond[0]}: {steer}, {row.cond[2]} wind, {row.cond[3]}"
    ls = "-" if row.cond[1] == "predictive" else "--"
    axes[0].plot(history["t_s"], history["thrust_err_pct"], ls, lw=0.9, label=lab)
    axes[1].plot(history["t_s"], history["mass_err_pct"], ls, lw=0.9, label=lab)


def _thesis_marks(axes, row: Row, color) -> None:
    """The thesis's numbers for the run, in its line's color: the maximum error after 16 s
    at its time (a square) and the error at 39 s (a circle)."""
    for ax, mid, k39 in ((axes[0], "thrust_max_err", "thrust_err_39"),
                         (axes[1], "mass_max_err", "mass_err_39")):
        v, t = row.thesis[mid]
        ax.plot([t], [v], "s", color=color, mfc="none", ms=7, mew=1.3)
        ax.plot([39.0], [row.thesis[k39]], "o", color=color, mfc="none", ms=6, mew=1.3)


def plot_estimator_errors(t4_2: Table, case_results: dict, path: Path) -> Path:
    fig, axes = pyplot().subplots(2, 1, figsize=(11, 8), sharex=True)
    for row in t4_2.rows:
        history = case_results[row.cases[""]].get("history")
        if history:
            _estimator_history(axes, row, history)
            _thesis_marks(axes, row, axes[0].lines[-1].get_color())
    axes[0].plot([], [], "ks", mfc="none", label="thesis: max error after 16 s (at its time)")
    axes[0].plot([], [], "ko", mfc="none", label="thesis: error at 39 s")
    for ax, yl in zip(axes, ("vacuum thrust error, %", "mass error, %")):
        ax.axvline(EST_T_START_S, color="grey", ls=":", lw=1)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-2.0, 2.0)
    axes[1].set_xlabel("time, s")
    axes[0].legend(fontsize=7, ncol=2)
    return save(fig, "Thrust-mass estimator errors, Table 4-2 runs (estimate - truth)\n"
                     f"flown with {flown_with(t4_2.rows)}", path)


# --------------------------------------------------------------------------- Table 7-3
def _nsteer_condition(axes, rows: list[Row], color: str) -> None:
    """Ours and the thesis's over Nsteer, for one flight condition's rows."""
    ns = [int(r.cond[0]) for r in rows]
    lab = rows[0].cond[1].split(":")[0]
    for ax, mid in zip(axes, ("q_err", "max_qalpha")):
        ax.plot(ns, _first(rows, "ours", mid), "o-", color=color, label=f"{lab} ours")
        ax.plot(ns, _first(rows, "thesis", mid), "s--", color=color, mfc="none",
                label=f"{lab} thesis")


def plot_nsteer(t7_3: Table, path: Path) -> Path:
    fig, axes = pyplot().subplots(1, 2, figsize=(12, 4.5))
    for ci, color in enumerate(("tab:blue", "tab:orange", "tab:green")):
        _nsteer_condition(axes, t7_3.rows[ci::3], color)
    axes[0].set_ylabel("Q_err, psf")
    axes[1].set_ylabel("max q-alpha, deg psf")
    qalpha_limit_lines(axes[1])
    for ax in axes:
        ax.set_xlabel("Nsteer")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return save(fig, "Nsteer studies (Table 7-3): A 90 deg no wind, B 118 deg head wind, "
                     f"C 10 % gradient head wind\nflown with {flown_with(t7_3.rows)}", path)
