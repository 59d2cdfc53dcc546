"""The thesis campaign's plots: predictive vs logarithmic steering over the main table, the
thrust-mass estimator's errors over Table 4-2's runs, and the Nsteer studies of Table 7-3."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rt_sim.studies.plotting import pyplot, save
from rt_sim.studies.thesis_tables import EST_T_START_S, Row, Table, split_value

QALPHA_DESIGN_LIMIT_DEG_PSF = 12_000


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


def _pred_vs_log_axis(ax, rows: list[Row], x, metric: str, ylabel: str,
                      limit: float | None) -> None:
    """Bars of ours and marks of the thesis's, for ``pred_<metric>`` and ``log_<metric>``."""
    mp, ml = f"pred_{metric}", f"log_{metric}"
    ax.bar(x - 0.2, _first(rows, "ours", mp), 0.4, label="predictive (ours)", color="tab:blue")
    ax.bar(x + 0.2, _first(rows, "ours", ml), 0.4, label="logarithmic (ours)",
           color="tab:orange")
    ax.plot(x - 0.2, _first(rows, "thesis", mp), "k_", ms=14, mew=2, label="predictive (thesis)")
    ax.plot(x + 0.2, _first(rows, "thesis", ml), "kx", ms=7, mew=1.5,
            label="logarithmic (thesis)")
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)
    if limit is not None:
        ax.axhline(limit, color="red", ls="--", lw=1, label="design limit")
    else:
        ax.axhline(0, color="k", lw=0.6)
    ax.legend(fontsize=8, ncol=3)


def plot_pred_vs_log(main: Table, path: Path) -> Path:
    rows = [r for r in main.rows if "log" in r.cases]
    x = np.arange(len(rows))
    fig, axes = pyplot().subplots(2, 1, figsize=(13, 8.5), sharex=True)
    _pred_vs_log_axis(axes[0], rows, x, "q_err", "Q_err, psf", None)
    _pred_vs_log_axis(axes[1], rows, x, "max_qalpha", "max q-alpha, deg psf",
                      QALPHA_DESIGN_LIMIT_DEG_PSF)
    axes[1].set_xticks(x, [r.cond[0] for r in rows], rotation=35, ha="right", fontsize=8)
    return save(fig, "Predictive vs logarithmic steering (Tables 7-9 to 7-12)", path)


# --------------------------------------------------------------------------- Table 4-2
def _estimator_history(axes, row: Row, history: dict) -> None:
    steer = {"predictive": "pred.", "logarithmic": "log."}[row.cond[1]]
    lab = f"{row.cond[0]}: {steer}, {row.cond[2]} wind, {row.cond[3]}"
    ls = "-" if row.cond[1] == "predictive" else "--"
    axes[0].plot(history["t_s"], history["thrust_err_pct"], ls, lw=0.9, label=lab)
    axes[1].plot(history["t_s"], history["mass_err_pct"], ls, lw=0.9, label=lab)


def plot_estimator_errors(t4_2: Table, case_results: dict, path: Path) -> Path:
    fig, axes = pyplot().subplots(2, 1, figsize=(11, 8), sharex=True)
    for row in t4_2.rows:
        history = case_results[row.cases[""]].get("history")
        if history:
            _estimator_history(axes, row, history)
    for ax, yl in zip(axes, ("vacuum thrust error, %", "mass error, %")):
        ax.axvline(EST_T_START_S, color="grey", ls=":", lw=1)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].set_ylim(-2.0, 2.0)
    axes[1].set_xlabel("time, s")
    axes[0].legend(fontsize=7, ncol=2)
    return save(fig, "Thrust-mass estimator errors, Table 4-2 runs (estimate - truth)", path)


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
    for ax in axes:
        ax.set_xlabel("Nsteer")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return save(fig, "Nsteer studies (Table 7-3): A 90 deg no wind, B 118 deg head wind, "
                     "C 10 % gradient head wind", path)
