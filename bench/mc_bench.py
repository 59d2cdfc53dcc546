"""Monte Carlo throughput (issue 7): dispersed batch flights per second on this machine's two
cores, on the embedded two-worker loopback Dask cluster, beside a single-process serial loop
over the same kind of flights measured in the same run. Target: 1,000 dispersed flights in
under 60 s.

RTSIM_MC_BENCH_RUNS (default 1000) sets the cluster campaign's size; the time for 1,000 is
measured when it is 1,000 or more, else extrapolated from the measured rate (stated in the
entry's name). Workers are warmed (numba kernels loaded) before timing.
"""
from __future__ import annotations

import os
import time

TARGET_RUNS = 1000
TARGET_S = 60.0
SERIAL_RUNS = 20
SEED = 2026


def run(results: list) -> None:
    from rt_sim.studies import montecarlo as mc
    from rt_sim.studies.dispersions import load_dispersions
    from rt_sim.studies.distributed import INPROCESS, Engine

    runs = int(os.environ.get("RTSIM_MC_BENCH_RUNS", "1000"))
    dset = load_dispersions()

    # baseline: the same dispersed flights, one process, a plain loop (warmed)
    with Engine(INPROCESS, progress=False):
        t0 = time.perf_counter()
        for i in range(SERIAL_RUNS):
            mc.run_one("nominal", "predictive", SEED, i, dset)
        serial_s = time.perf_counter() - t0
    serial_rate = SERIAL_RUNS / serial_s

    with Engine(None, n_workers=2, progress=False) as engine:      # warmed on start
        res = mc.run_campaign(runs, SEED, "predictive", "nominal", dset, engine)
    rate = runs / res.wall_s
    results.append({"name": "montecarlo_flights_per_s_2_workers", "value": rate,
                    "unit": "flights/s",
                    "baseline": {"name": "serial_single_process_loop", "value": serial_rate,
                                 "unit": "flights/s"}})
    measured = runs >= TARGET_RUNS
    t_1000 = res.wall_s * TARGET_RUNS / runs
    results.append({"name": "montecarlo_time_for_1000_flights_s"
                            + ("" if measured else f"_extrapolated_from_{runs}"),
                    "value": t_1000, "unit": "s",
                    "baseline": {"name": "target", "value": TARGET_S, "unit": "s"}})
    results.append({"name": "montecarlo_speedup_vs_serial", "value": rate / serial_rate,
                    "unit": "x",
                    "baseline": {"name": "ideal_on_2_cores", "value": 2.0, "unit": "x"}})
