"""The draws of a Monte Carlo run: each a pure function of (seed, index) and the dispersion set.

Run ``index`` of a campaign with seed ``seed`` draws every dispersed key from its own stream,
``numpy.random.SeedSequence([seed, index], spawn_key=(crc32(key),))``; the sensor-noise seed
(scenario key ``seed``) comes from the stream named ``"seed"``. Nothing else enters, so the
run is re-flown alone, anywhere, by ``rtsim fly nominal --mode batch --montecarlo SEED:INDEX``
(``parse_run_ref``, ``mc_scenario``; ``reflight_command`` writes it).
"""
from __future__ import annotations

import shlex
import zlib
from typing import Any, Sequence

import numpy as np

from flight_sw.options import OptionError, applies
from rt_sim.scenario import SCHEMA, Scenario
from rt_sim.studies.dispersions import Dispersion, DispersionSet, check_campaign, typed_value

NOISE_SEED_STREAM = "seed"
TRUNC_MAX_TRIES = 10_000


def _seed_sequence(seed: int, index: int, name: str) -> np.random.SeedSequence:
    return np.random.SeedSequence([int(seed), int(index)],
                                  spawn_key=(zlib.crc32(name.encode("utf-8")),))


def stream(seed: int, index: int, name: str) -> np.random.Generator:
    """The generator of one key in run (seed, index)."""
    return np.random.default_rng(_seed_sequence(seed, index, name))


def noise_seed(seed: int, index: int) -> int:
    """The scenario ``seed`` (sensor noise) of run (seed, index)."""
    ss = _seed_sequence(seed, index, NOISE_SEED_STREAM)
    return int(ss.generate_state(1, dtype=np.uint32)[0])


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
    drawn = {d.key: typed_value(d.key, _draw_one(d, stream(seed, index, d.key)))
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
    draws on top (what no run would fly as asked is refused: check_campaign)."""
    scn = check_campaign(dset, base, list(sets or []), steering)
    over = draw(dset, seed, index)
    over["name"] = run_name(scn.name, seed, index)
    # the noise seed only where there is noise (a seed without it would be refused: it has
    # no effect)
    if not applies(SCHEMA, {**scn.values, **over}, "seed"):
        del over["seed"]
    out = scn.with_overrides(over)
    return Scenario(out["name"], out.values, out.source, out.explicit)


# --------------------------------------------------------------------------- run references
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
