"""What a Monte Carlo campaign returns: one ``RunRecord`` a run (its draws, its summary
without timings, or why it raised) and the campaign's ``MonteCarloResult``
(rt_sim.studies.montecarlo ``run_campaign``)."""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from rt_sim.studies.dispersions import DispersionSet

# summary entries that measure the machine, not the flight: never compared, never tabulated
TIMING_KEYS = ("wall_s", "realtime_factor")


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
