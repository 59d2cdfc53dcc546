"""Monte Carlo campaigns: dispersed batch flights, each a pure function of (seed, index).

Dispersions (thrust KBURN2 and gradient, launch angle, wind profile scale and direction, the
flight software's CA and density functionalization errors, sensor noise) are read from a TOML
file; the package's ``rt_sim/studies/dispersions.toml`` documents the format and is the default.

Run ``index`` of a campaign with seed ``seed`` draws every dispersed key from its own stream,
``numpy.random.SeedSequence([seed, index], spawn_key=(crc32(key),))``; the sensor-noise seed
(scenario key ``seed``) comes from the stream named ``"seed"``. Nothing else enters, so the
run is re-flown alone, anywhere, by ``rtsim fly nominal --mode batch --montecarlo SEED:INDEX``
(``mc_scenario``) with the same summary, and a campaign's results do not depend on which
worker flew which run.

Failures: |Q_err| > 50 psf, max q-alpha > 12,000 deg psf (the design limit), or an
exception during the flight (counted, its message kept, the campaign goes on).
"""
from __future__ import annotations

import csv
import hashlib
import io
import math
import shlex
import time
import tomllib
import traceback
import zlib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from flight_sw.options import OptionError, applies, condition_text, toml_literal
from rt_sim import strict_json
from rt_sim.scenario import SCHEMA, Scenario, load_scenario

FAIL_Q_ERR_PSF = 50.0
FAIL_QALPHA_DEG_PSF = 12_000.0
PERCENTILES = (0.135, 99.865)            # +-3 sigma of a normal distribution
NOISE_SEED_STREAM = "seed"
NOT_DISPERSIBLE = ("seed", "name", "description")
# summary entries that measure the machine, not the flight: never compared, never tabulated
TIMING_KEYS = ("wall_s", "realtime_factor")
OUTPUT_KEYS = ("q_err_psf", "max_qalpha_deg_psf", "t_max_qalpha_s", "q_burnout_psf",
               "max_qbar_psf", "alt_burnout_ft", "v_burnout_fps", "gamma_burnout_deg",
               "downrange_burnout_ft", "t_burnout_s", "thrust_est_max_err_pct",
               "mass_est_max_err_pct")
DISTS = {"constant": ("value",), "uniform": ("min", "max"), "normal": ("mean", "std"),
         "truncnormal": ("mean", "std", "min", "max"), "choice": ("values",)}
TRUNC_MAX_TRIES = 10_000


def default_dispersions_path() -> Path:
    return Path(str(resources.files("rt_sim.studies").joinpath("dispersions.toml")))


# --------------------------------------------------------------------------- dispersions
@dataclass(frozen=True)
class Dispersion:
    """One dispersed scenario key."""

    key: str
    dist: str
    params: tuple                         # sorted (name, value) pairs
    when: tuple = ()                      # ((other_key, value), ...)

    def p(self, name: str, default: Any = None) -> Any:
        return dict(self.params).get(name, default)

    def describe(self) -> str:
        p = dict(self.params)
        if self.dist == "constant":
            text = f"{p['value']!r}"
        elif self.dist == "uniform":
            text = f"uniform [{p['min']:g}, {p['max']:g})"
        elif self.dist == "normal":
            text = f"normal mean {p['mean']:g}, std {p['std']:g}"
        elif self.dist == "truncnormal":
            text = (f"normal mean {p['mean']:g}, std {p['std']:g}, truncated to "
                    f"[{p['min']:g}, {p['max']:g}]")
        else:
            w = p.get("weights") or [1.0] * len(p["values"])
            tot = float(sum(w))
            text = ", ".join(f"{v} {wi / tot:.0%}" for v, wi in zip(p["values"], w))
        if self.when:
            text += " when " + ", ".join(f"{k} = {v!r}" for k, v in self.when)
        return text


@dataclass(frozen=True)
class DispersionSet:
    """The parsed file: its dispersions, where it came from and a hash of its text."""

    dispersions: tuple
    source: str
    sha256: str
    is_default: bool = True

    def keys(self) -> list[str]:
        return [d.key for d in self.dispersions]


