"""A whole flight and what it produced: ``FlightRecord``, and the batch ways to fly one.

``fly_batch`` flies the frame loop's fast path (rt_sim/run/fused.py); ``fly_batch_stepwise``
the same flight a frame at a time through rt_sim/run/loop.py with the flight software in this
process, as its own process runs it (the fused loop's check); linked flights are
rt_sim/run/linked.py. ``finish_record`` turns a loop's result into the record and its summary
(a ``FlightSummary``, rt_sim/run/summary.py) with the flight's outcome
(rt_sim/outcome.py).
"""
from __future__ import annotations

import math
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from flight_sw.config import FswConfig
from flight_sw.core import FlightSoftware, compile_cycle_kernels
from links.messages import FRAME_S, frame_time_s
from rt_sim.plant import kernel as plant
from rt_sim.plant.model import TruthModel, build_truth_model
from rt_sim.run.clock import NoClock
from rt_sim.run.fused import fly_fused, fused_args, fused_kernel
from rt_sim.run.loop import (LoopResult, TruthSource, frames_to_fly, hit_ground, run_frames,
                             warm_up_kernels)
from rt_sim.run.memory import keep_freed_memory
from rt_sim.run.mission_load import mission_for
from rt_sim.run.ports import InProcessPort
from rt_sim.run.metrics import add_burnout_numbers, add_sounding_factor, overload_time
from rt_sim.run.summary import Fault, FlightSummary
from rt_sim.scenario import Scenario, load_scenario


@dataclass
class FlightRecord:
    """Everything a flight produced, by frame."""

    scenario: Scenario
    model: TruthModel
    truth_t_s: np.ndarray                  # stamp of each truth row (t_{k+1})
    truth: np.ndarray                      # (frames, N_TRUTH)
    fsw_t_s: np.ndarray                    # stamp of each sensor frame (t_k)
    fsw: dict[str, np.ndarray]             # flight-software telemetry by name
    nozzle_cmd: np.ndarray                 # (frames, 2) commands as applied
    summary: FlightSummary                 # rt_sim/run/summary.py
    predictive_updates: list = field(default_factory=list)
    timing: dict[str, np.ndarray] = field(default_factory=dict)   # per-frame link/clock data
    sensors: np.ndarray | None = None      # (frames, N_SENSOR_VECTOR): the frames sent
    viewer: object = None                  # a live viewer still running (linked modes)


def fly_batch(scn: Scenario, mission_file: str | None = None) -> FlightRecord:
    """Plant and flight software in one process, no link, no clock: the fused loop;
    ``mission_file`` is a user's data load (else the scenario's mission.load)."""
    return fly_batch_with_fsw(scn, mission_file)[0]


def fly_batch_with_fsw(scn: Scenario, mission_file: str | None = None
                       ) -> tuple[FlightRecord, FlightSoftware]:
    """``fly_batch``, and the flight software it flew, its state as the flight left it (for
    studies of what the estimators concluded: flight_sw/state.py's slots)."""
    keep_freed_memory()               # once per process: a campaign's flights reuse pages
    model = build_truth_model(scn)
    fsw = FlightSoftware(FswConfig.from_options(scn.values), mission_for(scn, model,
                                                                         mission_file))
    res = fly_fused(scn, model, fsw, frames_to_fly(scn, model))
    return finish_record(scn, model, res, list(fsw.predictive_updates()), mode="batch"), fsw


def fly_batch_stepwise(scn: Scenario) -> FlightRecord:
    """``fly_batch`` through ``run_frames`` and an ``InProcessPort``: a frame at a time, the
    flight software called as the flight-software process calls it (the fused loop's check)."""
    model = build_truth_model(scn)
    port = InProcessPort(FswConfig.from_options(scn.values), mission_for(scn, model))
    res = run_frames(TruthSource(scn, model, frames_to_fly(scn, model)), port, NoClock())
    return finish_record(scn, model, res, port.predictive_updates(), mode="batch")


