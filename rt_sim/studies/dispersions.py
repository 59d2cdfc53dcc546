"""The Monte Carlo dispersion file: parsing and validating it.

A TOML file, one table per dispersed scenario key (nested by its dots), each with ``dist``
and its parameters, optionally ``when = { "other.key" = value }``; the package's
``rt_sim/studies/dispersions.toml`` documents the format and is the default. Every error is
an OptionError of one line that names the key. Drawing from a parsed set is
rt_sim.studies.draws.

One top-level table is not a dispersion: ``[failure]``, the set's failure criterion
(``FailureCriterion``), ``q_err_psf`` and ``max_qalpha_deg_psf``, both required. A run of
the set fails when |Q_err| exceeds the one or max q-alpha the other (or the flight raises,
or hits the ground). A file without the table is judged by ``DEFAULT_FAILURE``, today's
20 psf and the 12,000 deg psf design limit, and its outputs say so.
"""
from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from flight_sw.options import OptionError, condition_text, parse_assignment, toml_literal
from rt_sim.plant.vehicle import QALPHA_DESIGN_LIMIT_DEG_PSF
from rt_sim.scenario import SCHEMA, Scenario, load_scenario

NOT_DISPERSIBLE = ("seed", "name", "description")
DISTS = {"constant": ("value",), "uniform": ("min", "max"), "normal": ("mean", "std"),
         "truncnormal": ("mean", "std", "min", "max"), "choice": ("values",)}


def default_dispersions_path() -> Path:
    return Path(str(resources.files("rt_sim.studies").joinpath("dispersions.toml")))


# --------------------------------------------------------------------------- the model
FAILURE_TABLE = "failure"
FAILURE_KEYS = ("q_err_psf", "max_qalpha_deg_psf")


@dataclass(frozen=True)
class FailureCriterion:
    """When a run of a dispersion set fails: |Q_err| > ``q_err_psf`` or max q-alpha >
    ``max_qalpha_deg_psf`` (a missing or non-finite value fails too). ``from_file``: the
    numbers are the file's ``[failure]`` table, not the default."""

    q_err_psf: float
    max_qalpha_deg_psf: float
    from_file: bool = False

    def reasons(self, q_err_psf: float, max_qalpha_deg_psf: float) -> list[str]:
        """What a run with these outputs fails on; [] when it does not fail. The one
        definition of the Monte Carlo's failure test on the flight's numbers."""
        out = []
        if not math.isfinite(q_err_psf) or abs(q_err_psf) > self.q_err_psf:
            out.append(f"|Q_err| > {self.q_err_psf:g} psf")
        if not math.isfinite(max_qalpha_deg_psf) or max_qalpha_deg_psf > self.max_qalpha_deg_psf:
            out.append(f"max q-alpha > {self.max_qalpha_deg_psf:,.0f} deg psf")
        return out

    def text(self) -> str:
        """``|Q_err| > 25 psf or max q-alpha > 12,000 deg psf``."""
        return (f"|Q_err| > {self.q_err_psf:g} psf or max q-alpha > "
                f"{self.max_qalpha_deg_psf:,.0f} deg psf")

    def origin(self) -> str:
        return ("the file's [failure] table" if self.from_file else
                "the default: the file has no [failure] table")


# a file without [failure]: the criterion of the thesis's cases before issue 31
DEFAULT_FAILURE = FailureCriterion(20.0, QALPHA_DESIGN_LIMIT_DEG_PSF)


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
    failure: FailureCriterion = DEFAULT_FAILURE

    def keys(self) -> list[str]:
        return [d.key for d in self.dispersions]


def typed_value(key: str, value: Any) -> Any:
    """``value`` (a draw or a file's value) as the type scenario key ``key`` holds."""
    kind = SCHEMA[key].kind
    if kind is int and isinstance(value, float):
        return int(round(value))
    if kind is float and isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


# --------------------------------------------------------------------------- parsing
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