def _num(key: str, name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise OptionError(f"dispersion {key}: {name} must be a finite number, got {v!r}")
    return float(v)


def _leaves(table: dict, prefix: str = "") -> dict[str, dict]:
    """Nested tables down to the ones that have ``dist``: {dotted key: table}."""
    out: dict[str, dict] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if not isinstance(v, dict):
            raise OptionError(f"dispersion {key}: expected a table with dist = ..., got {v!r}")
        if "dist" in v:
            out[key] = v
        else:
            out.update(_leaves(v, key + "."))
    return out


def parse_dispersions(table: dict, source: str = "<table>", sha256: str = "",
                      is_default: bool = False) -> DispersionSet:
    """Validate a dispersion table (``tomllib`` output); raises OptionError with one line."""
    out = []
    for key, spec in _leaves(table).items():
        if key in NOT_DISPERSIBLE:
            raise OptionError(f"dispersion {key}: cannot be dispersed (the noise seed is "
                              "derived from the run's seed and index)")
        if key not in SCHEMA:
            raise OptionError(f"dispersion {key}: unknown scenario key")
        dist = spec["dist"]
        if dist not in DISTS:
            raise OptionError(f"dispersion {key}: dist must be one of {', '.join(DISTS)}, "
                              f"got {dist!r}")
        allowed = set(DISTS[dist]) | {"dist", "when"} | ({"weights"} if dist == "choice" else set())
        extra = sorted(set(spec) - allowed)
        if extra:
            raise OptionError(f"dispersion {key}: unexpected {', '.join(extra)} for {dist}")
        missing = [n for n in DISTS[dist] if n not in spec]
        if missing:
            raise OptionError(f"dispersion {key}: {dist} needs {', '.join(missing)}")
        params: dict[str, Any] = {}
        if dist == "constant":
            params["value"] = spec["value"]
        elif dist == "choice":
            values = spec["values"]
            if not isinstance(values, list) or not values:
                raise OptionError(f"dispersion {key}: values must be a non-empty list")
            weights = spec.get("weights")
            if weights is not None:
                if not isinstance(weights, list) or len(weights) != len(values):
                    raise OptionError(f"dispersion {key}: weights must be a list as long as "
                                      "values")
                weights = [_num(key, "weights", w) for w in weights]
                if min(weights) < 0.0 or sum(weights) <= 0.0:
                    raise OptionError(f"dispersion {key}: weights must be >= 0, not all 0")
            params["values"] = tuple(values)
            params["weights"] = tuple(weights) if weights is not None else None
        else:
            for n in DISTS[dist]:
                params[n] = _num(key, n, spec[n])
            if "std" in params and params["std"] <= 0.0:
                raise OptionError(f"dispersion {key}: std must be > 0")
            if "min" in params and not params["min"] < params["max"]:
                raise OptionError(f"dispersion {key}: min must be < max")
            if dist == "truncnormal" and not (params["min"] - 6 * params["std"] < params["mean"]
                                              < params["max"] + 6 * params["std"]):
                raise OptionError(f"dispersion {key}: mean too far outside [min, max]")
        when = spec.get("when", {})
        if not isinstance(when, dict):
            raise OptionError(f"dispersion {key}: when must be a table, e.g. "
                              "when = { \"wind.profile\" = \"thesis99\" }")
        out.append(Dispersion(key, dist, tuple(sorted(params.items())),
                              tuple(sorted(when.items()))))
    keys = {d.key for d in out}
    for d in out:
        for other, _v in d.when:
            if other not in keys or other == d.key:
                raise OptionError(f"dispersion {d.key}: when names {other}, which is not "
                                  "another dispersed key")
    dset = DispersionSet(tuple(out), source, sha256, is_default)
    # every value a draw can produce must be one the scenario accepts: check the bounds
    for d in out:
        for v in _extremes(d):
            try:
                SCHEMA[d.key].coerce(d.key, _typed(d.key, v))
            except OptionError as exc:
                raise OptionError(f"dispersion {d.key}: {exc}") from None
    return dset


def _possible(d: Dispersion | None, base: Scenario, key: str) -> set | None:
    """The values ``key`` can take in a run on ``base`` (d: its dispersion, if any); None when
    it is drawn from a continuous distribution."""
    if d is None:
        return {base[key]}
    p = dict(d.params)
    if d.dist == "constant":
        vals = {_typed(key, p["value"])}
    elif d.dist == "choice":
        w = p["weights"] or [1.0] * len(p["values"])
        vals = {_typed(key, v) for v, wi in zip(p["values"], w) if wi > 0.0}
    else:
        return None
    return vals | {base[key]} if d.when else vals


def check_applies(dset: DispersionSet, base: Scenario) -> None:
    """Refuse (one line) a dispersion that can draw its key in a run where the key has no
    effect (rt_sim.scenario's applies_when): its condition is neither held by every run on
    ``base`` nor required by the dispersion's ``when``."""
    by_key = {d.key: d for d in dset.dispersions}
    for d in dset.dispersions:
        cond = SCHEMA[d.key].applies_when
        if cond is None:
            continue
        other, allowed = cond
        when = dict(d.when)
        need = f"has no effect unless {condition_text(SCHEMA[d.key])}"
        if other in when:
            if when[other] in allowed:
                continue
            raise OptionError(f"dispersion {d.key}: {need}, but its when asks for "
                              f"{other} = {toml_literal(when[other])}")
        can = _possible(by_key.get(other), base, other)
        if can is not None and can <= set(allowed):
            continue
        if other in by_key:
            raise OptionError(f"dispersion {d.key}: {need}, which the draws of {other} can "
                              f"miss: add when = {{ \"{other}\" = {toml_literal(allowed[0])} }}")
        raise OptionError(f"dispersion {d.key}: {need} (the base scenario has "
                          f"{toml_literal(base[other])})")


def _extremes(d: Dispersion) -> list:
    p = dict(d.params)
    if d.dist == "constant":
        return [p["value"]]
    if d.dist == "choice":
        return list(p["values"])
    if d.dist in ("uniform", "truncnormal"):
        return [p["min"], p["max"]]
    return [p["mean"]]


def load_dispersions(path: str | Path | None = None) -> DispersionSet:
    """The default file, or ``path``; raises OptionError with one line."""
    is_default = path is None
    p = default_dispersions_path() if path is None else Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise OptionError(f"--dispersions {p}: cannot read ({exc.__class__.__name__})") from None
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise OptionError(f"--dispersions {p}: malformed TOML ({exc})") from None
    sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return parse_dispersions(table, str(p), sha, is_default)


# --------------------------------------------------------------------------- draws
def stream(seed: int, index: int, name: str) -> np.random.Generator:
    """The generator of one key in run (seed, index)."""
    ss = np.random.SeedSequence([int(seed), int(index)],
                                spawn_key=(zlib.crc32(name.encode("utf-8")),))
    return np.random.default_rng(ss)


def noise_seed(seed: int, index: int) -> int:
    """The scenario ``seed`` (sensor noise) of run (seed, index)."""
    ss = np.random.SeedSequence([int(seed), int(index)],
                                spawn_key=(zlib.crc32(NOISE_SEED_STREAM.encode("utf-8")),))
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def _typed(key: str, value: Any) -> Any:
    kind = SCHEMA[key].kind
    if kind is int and isinstance(value, float):
        return int(round(value))
    if kind is float and isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def _draw_one(d: Dispersion, rng: np.random.Generator) -> Any:
    p = dict(d.params)
    if d.dist == "constant":
        return p["value"]
    if d.dist == "uniform":
        return float(rng.uniform(p["min"], p["max"]))
    if d.dist == "normal":
        return float(rng.normal(p["mean"], p["std"]))
    if d.dist == "truncnormal":
        for _ in range(TRUNC_MAX_TRIES):
            v = float(rng.normal(p["mean"], p["std"]))
            if p["min"] <= v <= p["max"]:
                return v
        raise OptionError(f"dispersion {d.key}: truncated normal found no value in range")
    values = p["values"]
    w = p["weights"]
    probs = None if w is None else np.asarray(w, dtype=float) / float(sum(w))
    return values[int(rng.choice(len(values), p=probs))]


def draw(dset: DispersionSet, seed: int, index: int) -> dict[str, Any]:
    """The dispersed scenario keys of run (seed, index), and its noise ``seed``."""
    if seed < 0 or index < 0:
        raise OptionError(f"Monte Carlo run {seed}:{index}: seed and index must be >= 0")
    drawn = {d.key: _typed(d.key, _draw_one(d, stream(seed, index, d.key)))
             for d in dset.dispersions}
    out = {}
    for d in dset.dispersions:
        if all(drawn.get(k) == v for k, v in d.when):
            out[d.key] = drawn[d.key]
    out["seed"] = noise_seed(seed, index)
    return out


def run_name(base: str, seed: int, index: int) -> str:
    return f"{base}-mc{seed}:{index}"


def mc_scenario(base: str, seed: int, index: int, dset: DispersionSet,
                sets: list[str] | None = None, steering: str | None = None) -> Scenario:
    """The scenario of run (seed, index): ``base`` with ``sets`` and ``steering``, then the
    draws on top (a dispersed key overrides a ``--set`` of the same key)."""
    sets = list(sets or [])
    if steering:
        sets.append(f"fsw.steering={steering}")
    scn = load_scenario(base, sets)
    check_applies(dset, scn)
    over = draw(dset, seed, index)
    over["name"] = run_name(scn.name, seed, index)
    # the noise seed only where there is noise (a seed without it would be refused: it has
    # no effect)
    if not applies(SCHEMA, {**scn.values, **over}, "seed"):
        del over["seed"]
    out = scn.with_overrides(over)
    return Scenario(out["name"], out.values, out.source, out.explicit)


def deterministic_summary(summary: dict) -> dict:
    """The summary without the entries that time the machine."""
    return {k: v for k, v in summary.items() if k not in TIMING_KEYS}


def parse_run_ref(text: str) -> tuple[int, int, str | None]:
    """``SEED:INDEX`` or ``SEED:INDEX:PATH`` (a dispersion file other than the default)."""
    parts = text.split(":", 2)
    try:
        seed, index = int(parts[0]), int(parts[1])
    except (ValueError, IndexError):
        raise OptionError(f"--montecarlo {text!r}: expected SEED:INDEX, e.g. 7:42") from None
    if seed < 0 or index < 0:
        raise OptionError(f"--montecarlo {text!r}: seed and index must be >= 0")
    return seed, index, (parts[2] if len(parts) == 3 and parts[2] else None)


def reflight_command(base: str, steering: str | None, seed: int, index: int,
                     dset: DispersionSet, sets: Sequence[str] = ()) -> str:
    ref = f"{seed}:{index}" if dset.is_default else f"{seed}:{index}:{dset.source}"
    cmd = f"rtsim fly {base} --mode batch --montecarlo {ref}"
    if steering and steering != "predictive":
        cmd += f" --steering {steering}"
    for item in sets:
        cmd += f" --set {shlex.quote(item)}"
    return cmd


# --------------------------------------------------------------------------- one run
def run_one(base: str, steering: str, seed: int, index: int, dset: DispersionSet,
            sets: Sequence[str] = ()) -> dict:
    """Fly run (seed, index); never raises: a failed flight is a record with ``error``."""
    from rt_sim.run.flight import fly_batch
    rec: dict[str, Any] = {"index": index, "seed": seed}
    try:
        scn = mc_scenario(base, seed, index, dset, list(sets), steering=steering)
        rec["inputs"] = {k: scn[k] for k in (*dset.keys(), "seed")}
        flight = fly_batch(scn)
        rec["summary"] = deterministic_summary(flight.summary)
        rec["wall_s"] = flight.summary.get("wall_s", math.nan)
        rec["error"] = ""
    except Exception as exc:                    # noqa: BLE001 - a failed run is data
        rec.setdefault("inputs", {})
        rec["summary"] = {}
        rec["wall_s"] = math.nan
        last = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
        where = f" at {Path(last.filename).name}:{last.lineno}" if last else ""
        rec["error"] = f"{exc.__class__.__name__}: {exc}{where}"
    rec["failure"] = failure_reason(rec)
    return rec


def failure_reason(rec: dict) -> str:
    if rec.get("error"):
        return "exception"
    s = rec["summary"]
    q_err, qa = s.get("q_err_psf", math.nan), s.get("max_qalpha_deg_psf", math.nan)
    reasons = []
    if not math.isfinite(q_err) or abs(q_err) > FAIL_Q_ERR_PSF:
        reasons.append(f"|Q_err| > {FAIL_Q_ERR_PSF:g} psf")
    if not math.isfinite(qa) or qa > FAIL_QALPHA_DEG_PSF:
        reasons.append(f"max q-alpha > {FAIL_QALPHA_DEG_PSF:,.0f} deg psf")
    return "; ".join(reasons)


# --------------------------------------------------------------------------- campaign
@dataclass
class MonteCarloResult:
    base: str
    steering: str
    seed: int
    runs: int
    dset: DispersionSet
    records: list
    wall_s: float = math.nan
    engine: str = ""
    stats: dict = field(default_factory=dict)
    sets: tuple = ()                    # --set KEY=VALUE applied to every run, before the draws


def run_campaign(runs: int, seed: int, steering: str = "predictive", base: str = "nominal",
                 dset: DispersionSet | None = None, engine=None,
                 sets: Sequence[str] = ()) -> MonteCarloResult:
    """Fly runs 0..runs-1 of campaign ``seed`` on ``engine`` (a started rt_sim.studies.distributed
    Engine; None: in this process); ``sets`` (``KEY=VALUE``) apply to every run before its
    draws, as ``rtsim fly --set`` does."""
    from rt_sim.studies.distributed import INPROCESS, Engine
    if runs < 1:
        raise OptionError(f"--runs {runs}: must be at least 1")
    if seed < 0:
        raise OptionError(f"--seed {seed}: must be >= 0")
    dset = dset or load_dispersions()
    sets = tuple(sets)
    # refuse a bad base or set, or a dispersion without effect, up front
    check_applies(dset, load_scenario(base, [*sets, f"fsw.steering={steering}"]))
    own = engine is None
    if own:
        engine = Engine(INPROCESS, progress=False).start()
    try:
        t0 = time.perf_counter()
        records = engine.map(run_one, [(base, steering, seed, i, dset, sets)
                                       for i in range(runs)],
                             desc=f"montecarlo {seed}")
        wall = time.perf_counter() - t0
    finally:
        if own:
            engine.close()
    res = MonteCarloResult(base, steering, seed, runs, dset, records, wall, engine.description,
                           sets=sets)
    res.stats = statistics(records)
    return res


def statistics(records: list) -> dict:
    ok = [r for r in records if not r["error"]]
    out: dict[str, Any] = {"runs": len(records), "flown": len(ok),
                           "exceptions": len(records) - len(ok)}
    for key in ("q_err_psf", "max_qalpha_deg_psf", "thrust_est_max_err_pct",
                "mass_est_max_err_pct"):
        vals = np.array([r["summary"][key] for r in ok if key in r["summary"]], dtype=float)
        vals = vals[np.isfinite(vals)]
        if vals.size == 0:
            out[key] = {}
            continue
        out[key] = {"mean": float(vals.mean()),
                    "std": float(vals.std(ddof=1)) if vals.size > 1 else 0.0,
                    "min": float(vals.min()), "max": float(vals.max()),
                    f"p{PERCENTILES[0]:g}": float(np.percentile(vals, PERCENTILES[0])),
                    f"p{PERCENTILES[1]:g}": float(np.percentile(vals, PERCENTILES[1]))}
    abs_q = np.array([abs(r["summary"]["q_err_psf"]) for r in ok], dtype=float)
    out["abs_q_err_psf_max"] = float(abs_q.max()) if abs_q.size else math.nan
    fails = [r for r in records if r["failure"]]
    out["failures"] = len(fails)
    out["failure_rate"] = len(fails) / len(records) if records else math.nan
    out["failures_q_err"] = sum("Q_err" in r["failure"] for r in fails)
    out["failures_qalpha"] = sum("q-alpha" in r["failure"] for r in fails)
    out["failure_indices"] = [r["index"] for r in fails]
    return out


def worst_cases(res: MonteCarloResult, n: int = 10) -> list[tuple[str, dict]]:
    """(why, record) for the failures, then the n worst |Q_err| and max q-alpha not yet
    listed."""
    ok = [r for r in res.records if not r["error"]]
    listed: dict[int, str] = {}
    for r in res.records:
        if r["failure"]:
            listed[r["index"]] = f"failure: {r['failure']}"
    by_q = sorted(ok, key=lambda r: -abs(r["summary"]["q_err_psf"]))[:n]
    by_qa = sorted(ok, key=lambda r: -r["summary"]["max_qalpha_deg_psf"])[:n]
    for rank, r in enumerate(by_q, 1):
        listed.setdefault(r["index"], f"|Q_err| rank {rank}")
    for rank, r in enumerate(by_qa, 1):
        listed.setdefault(r["index"], f"max q-alpha rank {rank}")
    by_index = {r["index"]: r for r in res.records}
    order = sorted(listed, key=lambda i: (not by_index[i]["failure"],
                                          -abs(by_index[i]["summary"].get("q_err_psf", 0.0))))
    return [(listed[i], by_index[i]) for i in order]


# --------------------------------------------------------------------------- output
def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return repr(v)
    return str(v)


def runs_csv(res: MonteCarloResult) -> str:
    """The per-run table: index, inputs, outputs, failure, error, command (no timings, so
    the text itself is reproducible)."""
    keys = [*res.dset.keys(), "seed"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["index", *[f"in.{k}" for k in keys], *OUTPUT_KEYS, "failure", "error",
                "command"])
    for r in res.records:
        inputs = r["inputs"] or draw(res.dset, res.seed, r["index"])
        w.writerow([r["index"], *[_fmt(inputs.get(k, "")) for k in keys],
                    *[_fmt(r["summary"].get(k, "")) for k in OUTPUT_KEYS], r["failure"],
                    r["error"], reflight_command(res.base, res.steering, res.seed, r["index"],
                                                 res.dset, res.sets)])
    return buf.getvalue()


def _row_inputs(res: MonteCarloResult, r: dict) -> str:
    """The keys this run's draws set (conditional ones only where they apply), constants
    left out."""
    applied = draw(res.dset, res.seed, r["index"])
    const = {d.key for d in res.dset.dispersions if d.dist == "constant"}
    parts = []
    for k, v in applied.items():
        if k == "seed" or k in const:
            continue
        parts.append(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}")
    return ", ".join(parts)


def stats_markdown(res: MonteCarloResult, n_worst: int = 10) -> str:
    s = res.stats
    lo, hi = (f"p{p:g}" for p in PERCENTILES)
    lines = [f"# Monte Carlo: {res.runs} runs, seed {res.seed}, {res.steering} steering, "
             f"base scenario {res.base}", "",
             f"Dispersions: `{res.dset.source}` (sha256 {res.dset.sha256[:12]})", ""]
    if res.sets:
        lines[-1:-1] = ["", "Set for every run, before the draws: "
                        + ", ".join(f"`{x}`" for x in res.sets)]
    for d in res.dset.dispersions:
        lines.append(f"- `{d.key}`: {d.describe()}")
    lines += ["- `seed` (sensor noise): from SeedSequence([seed, index]) per run", "",
              "## Statistics", "",
              f"Over the {s['flown']} runs flown ({s['exceptions']} raised an exception). "
              f"Percentiles {PERCENTILES[0]:g} / {PERCENTILES[1]:g} (+-3 sigma of a normal), "
              "linear interpolation"
              + (" (fewer than ~740 runs: these are close to the extremes)"
                 if s["flown"] < 740 else "") + ".", "",
              "| quantity | mean | std | min | max | 0.135 % | 99.865 % |",
              "|---|---|---|---|---|---|---|"]
    names = {"q_err_psf": "Q_err, psf", "max_qalpha_deg_psf": "max q-alpha, deg psf",
             "thrust_est_max_err_pct": "thrust est. max err (t > 16 s), %",
             "mass_est_max_err_pct": "mass est. max err (t > 16 s), %"}
    for key, label in names.items():
        st = s.get(key) or {}
        if not st:
            continue
        fmt = "{:,.0f}" if key == "max_qalpha_deg_psf" else "{:+.2f}" if key == "q_err_psf" \
            else "{:+.3f}"
        lines.append(f"| {label} | " + " | ".join(
            fmt.format(st[c]) if c != "std" else fmt.replace("+", "").format(st[c])
            for c in ("mean", "std", "min", "max", lo, hi)) + " |")
    lines += ["", f"Failures (|Q_err| > {FAIL_Q_ERR_PSF:g} psf, max q-alpha > "
              f"{FAIL_QALPHA_DEG_PSF:,.0f} deg psf, or an exception): **{s['failures']} of "
              f"{s['runs']}** ({100 * s['failure_rate']:.1f} %): {s['failures_q_err']} on "
              f"Q_err, {s['failures_qalpha']} on q-alpha, {s['exceptions']} exceptions.", "",
              "## Worst cases", "",
              "| index | why | Q_err psf | max q-alpha (t) | inputs | re-fly |",
              "|---|---|---|---|---|---|"]
    for why, r in worst_cases(res, n_worst):
        sm = r["summary"]
        qa = (f"{sm['max_qalpha_deg_psf']:,.0f} ({sm['t_max_qalpha_s']:.2f})"
              if sm else r["error"])
        qe = f"{sm['q_err_psf']:+.2f}" if sm else ""
        cmd = reflight_command(res.base, res.steering, res.seed, r["index"], res.dset, res.sets)
        lines.append(f"| {r['index']} | {why} | {qe} | {qa} | {_row_inputs(res, r)} | `{cmd}` |")
    return "\n".join(lines) + "\n"


def stats_json(res: MonteCarloResult) -> dict:
    return {"base": res.base, "steering": res.steering, "seed": res.seed, "runs": res.runs,
            "sets": list(res.sets), "dispersions": res.dset.source, "dispersions_sha256": res.dset.sha256,
            "failure_definition": {"abs_q_err_psf_gt": FAIL_Q_ERR_PSF,
                                   "max_qalpha_deg_psf_gt": FAIL_QALPHA_DEG_PSF,
                                   "exception": True},
            "statistics": res.stats,
            "worst": [{"index": r["index"], "why": why,
                       "command": reflight_command(res.base, res.steering, res.seed,
                                                   r["index"], res.dset, res.sets)}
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
    except ImportError:
        pass
    return paths


def plot_scatter(res: MonteCarloResult, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    ok = [r for r in res.records if not r["error"]]
    q = np.array([r["summary"]["q_err_psf"] for r in ok])
    qa = np.array([r["summary"]["max_qalpha_deg_psf"] for r in ok])
    failed = np.array([bool(r["failure"]) for r in ok], dtype=bool)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    ax[0].scatter(q[~failed], qa[~failed], s=8, label="ok")
    ax[0].scatter(q[failed], qa[failed], s=12, c="red", label="failure")
    ax[0].axvline(-FAIL_Q_ERR_PSF, color="grey", ls="--")
    ax[0].axvline(FAIL_Q_ERR_PSF, color="grey", ls="--")
    ax[0].axhline(FAIL_QALPHA_DEG_PSF, color="grey", ls="--")
    ax[0].set_xlabel("Q_err, psf")
    ax[0].set_ylabel("max q-alpha, deg psf")
    ax[0].legend()
    ax[1].hist(q, bins=40)
    ax[1].set_xlabel("Q_err, psf")
    ax[1].set_ylabel("runs")
    fig.suptitle(f"Monte Carlo seed {res.seed}, {res.runs} runs, {res.steering}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def print_report(res: MonteCarloResult, paths: dict, file=None) -> None:
    import sys
    f = file or sys.stdout
    print(stats_markdown(res), file=f)
    rate = res.runs / res.wall_s if res.wall_s > 0 else math.nan
    print(f"{res.runs} flights in {res.wall_s:.1f} s ({rate:.1f} flights/s) on {res.engine}",
          file=f)
    for name, p in paths.items():
        print(f"wrote {p}", file=f)
