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

The requirement statement (``requirement`` in stats.json): a campaign of n runs with f
failures shows a success probability of at least RELIABILITY with confidence
1 - P(X <= f | n, 1 - RELIABILITY), X binomial: with no failure, 1 - RELIABILITY^n. 99.865 %
(a 3-sigma one-sided level) at 90 % confidence needs STANDARD_RUNS = 1,705 runs without a
failure, the Monte Carlo sizing NASA/TP-2010-216447 (Hanson and Beard) gives; ``--runs``
defaults to it. The sensitivity view (``sensitivity``) ranks each numeric dispersed key by
its rank correlation with Q_err and max q-alpha, and says for the worst runs which drawn
values sat far out on the keys that matter.

This module flies a campaign, computes its statistics and writes ``runs.csv``, ``stats.md``,
``stats.json`` and ``montecarlo.png``.
"""
from __future__ import annotations

import csv
import functools
import io
import math
import sys
import traceback
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from flight_sw.options import OptionError
from rt_sim import strict_json
from rt_sim.run import flight as run_flight
from rt_sim.scenario import load_scenario
from rt_sim.studies.dispersions import (DEFAULT_FAILURE, DispersionSet, FailureCriterion,
                                        check_applies, load_dispersions)
from rt_sim.studies.distributed import timed_map
from rt_sim.studies.draws import draw, mc_scenario, reflight_command
from rt_sim.studies.plotting import pyplot, save

RELIABILITY = 0.99865                    # the requirement: P(success) ...
CONFIDENCE = 0.90                        # ... shown with this confidence
PERCENTILES = (0.135, 99.865)            # +-3 sigma of a normal distribution
# summary entries that measure the machine, not the flight: never compared, never tabulated
TIMING_KEYS = ("wall_s", "realtime_factor")
OUTPUT_KEYS = ("q_err_psf", "max_qalpha_deg_psf", "t_max_qalpha_s", "q_burnout_psf",
               "max_qbar_psf", "alt_burnout_ft", "v_burnout_fps", "gamma_burnout_deg",
               "downrange_burnout_ft", "t_burnout_s", "thrust_est_max_err_pct",
               "mass_est_max_err_pct", "nozzle_at_limit_frames")
# the tabulated statistics: summary key, label in stats.md, its format there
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


# --------------------------------------------------------------------------- one run
@dataclass
class RunRecord:
    """One run of a campaign: its draws, its summary (no timings) or why it raised."""

    index: int
    seed: int
    inputs: dict = field(default_factory=dict)        # scenario key -> value drawn
    summary: dict = field(default_factory=dict)       # deterministic_summary of the flight
    wall_s: float = math.nan
    error: str = ""                                   # the exception, where it was raised
    failure: str = ""                                 # failure_reason; "" for none


def deterministic_summary(summary: Mapping) -> dict:
    """The summary without the entries that time the machine."""
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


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
    return "; ".join(criterion.reasons(rec.summary.get("q_err_psf", math.nan),
                                       rec.summary.get("max_qalpha_deg_psf", math.nan)))


# --------------------------------------------------------------------------- campaign
@dataclass
class MonteCarloResult:
    base: str
    steering: str
    seed: int
    runs: int
    dset: DispersionSet
    records: list                       # RunRecord of runs 0..runs-1
    wall_s: float = math.nan
    engine: str = ""
    stats: dict = field(default_factory=dict)
    sets: tuple = ()                    # --set KEY=VALUE applied to every run, before the draws

    @functools.cached_property
    def sensitivity(self) -> dict:
        """The sensitivity view (module function ``sensitivity``), computed once."""
        return sensitivity(self)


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
    # refuse a bad base or set, or a dispersion without effect, up front
    check_applies(dset, load_scenario(base, [*sets, f"fsw.steering={steering}"]))
    records, wall, description = timed_map(engine, run_one,
                                           [(base, steering, seed, i, dset, sets)
                                            for i in range(runs)], f"montecarlo {seed}")
    res = MonteCarloResult(base, steering, seed, runs, dset, records, wall, description,
                           sets=sets)
    res.stats = statistics(records)
    return res


# --------------------------------------------------------------------------- statistics
def _flown(records: list[RunRecord]) -> list[RunRecord]:
    return [r for r in records if not r.error]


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
    ok = _flown(records)
    out: dict[str, Any] = {"runs": len(records), "flown": len(ok),
                           "exceptions": len(records) - len(ok)}
    for key, _label, _fmt in STAT_QUANTITIES:
        out[key] = _quantity_stats(np.array([r.summary[key] for r in ok if key in r.summary],
                                            dtype=float))
    abs_q = np.array([abs(r.summary["q_err_psf"]) for r in ok], dtype=float)
    out["abs_q_err_psf_max"] = float(abs_q.max()) if abs_q.size else math.nan
    out.update(_failure_counts(records))
    return out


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
    ok = _flown(res.records)
    if not ok:                                  # nothing flew: nothing to rank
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
    ok = _flown(res.records)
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


# --------------------------------------------------------------------------- output
def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _reflight(res: MonteCarloResult, r: RunRecord) -> str:
    return reflight_command(res.base, res.steering, res.seed, r.index, res.dset, res.sets)


def runs_csv(res: MonteCarloResult) -> str:
    """The per-run table: index, inputs, outputs, failure, error, command (no timings, so
    the text itself is reproducible)."""
    keys = [*res.dset.keys(), "seed"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", *[f"in.{k}" for k in keys], *OUTPUT_KEYS, "failure", "error",
                "command"])
    for r in res.records:
        inputs = r.inputs or draw(res.dset, res.seed, r.index)
        w.writerow([r.index, *[_fmt(inputs.get(k, "")) for k in keys],
                    *[_fmt(r.summary.get(k, "")) for k in OUTPUT_KEYS], r.failure,
                    r.error, _reflight(res, r)])
    return buf.getvalue()


def _row_inputs(res: MonteCarloResult, r: RunRecord) -> str:
    """The keys this run's draws set (conditional ones only where they apply), constants
    left out."""
    applied = draw(res.dset, res.seed, r.index)
    const = {d.key for d in res.dset.dispersions if d.dist == "constant"}
    parts = []
    for k, v in applied.items():
        if k == "seed" or k in const:
            continue
        parts.append(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}")
    return ", ".join(parts)


def _heading_lines(res: MonteCarloResult) -> list[str]:
    """Title, dispersion file, the --set of every run and the dispersions."""
    lines = [f"# Monte Carlo: {res.runs} runs, seed {res.seed}, {res.steering} steering, "
             f"base scenario {res.base}", "",
             f"Dispersions: `{res.dset.source}` (sha256 {res.dset.sha256[:12]})", ""]
    if res.sets:
        lines[-1:-1] = ["", "Set for every run, before the draws: "
                        + ", ".join(f"`{x}`" for x in res.sets)]
    for d in res.dset.dispersions:
        lines.append(f"- `{d.key}`: {d.describe()}")
    return lines + ["- `seed` (sensor noise): from SeedSequence([seed, index]) per run", ""]


def _statistics_lines(s: dict) -> list[str]:
    lo, hi = (f"p{p:g}" for p in PERCENTILES)
    lines = ["## Statistics", "",
             f"Over the {s['flown']} runs flown ({s['exceptions']} raised an exception). "
             f"Percentiles {PERCENTILES[0]:g} / {PERCENTILES[1]:g} (+-3 sigma of a normal), "
             "linear interpolation"
             + (" (fewer than ~740 runs: these are close to the extremes)"
                if s["flown"] < 740 else "") + ".", "",
             "| quantity | mean | std | min | max | 0.135 % | 99.865 % |",
             "|---|---|---|---|---|---|---|"]
    for key, label, fmt in STAT_QUANTITIES:
        st = s.get(key) or {}
        if st:
            lines.append(f"| {label} | " + " | ".join(
                fmt.format(st[c]) if c != "std" else fmt.replace("+", "").format(st[c])
                for c in ("mean", "std", "min", "max", lo, hi)) + " |")
    return lines


def _failure_lines(s: dict, criterion: FailureCriterion) -> list[str]:
    return ["", f"Failure criterion: {criterion.text()}, a flight into the ground, or an "
            f"exception ({criterion.origin()}).", "",
            f"Failures: **{s['failures']} of {s['runs']}** ({100 * s['failure_rate']:.1f} %): "
            f"{s['failures_q_err']} on Q_err, {s['failures_qalpha']} on q-alpha, "
            f"{s['exceptions']} exceptions.", ""]


def _worst_lines(res: MonteCarloResult, n_worst: int) -> list[str]:
    lines = ["## Worst cases", "",
             f"The failures ({res.dset.failure.text()}, a flight into the ground, or an "
             f"exception), then the {n_worst} worst by |Q_err| and by max q-alpha not yet "
             "listed.", "",
             "| index | why | Q_err psf | max q-alpha (t) | inputs | re-fly |",
             "|---|---|---|---|---|---|"]
    for why, r in worst_cases(res, n_worst):
        sm = r.summary
        qa = (f"{sm['max_qalpha_deg_psf']:,.0f} ({sm['t_max_qalpha_s']:.2f})"
              if sm else r.error)
        qe = f"{sm['q_err_psf']:+.2f}" if sm else ""
        lines.append(f"| {r.index} | {why} | {qe} | {qa} | {_row_inputs(res, r)} "
                     f"| `{_reflight(res, r)}` |")
    return lines


def _requirement_lines(s: dict, criterion: FailureCriterion) -> list[str]:
    req = requirement(s, criterion)
    verdict = "shown" if req["shown"] else "not shown"
    return [f"Requirement: P(success) >= {100 * RELIABILITY:g} % with {100 * CONFIDENCE:g} % "
            f"confidence, a failure being {req['failure']}, **{verdict}**: "
            f"{req['failures']} failures in {req['runs']} runs give "
            f"{100 * req['confidence']:.1f} % confidence ({STANDARD_RUNS:,} runs without a "
            "failure are needed).", ""]


def _sensitivity_lines(res: MonteCarloResult) -> list[str]:
    sens = res.sensitivity
    rho = sens["spearman"]
    if not rho:
        return ["", "## Sensitivity", "", "No run flew: nothing to rank."]
    keys = sorted(rho["q_err_psf"], key=lambda k: -max(abs(rho[o][k]) for o in rho))
    lines = ["", "## Sensitivity", "",
             "Spearman rank correlation of each numeric dispersed key with the outputs "
             f"(|rho| above ~{2.0 / math.sqrt(max(len(_flown(res.records)), 1)):.2f} is "
             "beyond chance at this many runs). Together the numeric keys explain "
             f"{100 * sens['explained']['q_err_psf']:.0f} % of Q_err's rank variance and "
             f"{100 * sens['explained']['max_qalpha_deg_psf']:.0f} % of max q-alpha's (the sum "
             "of rho squared); the rest belongs to the seeded shapes (thrust shape, wind "
             "profile, sensor noise), which are not numbers, and to interactions.", "",
             "| key | rho with Q_err | rho with max q-alpha |", "|---|---|---|"]
    lines += [f"| `{k}` | {rho['q_err_psf'][k]:+.2f} | {rho['max_qalpha_deg_psf'][k]:+.2f} |"
              for k in keys]
    for o, label in (("q_err_psf", "|Q_err|"), ("max_qalpha_deg_psf", "max q-alpha")):
        lines += ["", f"The worst three by {label}, and the drawn values that drove them "
                  "(z: standard deviations from the campaign's mean):", ""]
        for w in sens["worst"][o]:
            drv = ", ".join(f"`{d['key']}` = {d['value']:.4g} (z {d['z']:+.1f}, rho "
                            f"{d['rho']:+.2f})" for d in w["drivers"])
            lines.append(f"- run {w['index']}: {w[o]:,.2f}; {drv}")
    return lines


def stats_markdown(res: MonteCarloResult, n_worst: int = 10) -> str:
    crit = res.dset.failure
    lines = (_heading_lines(res) + _statistics_lines(res.stats) + _failure_lines(res.stats, crit)
             + _requirement_lines(res.stats, crit) + _worst_lines(res, n_worst)
             + _sensitivity_lines(res))
    return "\n".join(lines) + "\n"


def failure_definition(criterion: FailureCriterion) -> dict:
    """stats.json's ``failure_definition``: the criterion's numbers, its text and origin."""
    return {"abs_q_err_psf_gt": criterion.q_err_psf,
            "max_qalpha_deg_psf_gt": criterion.max_qalpha_deg_psf,
            "ground_impact": True, "exception": True,
            "text": criterion.text(),
            "from": "file" if criterion.from_file else "default",
            "origin": criterion.origin()}


def stats_json(res: MonteCarloResult) -> dict:
    return {"base": res.base, "steering": res.steering, "seed": res.seed, "runs": res.runs,
            "sets": list(res.sets), "dispersions": res.dset.source,
            "dispersions_sha256": res.dset.sha256,
            "failure_definition": failure_definition(res.dset.failure),
            "statistics": res.stats,
            "requirement": requirement(res.stats, res.dset.failure),
            "sensitivity": res.sensitivity,
            "worst": [{"index": r.index, "why": why, "command": _reflight(res, r)}
                      for why, r in worst_cases(res)]}


def write_outputs(res: MonteCarloResult, out_dir: str | Path) -> dict[str, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"runs": out / "runs.csv", "stats": out / "stats.md", "json": out / "stats.json"}
    paths["runs"].write_text(runs_csv(res))
    paths["stats"].write_text(stats_markdown(res))
    strict_json.write(paths["json"], stats_json(res))
    try:
        paths["plot"] = plot_scatter(res, out / "montecarlo.png")
    except ImportError:                 # no matplotlib: the files without the plot
        pass
    return paths


def plot_scatter(res: MonteCarloResult, path: Path) -> Path:
    ok = _flown(res.records)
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


def print_report(res: MonteCarloResult, paths: dict, file=None) -> None:
    f = file or sys.stdout
    print(stats_markdown(res), file=f)
    rate = res.runs / res.wall_s if res.wall_s > 0 else math.nan
    print(f"{res.runs} flights in {res.wall_s:.1f} s ({rate:.1f} flights/s) on {res.engine}",
          file=f)
    for name, p in paths.items():
        print(f"wrote {p}", file=f)
