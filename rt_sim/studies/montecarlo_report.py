"""A Monte Carlo campaign's files and printed report: ``runs.csv`` (one row a run: its draws,
outputs, failure and re-flight command), ``stats.md`` (statistics, failures, requirement,
worst cases, sensitivity), ``stats.json`` and, through montecarlo_plots, ``montecarlo.png``.
"""
from __future__ import annotations

import csv
import io
import math
import sys
from pathlib import Path
from typing import Any

from rt_sim import strict_json
from rt_sim.studies.dispersions import FailureCriterion
from rt_sim.studies.draws import draw, reflight_command
from rt_sim.studies.montecarlo_plots import plot_scatter
from rt_sim.studies.montecarlo_records import MonteCarloResult, RunRecord
from rt_sim.studies.montecarlo_sensitivity import sensitivity, worst_cases
from rt_sim.studies.montecarlo_stats import (CONFIDENCE, PERCENTILES, RELIABILITY, STANDARD_RUNS,
                                             STAT_QUANTITIES, flown, requirement)

OUTPUT_KEYS = ("q_err_psf", "max_qalpha_deg_psf", "t_max_qalpha_s", "q_burnout_psf",
               "max_qbar_psf", "alt_burnout_ft", "v_burnout_fps", "gamma_burnout_deg",
               "downrange_burnout_ft", "t_burnout_s", "thrust_est_max_err_pct",
               "mass_est_max_err_pct", "nozzle_at_limit_frames", "sounding_factor")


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
              if sm and "max_qalpha_deg_psf" in sm else r.error or "n/a")
        qe = f"{sm['q_err_psf']:+.2f}" if sm and "q_err_psf" in sm else "n/a"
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


def _sensitivity_lines(res: MonteCarloResult, sens: dict) -> list[str]:
    rho = sens["spearman"]
    if not rho:
        return ["", "## Sensitivity", "", "No run flew: nothing to rank."]
    keys = sorted(rho["q_err_psf"], key=lambda k: -max(abs(rho[o][k]) for o in rho))
    lines = ["", "## Sensitivity", "",
             "Spearman rank correlation of each numeric dispersed key with the outputs "
             f"(|rho| above ~{2.0 / math.sqrt(max(len(flown(res.records)), 1)):.2f} is "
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


def stats_markdown(res: MonteCarloResult, n_worst: int = 10, sens: dict | None = None) -> str:
    """stats.md; ``sens``: the campaign's ``sensitivity``, if already computed."""
    crit = res.dset.failure
    lines = (_heading_lines(res) + _statistics_lines(res.stats) + _failure_lines(res.stats, crit)
             + _requirement_lines(res.stats, crit) + _worst_lines(res, n_worst)
             + _sensitivity_lines(res, sensitivity(res) if sens is None else sens))
    return "\n".join(lines) + "\n"


def failure_definition(criterion: FailureCriterion) -> dict:
    """stats.json's ``failure_definition``: the criterion's numbers, its text and origin."""
    return {"abs_q_err_psf_gt": criterion.q_err_psf,
            "max_qalpha_deg_psf_gt": criterion.max_qalpha_deg_psf,
            "ground_impact": True, "exception": True,
            "text": criterion.text(),
            "from": "file" if criterion.from_file else "default",
            "origin": criterion.origin()}


def stats_json(res: MonteCarloResult, sens: dict | None = None) -> dict:
    """stats.json; ``sens``: the campaign's ``sensitivity``, if already computed."""
    return {"base": res.base, "steering": res.steering, "seed": res.seed, "runs": res.runs,
            "sets": list(res.sets), "dispersions": res.dset.source,
            "dispersions_sha256": res.dset.sha256,
            "failure_definition": failure_definition(res.dset.failure),
            "statistics": res.stats,
            "requirement": requirement(res.stats, res.dset.failure),
            "sensitivity": sensitivity(res) if sens is None else sens,
            "worst": [{"index": r.index, "why": why, "command": _reflight(res, r)}
                      for why, r in worst_cases(res)]}


def write_outputs(res: MonteCarloResult, out_dir: str | Path) -> dict[str, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"runs": out / "runs.csv", "stats": out / "stats.md", "json": out / "stats.json"}
    paths["runs"].write_text(runs_csv(res))
    sens = sensitivity(res)                 # once, for both files
    paths["stats"].write_text(stats_markdown(res, sens=sens))
    strict_json.write(paths["json"], stats_json(res, sens))
    try:
        paths["plot"] = plot_scatter(res, out / "montecarlo.png")
    except ImportError:                 # no matplotlib: the files without the plot
        pass
    return paths


def print_report(res: MonteCarloResult, paths: dict, file=None) -> None:
    f = file or sys.stdout
    print(stats_markdown(res), file=f)
    rate = res.runs / res.wall_s if res.wall_s > 0 else math.nan
    print(f"{res.runs} flights in {res.wall_s:.1f} s ({rate:.1f} flights/s) on {res.engine}",
          file=f)
    for name, p in paths.items():
        print(f"wrote {p}", file=f)
