"""One-at-a-time error budget: what each dispersion alone costs in Q_err and q-alpha.

The Monte Carlo says how often the flight software misses; its sensitivity view says which keys
correlate with the misses. The budget says how much each key costs on its own: every dispersed
key of a dispersion file is flown at both ends of its range (a truncated normal's bounds, which
the shipped file puts at 3 sigma; a normal's mean +- 3 std; a uniform's min and max) with every
other key at the base scenario's value, and each seeded random process (a key ending in
``seed``: the thrust shape, the wind profile) is flown for ``seeds`` seeds.

What a row flies beside its own key:

* the key's ``when`` conditions (KBURN2 flies with ``propulsion.profile = "scaled"``);
* the file's mission data load (its constant ``mission.load`` and ``mission.sounding``, and
  the constants that apply with them: what the flight software is told of the vehicle and
  of the day is part of every flight of the set, not a dispersion; the program's set flies
  every row with the weighed vehicle's load and the day's sounding, so with its load relief
  and its pressure). The sounding's change by launch time is set to 0 in every row but its
  own (``mission.sounding_seed``, which flies the file's): the sounding then measures the
  row's own wind, calm on a calm base, and the change's cost is that row's;
* the file's constants that the key needs to have an effect: the one its ``applies_when``
  names (the wind model's keys with ``wind.profile = "model"``) and, for a seeded process, the
  constants of its own section (``propulsion.shape_pct`` and ``shape_tau_s`` for
  ``propulsion.shape_seed``).

A row's reference is the base flown with those same extras and the key at its base value (for
a seeded process: the base without the process, its ``when`` conditions only), so its deltas
are the key's alone. The root sum of squares of the rows' largest |delta Q_err| is
a linear estimate of the whole file's 3-sigma spread where the ranges are 3 sigma (a seeded
row's worst of 10 seeds is nearer 2 sigma; keys that interact, as thrust shape and gradient
do, make the Monte Carlo's tails wider than it).

The flights run on rt_sim.studies.distributed's engine, as the campaigns do: ``plan_budget``
lists every row's flights, each distinct flight (a set of values on the base) is flown once
(rows share their references), and the rows are filled from the results in plan order. A
flight is a pure function of its values, so the budget is the same whichever engine flies it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

from flight_sw.options import applies
from rt_sim.run import flight as run_flight     # looked up at call time: a test may replace it
from rt_sim.scenario import SCHEMA, load_scenario
from rt_sim.studies.dispersions import Dispersion, DispersionSet, typed_value
from rt_sim.studies.distributed import timed_map

DEFAULT_SEEDS = 10


@dataclass(frozen=True)
class Flown:
    """One budget flight: its values and what it gave."""

    values: tuple                 # ((key, value), ...) set on the base for this flight
    q_err_psf: float
    max_qalpha_deg_psf: float


@dataclass
class BudgetRow:
    key: str
    kind: str                     # "range" (both ends) or "seeds"
    reference: Flown              # what the row's deltas are taken against (module docstring)
    extras: tuple = ()            # ((key, value), ...) flown beside the key in every flight
    flights: list[Flown] = field(default_factory=list)

    @property
    def worst_dq_psf(self) -> float:
        """The largest |Q_err - reference Q_err| of the row's flights."""
        return max((abs(f.q_err_psf - self.reference.q_err_psf) for f in self.flights),
                   default=0.0)

    @property
    def max_qalpha_deg_psf(self) -> float:
        return max((f.max_qalpha_deg_psf for f in self.flights), default=math.nan)


@dataclass
class Budget:
    base: str
    source: str
    rows: list[BudgetRow]
    skipped: list[tuple[str, str]]      # (key, why): constants and choices are not rows
    flights: int = 0                    # distinct flights flown
    wall_s: float = math.nan            # wall time of the flights on the engine
    engine: str = ""                    # the engine's description

    @property
    def rss_psf(self) -> float:
        return math.sqrt(sum(r.worst_dq_psf ** 2 for r in self.rows))


def range_ends(d: Dispersion) -> tuple[float, float] | None:
    """The two values a numeric dispersion is flown at; None for constants and choices."""
    if d.dist in ("truncnormal", "uniform"):
        return float(d.p("min")), float(d.p("max"))
    if d.dist == "normal":
        return float(d.p("mean")) - 3.0 * float(d.p("std")), \
            float(d.p("mean")) + 3.0 * float(d.p("std"))
    return None


def is_seed(key: str) -> bool:
    return key.rsplit(".", 1)[-1].endswith("seed")


def constants_of(dset: DispersionSet) -> dict:
    """The file's constant keys and their values."""
    return {c.key: typed_value(c.key, c.p("value")) for c in dset.dispersions
            if c.dist == "constant"}


def extras_for(d: Dispersion, dset: DispersionSet) -> dict:
    """What key ``d`` flies with beside itself (module docstring)."""
    constants = constants_of(dset)
    extra = data_load(dset)
    extra.update(d.when)
    cond = SCHEMA[d.key].applies_when
    if cond is not None and cond[0] in constants:
        extra[cond[0]] = constants[cond[0]]
    if is_seed(d.key):
        section = d.key.rsplit(".", 1)[0] + "."
        extra.update({k: v for k, v in constants.items() if k.startswith(section)})
    return extra


LOAD_ROOTS = ("mission.load", "mission.sounding")    # the data load's two parts


def _in_load(key: str) -> bool:
    """Is ``key`` one of LOAD_ROOTS, or a key that applies only with one (in turn)?"""
    while key not in LOAD_ROOTS:
        cond = SCHEMA[key].applies_when
        if cond is None:
            return False
        key = cond[0]
    return True


