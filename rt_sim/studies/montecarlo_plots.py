"""A Monte Carlo campaign's picture (``montecarlo.png``): Q_err against max q-alpha, run by
run, with the failure criterion's lines, and the histogram of Q_err."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rt_sim.plotting import pyplot, save
from rt_sim.studies.montecarlo_records import MonteCarloResult
from rt_sim.studies.montecarlo_stats import measured


def plot_scatter(res: MonteCarloResult, path: Path) -> Path:
    ok = measured(res.records)
    q = np.array([r.summary["q_err_psf"] for r in ok])
    qa = np.array([r.summary["max_qalpha_deg_psf"] for r in ok])
    failed = np.array([bool(r.failure) for r in ok], dtype=bool)
    fig, ax = pyplot().subplots(1, 2, figsize=(11, 4.2))
    ax[0].scatter(q[~failed], qa[~failed], s=8, label="ok")
    ax[0].scatter(q[failed], qa[failed], s=12, c="red", label="failure")
    crit = res.dset.failure
    ax[0].axvline(-crit.q_err_psf, color="grey", ls="--")
    ax[0].axvline(crit.q_err_psf, color="grey", ls="--")
    ax[0].axhline(crit.max_qalpha_deg_psf, color="grey", ls="--")
    ax[0].set_xlabel("Q_err, psf")
    ax[0].set_ylabel("max q-alpha, deg psf")
    ax[0].legend()
    ax[1].hist(q, bins=40)
    ax[1].set_xlabel("Q_err, psf")
    ax[1].set_ylabel("runs")
    return save(fig, f"Monte Carlo seed {res.seed}, {res.runs} runs, {res.steering}", path)
