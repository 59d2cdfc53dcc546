"""Which drawn values drive a Monte Carlo campaign's outputs (``sensitivity``), and its worst
runs (``worst_cases``).

The sensitivity view ranks each numeric dispersed key by its rank correlation with Q_err and
max q-alpha, and says for the worst runs which drawn values sat far out on the keys that
matter. Campaigns are rt_sim.studies.montecarlo ``MonteCarloResult``s.
"""
from __future__ import annotations

import numpy as np

from rt_sim.studies.montecarlo_records import MonteCarloResult, RunRecord
from rt_sim.studies.montecarlo_stats import measured

SENSITIVITY_OUTPUTS = ("q_err_psf", "max_qalpha_deg_psf")


def _ranks(x: np.ndarray) -> np.ndarray:
    """Average ranks from 0 (ties share theirs), for a Spearman correlation."""
    _values, where, counts = np.unique(x, return_inverse=True, return_counts=True)
    first = np.cumsum(counts) - counts
    return (first + 0.5 * (counts - 1))[where]


def _spearman(rx: np.ndarray, ry: np.ndarray) -> float:
    """Spearman's rho from two rank vectors (0 for fewer than 3 runs or a constant)."""
    if len(rx) < 3 or np.all(rx == rx[0]) or np.all(ry == ry[0]):
        return 0.0
    return float(np.corrcoef(rx, ry)[0, 1])


def numeric_inputs(res: MonteCarloResult) -> list[str]:
    """The dispersed keys drawn as numbers (not constants, not seeds of random shapes)."""
    out = []
    for d in res.dset.dispersions:
        if d.dist in ("constant", "choice") or d.key.endswith("seed"):
            continue
        out.append(d.key)
    return out


def sensitivity(res: MonteCarloResult, n_worst: int = 3) -> dict:
    """Spearman rank correlation of each numeric dispersed key with each output over the runs
    flown, and for the worst ``n_worst`` runs by |Q_err| and by max q-alpha the keys that put
    them there: each key's drawn value as a z-score over the campaign, times the sign of its
    correlation, largest |z rho| first."""
    ok = measured(res.records)
    if not ok:                                  # nothing flew to burnout: nothing to rank
        return {"spearman": {}, "explained": {}, "worst": {}}
    keys = numeric_inputs(res)
    x = {k: np.array([float(r.inputs[k]) for r in ok]) for k in keys}
    y = {o: np.array([float(r.summary[o]) for r in ok]) for o in SENSITIVITY_OUTPUTS}
    rx = {k: _ranks(v) for k, v in x.items()}
    ry = {o: _ranks(v) for o, v in y.items()}
    rho = {o: {k: _spearman(rx[k], ry[o]) for k in keys} for o in SENSITIVITY_OUTPUTS}
    z = {k: (x[k] - x[k].mean()) / (x[k].std() or 1.0) for k in keys}
    worst = {}
    for o, order in (("q_err_psf", lambda i: -abs(y["q_err_psf"][i])),
                     ("max_qalpha_deg_psf", lambda i: -y["max_qalpha_deg_psf"][i])):
        rows = []
        for i in sorted(range(len(ok)), key=order)[:n_worst]:
            drivers = sorted(((k, float(z[k][i]), rho[o][k]) for k in keys),
                             key=lambda t: -abs(t[1] * t[2]))[:4]
            rows.append({"index": ok[i].index, o: float(y[o][i]),
                         "drivers": [{"key": k, "value": float(x[k][i]), "z": zi, "rho": r}
                                     for k, zi, r in drivers]})
        worst[o] = rows
    # independent keys: the squared rank correlations add up to the share of each output's
    # rank variance the numeric keys explain; the rest is the seeded shapes' (thrust shape,
    # wind profile, sensor noise) and the keys' interactions
    explained = {o: min(1.0, sum(v * v for v in rho[o].values())) for o in rho}
    return {"spearman": rho, "explained": explained, "worst": worst}


def worst_cases(res: MonteCarloResult, n: int = 10) -> list[tuple[str, RunRecord]]:
    """(why, record) for the failures, then the n worst |Q_err| and max q-alpha not yet
    listed."""
    ok = measured(res.records)
    listed: dict[int, str] = {r.index: f"failure: {r.failure}" for r in res.records
                              if r.failure}
    by_q = sorted(ok, key=lambda r: -abs(r.summary["q_err_psf"]))[:n]
    by_qa = sorted(ok, key=lambda r: -r.summary["max_qalpha_deg_psf"])[:n]
    for rank, r in enumerate(by_q, 1):
        listed.setdefault(r.index, f"|Q_err| rank {rank}")
    for rank, r in enumerate(by_qa, 1):
        listed.setdefault(r.index, f"max q-alpha rank {rank}")
    by_index = {r.index: r for r in res.records}
    order = sorted(listed, key=lambda i: (not by_index[i].failure,
                                          -abs(by_index[i].summary.get("q_err_psf", 0.0))))
    return [(listed[i], by_index[i]) for i in order]
