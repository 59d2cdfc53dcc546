"""Monte Carlo campaigns: dispersed batch flights, each a pure function of (seed, index).

Dispersions (thrust KBURN2 and gradient, launch angle, wind profile scale and direction, the
flight software's CA and density functionalization errors, sensor noise) are read from a TOML
file (rt_sim.studies.dispersions); the package's ``rt_sim/studies/dispersions.toml`` documents
the format and is the default.

Run ``index`` of a campaign with seed ``seed`` draws every dispersed key from its own stream
(rt_sim.studies.draws), ``numpy.random.SeedSequence([seed, index], spawn_key=(crc32(key),))``;
the sensor-noise seed (scenario key ``seed``) comes from the stream named ``"seed"``. Nothing
else enters, so the run is re-flown alone, anywhere, by ``rtsim fly nominal --mode batch
--montecarlo SEED:INDEX`` (``mc_scenario``) with the same summary, and a campaign's results
do not depend on which worker flew which run.

Failures: by the dispersion set's criterion (its ``[failure]`` table, rt_sim.studies.dispersions:
|Q_err| > 25 psf or max q-alpha > 12,000 deg psf for the default set, 20 psf for the thesis's
cases; a file without the table gets 20 psf and the 12,000 deg psf design limit), a flight into
the ground, or an exception during the flight (counted, its message kept, the campaign goes
on). stats.md and stats.json state the criterion with its numbers and where it came from.

This module flies a campaign (``run_campaign``) and judges each run (``failure_reason``);
``montecarlo_records`` holds what it returns (``RunRecord`` per run, a ``MonteCarloResult``); ``montecarlo_stats`` (the statistics and the requirement), ``montecarlo_sensitivity``
(which drawn keys drive the outputs, and the worst runs), ``montecarlo_report`` (``runs.csv``,
``stats.md``, ``stats.json``, the printed report) and ``montecarlo_plots`` (``montecarlo.png``).
"""
from __future__ import annotations

import math
import traceback
from pathlib import Path
from typing import Sequence

from flight_sw.options import OptionError
from rt_sim.run import flight as run_flight
from rt_sim.studies.dispersions import (DEFAULT_FAILURE, DispersionSet, FailureCriterion,
                                        check_campaign, load_dispersions)
from rt_sim.studies.distributed import timed_map
from rt_sim.studies.draws import mc_scenario
from rt_sim.studies.montecarlo_records import MonteCarloResult, RunRecord, deterministic_summary
from rt_sim.studies.montecarlo_stats import statistics

def _exception_text(exc: Exception) -> str:
    last = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    where = f" at {Path(last.filename).name}:{last.lineno}" if last else ""
    return f"{exc.__class__.__name__}: {exc}{where}"


def run_one(base: str, steering: str, seed: int, index: int, dset: DispersionSet,
            sets: Sequence[str] = ()) -> RunRecord:
    """Fly run (seed, index); never raises: a failed flight is a record with ``error``."""
    rec = RunRecord(index, seed)
    try:
        scn = mc_scenario(base, seed, index, dset, list(sets), steering=steering)
        rec.inputs = {k: scn[k] for k in (*dset.keys(), "seed")}
        # run_flight.fly_batch looked up at call time: a test may replace it
        flight = run_flight.fly_batch(scn)
        rec.summary = deterministic_summary(flight.summary)
        rec.wall_s = flight.summary.wall_s
    except Exception as exc:                    # noqa: BLE001 - a failed run is data
        rec.summary = {}
        rec.wall_s = math.nan
        rec.error = _exception_text(exc)
    rec.failure = failure_reason(rec, dset.failure)
    return rec


def failure_reason(rec: RunRecord, criterion: FailureCriterion = DEFAULT_FAILURE) -> str:
    """Why run ``rec`` fails by ``criterion`` (its dispersion set's); "" when it does not."""
    if rec.error:
        return "exception"
    if "t_impact_s" in rec.summary:
        return f"ground impact at {rec.summary['t_impact_s']:.2f} s"
    if not math.isfinite(rec.summary.get("q_err_psf", math.nan)):
        return "no burnout: the flight ended first (run.stop_s), so no Q_err"
    return "; ".join(criterion.reasons(rec.summary.get("q_err_psf", math.nan),
                                       rec.summary.get("max_qalpha_deg_psf", math.nan)))


# --------------------------------------------------------------------------- campaign
def run_campaign(runs: int, seed: int, steering: str = "predictive", base: str = "nominal",
                 dset: DispersionSet | None = None, engine=None,
                 sets: Sequence[str] = ()) -> MonteCarloResult:
    """Fly runs 0..runs-1 of campaign ``seed`` on ``engine`` (a started rt_sim.studies.distributed
    Engine; None: in this process); ``sets`` (``KEY=VALUE``) apply to every run before its
    draws, as ``rtsim fly --set`` does."""
    if runs < 1:
        raise OptionError(f"--runs {runs}: must be at least 1")
    if seed < 0:
        raise OptionError(f"--seed {seed}: must be >= 0")
    dset = dset or load_dispersions()
    sets = tuple(sets)
    check_campaign(dset, base, sets, steering)           # what no run would fly: up front
    records, wall, description = timed_map(engine, run_one,
                                           [(base, steering, seed, i, dset, sets)
                                            for i in range(runs)], f"montecarlo {seed}")
    res = MonteCarloResult(base, steering, seed, runs, dset, records, wall, description,
                           sets=sets)
    res.stats = statistics(records)
    return res