def _check_key(key: str) -> None:
    """A scenario key that may be dispersed."""
    if key in NOT_DISPERSIBLE:
        raise OptionError(f"dispersion {key}: cannot be dispersed (the noise seed is "
                          "derived from the run's seed and index)")
    if key not in SCHEMA:
        raise OptionError(f"dispersion {key}: unknown scenario key")


def _check_fields(key: str, spec: dict) -> str:
    """A known ``dist`` with exactly its parameters (and ``when``); returns the dist."""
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
    return dist


def _constant_params(key: str, dist: str, spec: dict) -> dict[str, Any]:
    return {"value": spec["value"]}


def _choice_weights(key: str, weights: Any, n_values: int) -> tuple | None:
    if weights is None:
        return None
    if not isinstance(weights, list) or len(weights) != n_values:
        raise OptionError(f"dispersion {key}: weights must be a list as long as values")
    weights = [_num(key, "weights", w) for w in weights]
    if min(weights) < 0.0 or sum(weights) <= 0.0:
        raise OptionError(f"dispersion {key}: weights must be >= 0, not all 0")
    return tuple(weights)


def _choice_params(key: str, dist: str, spec: dict) -> dict[str, Any]:
    values = spec["values"]
    if not isinstance(values, list) or not values:
        raise OptionError(f"dispersion {key}: values must be a non-empty list")
    return {"values": tuple(values),
            "weights": _choice_weights(key, spec.get("weights"), len(values))}


def _numeric_params(key: str, dist: str, spec: dict) -> dict[str, Any]:
    """uniform, normal, truncnormal: finite numbers, std > 0, min < max, and a truncated
    normal's mean within 6 std of its range."""
    params = {n: _num(key, n, spec[n]) for n in DISTS[dist]}
    if "std" in params and params["std"] <= 0.0:
        raise OptionError(f"dispersion {key}: std must be > 0")
    if "min" in params and not params["min"] < params["max"]:
        raise OptionError(f"dispersion {key}: min must be < max")
    if dist == "truncnormal" and not (params["min"] - 6 * params["std"] < params["mean"]
                                      < params["max"] + 6 * params["std"]):
        raise OptionError(f"dispersion {key}: mean too far outside [min, max]")
    return params


_PARAMS = {"constant": _constant_params, "choice": _choice_params,
           "uniform": _numeric_params, "normal": _numeric_params,
           "truncnormal": _numeric_params}


def _when(key: str, spec: dict) -> dict:
    when = spec.get("when", {})
    if not isinstance(when, dict):
        raise OptionError(f"dispersion {key}: when must be a table, e.g. "
                          "when = { \"wind.profile\" = \"thesis99\" }")
    return when


def _parse_one(key: str, spec: dict) -> Dispersion:
    """One leaf table of the file, checked on its own."""
    _check_key(key)
    dist = _check_fields(key, spec)
    params = _PARAMS[dist](key, dist, spec)
    return Dispersion(key, dist, tuple(sorted(params.items())),
                      tuple(sorted(_when(key, spec).items())))


def _check_when_keys(dispersions: tuple) -> None:
    """Every ``when`` names another dispersed key."""
    keys = {d.key for d in dispersions}
    for d in dispersions:
        for other, _v in d.when:
            if other not in keys or other == d.key:
                raise OptionError(f"dispersion {d.key}: when names {other}, which is not "
                                  "another dispersed key")


def _extremes(d: Dispersion) -> list:
    p = dict(d.params)
    if d.dist == "constant":
        return [p["value"]]
    if d.dist == "choice":
        return list(p["values"])
    if d.dist in ("uniform", "truncnormal"):
        return [p["min"], p["max"]]
    return [p["mean"]]


def _check_bounds(d: Dispersion) -> None:
    """Every value a draw can produce must be one the scenario accepts: check the bounds."""
    for v in _extremes(d):
        try:
            SCHEMA[d.key].coerce(d.key, typed_value(d.key, v))
        except OptionError as exc:
            raise OptionError(f"dispersion {d.key}: {exc}") from None


