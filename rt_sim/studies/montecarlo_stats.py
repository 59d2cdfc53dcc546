"""A Monte Carlo campaign's statistics (``statistics``: mean, std, extremes and +-3 sigma
percentiles of each tabulated output; the failures by kind) and what they show of the
requirement.

The requirement statement (``requirement`` in stats.json): a campaign of n runs with f
failures shows a success probability of at least RELIABILITY with confidence
1 - P(X <= f | n, 1 - RELIABILITY), X binomial: with no failure, 1 - RELIABILITY^n. 99.865 %
(a 3-sigma one-sided level) at 90 % confidence needs STANDARD_RUNS = 1,705 runs without a
failure, the Monte Carlo sizing NASA/TP-2010-216447 (Hanson and Beard) gives; ``--runs``
defaults to it.

Runs are rt_sim.studies.montecarlo ``RunRecord``s.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from rt_sim.studies.dispersions import DEFAULT_FAILURE, FailureCriterion
from rt_sim.studies.montecarlo_records import RunRecord

RELIABILITY = 0.99865                    # the requirement: P(success) ...
CONFIDENCE = 0.90                        # ... shown with this confidence
PERCENTILES = (0.135, 99.865)            # +-3 sigma of a normal distribution
# the tabulated statistics: summary key, label in stats.md, its format there
MEASURED_KEYS = ("q_err_psf", "max_qalpha_deg_psf")
STAT_QUANTITIES = (("q_err_psf", "Q_err, psf", "{:+.2f}"),
                   ("max_qalpha_deg_psf", "max q-alpha, deg psf", "{:,.0f}"),
                   ("thrust_est_max_err_pct", "thrust est. max err (t > 16 s), %", "{:+.3f}"),
                   ("mass_est_max_err_pct", "mass est. max err (t > 16 s), %", "{:+.3f}"),
                   ("nozzle_at_limit_frames", "nozzle at a limit, 12 s-burnout, frames",
                    "{:,.0f}"))


def runs_for(reliability: float = RELIABILITY, confidence: float = CONFIDENCE) -> int:
    """Runs without a failure that show ``reliability`` with ``confidence``."""
    return math.ceil(math.log(1.0 - confidence) / math.log(reliability))


STANDARD_RUNS = runs_for()               # 1,705


def confidence_shown(runs: int, failures: int, reliability: float = RELIABILITY) -> float:
    """Confidence that P(success) >= ``reliability`` after ``failures`` in ``runs``:
    1 - P(X <= failures), X ~ Binomial(runs, 1 - reliability)."""
    p = 1.0 - reliability
    cdf = sum(math.exp(math.lgamma(runs + 1) - math.lgamma(k + 1) - math.lgamma(runs - k + 1)
                       + k * math.log(p) + (runs - k) * math.log1p(-p))
              for k in range(min(failures, runs) + 1))
    return max(0.0, 1.0 - cdf)


def requirement(stats: dict, criterion: FailureCriterion = DEFAULT_FAILURE) -> dict:
    """What a campaign's statistics show of the requirement, failures judged by
    ``criterion``."""
    conf = confidence_shown(stats["runs"], stats["failures"])
    return {"reliability": RELIABILITY, "confidence_goal": CONFIDENCE,
            "failure": criterion.text(),
            "runs": stats["runs"], "failures": stats["failures"], "confidence": conf,
            "shown": conf >= CONFIDENCE, "runs_needed_without_failure": STANDARD_RUNS}



def flown(records: list[RunRecord]) -> list[RunRecord]:
    return [r for r in records if not r.error]


def measured(records: list[RunRecord]) -> list[RunRecord]:
    """The runs flown to burnout: those with a Q_err and a max q-alpha (a flight into the
    ground, or one stopped by run.stop_s, has neither; an impact is a failure all the same)."""
    return [r for r in flown(records)
            if all(math.isfinite(r.summary.get(k, math.nan)) for k in MEASURED_KEYS)]


def _quantity_stats(vals: np.ndarray) -> dict:
    """mean, std, min, max and the +-3 sigma percentiles of the finite ``vals``."""
    vals = vals[np.isfinite(vals)]
    if vals.size == 0:
        return {}
    return {"mean": float(vals.mean()),
            "std": float(vals.std(ddof=1)) if vals.size > 1 else 0.0,
            "min": float(vals.min()), "max": float(vals.max()),
            f"p{PERCENTILES[0]:g}": float(np.percentile(vals, PERCENTILES[0])),
            f"p{PERCENTILES[1]:g}": float(np.percentile(vals, PERCENTILES[1]))}


def _failure_counts(records: list[RunRecord]) -> dict:
    fails = [r for r in records if r.failure]
    return {"failures": len(fails),
            "failure_rate": len(fails) / len(records) if records else math.nan,
            "failures_q_err": sum("Q_err" in r.failure for r in fails),
            "failures_qalpha": sum("q-alpha" in r.failure for r in fails),
            "failure_indices": [r.index for r in fails]}


def statistics(records: list[RunRecord]) -> dict:
    ok = flown(records)
    to_burnout = measured(records)
    out: dict[str, Any] = {"runs": len(records), "flown": len(ok),
                           "exceptions": len(records) - len(ok),
                           "to_burnout": len(to_burnout)}
    for key, _label, _fmt in STAT_QUANTITIES:
        out[key] = _quantity_stats(np.array([r.summary[key] for r in ok if key in r.summary],
                                            dtype=float))
    abs_q = np.array([abs(r.summary["q_err_psf"]) for r in to_burnout], dtype=float)
    out["abs_q_err_psf_max"] = float(abs_q.max()) if abs_q.size else math.nan
    out.update(_failure_counts(records))
    return out
