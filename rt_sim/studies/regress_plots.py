"""``rtsim regress --plot DIR``: a failing golden drawn where it fails.

For every failing report, ``DIR/<golden>.png``: the first signal out of tolerance, flown
beside its golden with the tolerance band (golden +- (abs + rel |golden|), the signal's entry
in tolerances.toml) and the samples outside it marked; under it, the deviation from the
golden with the band about zero (symmetric-log: a band of 1e-6 deg stays visible beside a
deviation of a degree); and the worst signal the same way when it is another one.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.ticker import SymmetricalLogLocator

from rt_sim.record.compare import save_figure
from rt_sim.plotting import pyplot
from rt_sim.studies.regress import Report, unit_of

BAND_COLOR = (0.62, 0.85, 0.55)          # the tolerance band: a green no line uses


def band(golden: np.ndarray, tol: tuple[float, float]) -> np.ndarray:
    """The half-width of the tolerance band at each golden sample (regress.compare's)."""
    return tol[0] + tol[1] * np.abs(golden)


def _signal_axes(ax, ax_ratio, rep: Report, signal: str, what: str) -> None:
    c = rep.curves
    j = c.names.index(signal)
    t_g, g = c.t_golden, c.golden[:, j]
    f = np.interp(t_g, c.t_flown, c.flown[:, j], left=np.nan, right=np.nan)
    half = band(g, c.tolerances[signal])
    ratio = np.where(np.isnan(g) & np.isnan(f), 0.0, np.abs(f - g) / np.maximum(half, 1e-300))
    out = ~(ratio <= 1.0)
    unit = unit_of(signal)
    ax.fill_between(t_g, g - half, g + half, color=BAND_COLOR, lw=0,
                    label=f"tolerance band: golden +- ({c.tolerances[signal][0]:g} + "
                          f"{c.tolerances[signal][1]:g} |golden|)")
    ax.plot(t_g, g, color="black", lw=1.3, label="golden")
    ax.plot(c.t_flown, c.flown[:, j], color="tab:red", lw=1.1, label="flown")
    ax.plot(t_g[out], f[out], "x", color="tab:red", ms=4, label="out of tolerance")
    d = rep.first if what == "first" else rep.worst
    ax.axvline(d.t_s, color="tab:red", ls="--", lw=0.9)
    ax.set_title(f"{what} out of tolerance: {signal} at t = {d.t_s:.2f} s "
                 f"(golden {d.golden:.6g}, flown {d.flown:.6g} {unit})", fontsize=10)
    ax.set_ylabel(f"{signal} ({unit})" if unit else signal)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    # the deviation itself, the band about zero: symmetric-log, linear within one band
    # width, so a band of 1e-6 deg shows beside a deviation of a degree
    dev = f - g
    lin = float(np.nanmedian(half)) if np.isfinite(half).any() else 1.0
    ax_ratio.fill_between(t_g, -half, half, color=BAND_COLOR, lw=0)
    ax_ratio.plot(t_g, dev, color="tab:red", lw=1.0)
    ax_ratio.set_yscale("symlog", linthresh=max(lin, 1e-300))
    ax_ratio.yaxis.set_major_locator(SymmetricalLogLocator(linthresh=max(lin, 1e-300), base=1e3))
    ax_ratio.axvline(d.t_s, color="tab:red", ls="--", lw=0.9)
    ax_ratio.set_ylabel(f"flown - golden ({unit})" if unit else "flown - golden")
    ax_ratio.grid(alpha=0.3)


def plot_failure(rep: Report, out_dir: Path) -> Path:
    """The picture of one failing report (see the module's docstring)."""
    signals = [("first", rep.first.signal)]
    if rep.worst is not None and rep.worst.signal != rep.first.signal:
        signals.append(("worst", rep.worst.signal))
    plt = pyplot()
    fig, axes = plt.subplots(2 * len(signals), 1, figsize=(11, 3.6 * 2 * len(signals) * 0.75),
                             sharex=True,
                             gridspec_kw={"height_ratios": [3, 1.6] * len(signals)})
    for i, (what, sig) in enumerate(signals):
        _signal_axes(axes[2 * i], axes[2 * i + 1], rep, sig, what)
    axes[-1].set_xlabel("sim time (s)")
    fig.suptitle(f"FAIL {rep.name}", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, Path(out_dir) / f"{rep.name}.png")


def plot_failures(reports: Sequence[Report], out_dir: Path) -> list[Path]:
    """One picture per failing report that has its curves."""
    return [plot_failure(r, out_dir) for r in reports if not r.passed and r.curves is not None]