def parse_failure(spec: Any) -> FailureCriterion:
    """The ``[failure]`` table: exactly ``q_err_psf`` and ``max_qalpha_deg_psf``, each a
    finite number > 0; raises OptionError with one line naming the key."""
    if not isinstance(spec, dict):
        raise OptionError(f"{FAILURE_TABLE}: expected a table with "
                          f"{' and '.join(FAILURE_KEYS)}, got {spec!r}")
    extra = sorted(set(spec) - set(FAILURE_KEYS))
    if extra:
        raise OptionError(f"{FAILURE_TABLE}.{extra[0]}: unknown key (expected "
                          f"{', '.join(FAILURE_KEYS)})")
    values = []
    for name in FAILURE_KEYS:
        key = f"{FAILURE_TABLE}.{name}"
        if name not in spec:
            raise OptionError(f"{key}: missing (the [failure] table needs "
                              f"{' and '.join(FAILURE_KEYS)})")
        v = spec[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                or v <= 0:
            raise OptionError(f"{key}: must be a finite number > 0, got {v!r}")
        values.append(float(v))
    return FailureCriterion(*values, from_file=True)


def parse_dispersions(table: dict, source: str = "<table>", sha256: str = "",
                      is_default: bool = False) -> DispersionSet:
    """Validate a dispersion table (``tomllib`` output); raises OptionError with one line."""
    table = dict(table)
    failure = (parse_failure(table.pop(FAILURE_TABLE)) if FAILURE_TABLE in table
               else DEFAULT_FAILURE)
    dispersions = tuple(_parse_one(key, spec) for key, spec in _leaves(table).items())
    _check_when_keys(dispersions)
    for d in dispersions:
        _check_bounds(d)
    return DispersionSet(dispersions, source, sha256, is_default, failure)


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
    try:
        return parse_dispersions(table, str(p), sha, is_default)
    except OptionError as exc:                  # the key at fault, and the file it is in
        raise OptionError(f"--dispersions {p}: {exc}") from None


# --------------------------------------------------------------------------- on a base scenario
def _possible(d: Dispersion | None, base: Scenario, key: str) -> set | None:
    """The values ``key`` can take in a run on ``base`` (d: its dispersion, if any); None when
    it is drawn from a continuous distribution."""
    if d is None:
        return {base[key]}
    p = dict(d.params)
    if d.dist == "constant":
        vals = {typed_value(key, p["value"])}
    elif d.dist == "choice":
        w = p["weights"] or [1.0] * len(p["values"])
        vals = {typed_value(key, v) for v, wi in zip(p["values"], w) if wi > 0.0}
    else:
        return None
    return vals | {base[key]} if d.when else vals


def check_sets(dset: DispersionSet, sets) -> None:
    """Refuse (one line) a ``--set`` of a key the file draws in every run: the draw would win
    and the setting would change nothing. A key drawn only ``when`` its condition holds keeps
    the setting in the other runs, and is let through."""
    drawn = {d.key for d in dset.dispersions if not d.when}
    for item in sets:
        key = parse_assignment(item)[0]
        if key in drawn:
            raise OptionError(f"--set {key}: the dispersion file ({dset.source}) draws it in "
                              "every run, and the draw wins; change it in a copy of the file "
                              "(--dispersions PATH)")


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


def check_campaign(dset: DispersionSet, base: str, sets, steering: str | None = None
                   ) -> Scenario:
    """The base scenario of a campaign's runs (``base`` with ``sets`` and, given, the
    steering law), after refusing in one line what no run would fly as asked: a bad base or
    set (load_scenario), a set the draws would override (check_sets), a dispersion without
    effect on it (check_applies)."""
    check_sets(dset, sets)
    scn = load_scenario(base, [*sets, *([f"fsw.steering={steering}"] if steering else [])])
    check_applies(dset, scn)
    return scn