def data_load(dset: DispersionSet) -> dict:
    """The file's constant mission data load (module docstring): ``mission.load`` and the
    keys that apply with it, and the day's sounding, ``mission.sounding`` and the keys that
    apply with it in turn, its change by launch time at 0: the sounding measures the
    flight's own wind, and the change is the row of ``mission.sounding_seed``."""
    out = {k: v for k, v in constants_of(dset).items() if _in_load(k)}
    if out.get("mission.sounding", "none") != "none":
        out["mission.sounding_change"] = 0.0
    return out


def fly_values(base: str, sets: tuple, values: tuple) -> Flown:
    """One budget flight (a task on the engine): ``base`` with ``sets``, then ``values``
    (((key, value), ...), sorted) set on it."""
    scn = load_scenario(base, list(sets))
    scn = scn.with_overrides(dict(values)) if values else scn
    s = run_flight.fly_batch(scn).summary
    return Flown(values, float(s["q_err_psf"]), float(s["max_qalpha_deg_psf"]))


@dataclass(frozen=True)
class PlannedRow:
    """A row before it is flown: what its reference and its flights set on the base."""

    key: str
    kind: str
    extras: tuple
    reference: tuple                    # ((key, value), ...), sorted
    flights: tuple                      # one sorted ((key, value), ...) per flight


def _values(d: dict) -> tuple:
    return tuple(sorted(d.items()))


def plan_budget(dset: DispersionSet, base: str = "nominal", sets: Sequence[str] = (),
                seeds: int = DEFAULT_SEEDS) -> tuple[list[PlannedRow], list[tuple[str, str]]]:
    """The rows of ``dset``'s budget on ``base`` (with ``sets``), with the values each of
    their flights sets, and the keys that are not rows (key, why)."""
    rows, skipped = [], []
    scn = load_scenario(base, list(sets))
    for d in dset.dispersions:
        if d.key == "seed" or d.dist in ("constant", "choice"):
            skipped.append((d.key, d.dist))
            continue
        extra = extras_for(d, dset)
        if not applies(SCHEMA, {**scn.values, **extra}, d.key):
            skipped.append((d.key, "no effect on this base"))
            continue
        seeded = is_seed(d.key)
        # a seeded process's reference is the flight without it (its extras switch it on)
        ref = _values({**data_load(dset), **dict(d.when)} if seeded else extra)
        values = range(seeds) if seeded else [typed_value(d.key, v) for v in range_ends(d)]
        rows.append(PlannedRow(d.key, "seeds" if seeded else "range", tuple(extra.items()),
                               ref, tuple(_values({**extra, d.key: v}) for v in values)))
    return rows, skipped


def distinct_flights(rows: Sequence[PlannedRow]) -> list[tuple]:
    """Every flight the rows need, once each, in the order the rows first need them."""
    return list(dict.fromkeys(v for r in rows for v in (r.reference, *r.flights)))


def run_budget(dset: DispersionSet, base: str = "nominal", sets: Sequence[str] = (),
               seeds: int = DEFAULT_SEEDS, engine=None) -> Budget:
    """Fly the budget of ``dset`` on ``base`` (with ``sets``) on ``engine`` (a started
    rt_sim.studies.distributed Engine; None: serially in this process)."""
    planned, skipped = plan_budget(dset, base, sets, seeds)
    todo = distinct_flights(planned)
    sets = tuple(sets)
    results, wall, description = timed_map(engine, fly_values,
                                           [(base, sets, v) for v in todo], "budget")
    flown = dict(zip(todo, results))
    rows = [BudgetRow(p.key, p.kind, flown[p.reference], p.extras,
                      [flown[v] for v in p.flights]) for p in planned]
    return Budget(base, dset.source, rows, skipped, len(todo), wall, description)


def _value(fl: Flown, key: str) -> str:
    v = dict(fl.values)[key]
    return f"{v:g}" if isinstance(v, float) else str(v)


def budget_markdown(b: Budget) -> str:
    lines = [f"# Error budget: one dispersion at a time on `{b.base}`", "",
             f"Dispersions: `{b.source}`. Each row: the key alone at both ends of its range, "
             "or its seeded process for each seed; delta against the row's reference (the "
             "base with the row's extras; for a seeded process, the base without it). "
             "`rt_sim/studies/budget.py` says what a row flies.", "",
             "| key | extras | reference Q_err | flown: value -> Q_err (delta), max q-alpha "
             "| worst abs(delta Q_err) psf | max q-alpha deg psf |",
             "|---|---|---|---|---|---|"]
    for r in sorted(b.rows, key=lambda r: -r.worst_dq_psf):
        extras = ", ".join(f"{k}={v}" for k, v in r.extras) or "-"
        flown = "; ".join(f"{_value(f, r.key)} -> {f.q_err_psf:+.1f} "
                          f"({f.q_err_psf - r.reference.q_err_psf:+.1f}), "
                          f"{f.max_qalpha_deg_psf:,.0f}" for f in r.flights)
        lines.append(f"| `{r.key}` | {extras} | {r.reference.q_err_psf:+.1f} | {flown} | "
                     f"{r.worst_dq_psf:.1f} | {r.max_qalpha_deg_psf:,.0f} |")
    lines += ["", f"Root sum of squares of the worst deltas: **{b.rss_psf:.1f} psf**: a linear "
              "estimate of the 3-sigma spread where the ranges are 3 sigma (a seeded row's "
              "worst of 10 seeds is nearer 2 sigma); interactions widen the Monte Carlo's "
              "tails beyond it.", ""]
    if b.skipped:
        lines.append("Not rows: " + ", ".join(f"`{k}` ({why})" for k, why in b.skipped) + ".")
    return "\n".join(lines) + "\n"