def finish_record(scn, model, res: LoopResult, updates, mode) -> FlightRecord:
    n = res.frames_flown
    truth_t = (np.arange(n) + 1) * FRAME_S
    fsw_t = np.arange(n) * FRAME_S
    tlm = res.tlm
    t_bo = model.t_burnout_s
    t_tailoff = float(model.thrust_tab[-2, 0])
    summ = FlightSummary(scenario=scn.name, steering=scn["fsw.steering"], mode=mode)
    if n and truth_t[-1] >= t_bo - 1e-9:
        nan = np.full(n, math.nan)
        add_burnout_numbers(summ, truth_t, res.truth, fsw_t, tlm.get("thrust_est_lbf", nan),
                            tlm.get("mass_est_slug", nan), t_bo, t_tailoff,
                            scn["fsw.q_desired_psf"])
    add_sounding_factor(summ, fsw_t, tlm.get("sounding_factor"))
    summ.wall_s = res.wall_s
    summ.realtime_factor = (n * FRAME_S) / res.wall_s if res.wall_s > 0 else math.inf
    summ.frames = n
    summ.late_commands = int(res.late.sum())
    if res.interrupted:
        summ.interrupted = True
    if res.fault is not None:
        summ.aborted = True
        summ.fault = Fault.of(res.fault)
    if n * FRAME_S < t_bo - 1e-9:
        summ.t_reached_s = n * FRAME_S
    t_over = overload_time(truth_t, res.truth, t_bo)
    if t_over is not None:
        summ.t_overload_s = t_over
    if hit_ground(res):
        summ.t_impact_s = float(truth_t[n - 1])
        summ.downrange_impact_ft = float(res.truth[n - 1, plant.T_DOWNRANGE])
    bad = ~np.isfinite(res.truth).all(axis=1)
    if bad.any() and res.fault is None:
        k_bad = int(np.argmax(bad))
        summ.fault = Fault("plant state not finite", k_bad, frame_time_s(k_bad + 1), "none")
    summ.decide_outcome(None)
    timing = {"late": res.late, "lateness_ns": res.lateness_ns, "compute_ns": res.compute_ns}
    return FlightRecord(scn, model, truth_t, res.truth, fsw_t, tlm, res.cmds, summ, updates,
                        timing, res.sensors)


def _warm_flight_software(parts: tuple[str, ...] = ()) -> None:
    """The flight software's cycle kernels ``parts`` (core.compile_cycle_kernels), then its
    prelaunch computations and its own warm-up under each steering law."""
    compile_cycle_kernels(parts)
    for steering in ("predictive", "logarithmic", "exponential"):
        FlightSoftware(FswConfig.from_options({"fsw.steering": steering})).warm_up()


def _compile_fused(scn: Scenario) -> None:
    """The fused loop's kernel for ``scn``'s argument types, without flying (no prelaunch)."""
    model = build_truth_model(scn)
    fused_kernel(fused_args(scn, model, FlightSoftware.placeholder_kernel_state(), 2))


def compile_kernels() -> float:
    """Compile (or load) every numba kernel any flight uses, into the cache; returns seconds.

    ``make setup`` runs it (``rtsim compile``), so the first ``make run`` starts flying within
    seconds: the plant's frame-loop kernels, the flight software's (its cycle's kernels, its
    prelaunch computations and its own warm-up under each steering law), and the fused batch
    loop, then a short noisy flight past the first predictive update that loads them all.
    With a second core a second process takes a share, so that neither compiles what the
    other does: that one the control and steering cycles, then the prelaunch and the warm-ups
    (which load the rest); this one the plant's kernels (cold: ~10 s), the estimate cycle and
    the fused loop (which links the plant's and the 100 Hz cycle's kernels; the steering cycle
    it calls by address). numba writes each cache file whole (a temporary file, then a
    rename), so the two cannot corrupt the cache: at worst a kernel is compiled twice, or a
    signature one of them added is dropped and compiled again at its first use, before that
    flight's clock starts."""
    t0 = time.perf_counter()
    scn = load_scenario("nominal", ["sensors.noise=realistic", "run.stop_s=12.5"])
    if (os.cpu_count() or 1) > 1:
        with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
            fsw = pool.submit(_warm_flight_software, ("control", "steering"))
            warm_up_kernels(scn, build_truth_model(scn))
            compile_cycle_kernels(("estimate",))
            _compile_fused(scn)
            fsw.result()
    else:
        warm_up_kernels(scn, build_truth_model(scn))
        _warm_flight_software(("estimate", "control", "steering"))
    fly_batch(scn)
    return time.perf_counter() - t0
