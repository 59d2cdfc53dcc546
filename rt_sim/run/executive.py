"""The executive: the frame loop plant -> sensor frame -> flight software -> command -> plant.

One loop serves every mode; what differs is behind two small interfaces:

* a **flight-software port**: ``InProcessPort`` calls ``FlightSoftware.step`` directly;
  ``rt_sim.run.linked.LinkPort`` publishes the frame over zenoh and waits for the answer,
* a **clock**: ``NoClock`` (batch, lockstep: as fast as the port allows); ``rt_sim.run.linked``'s
  wall clock paces frames to absolute monotonic deadlines.

Each frame k:

  1. the sensor model turns the kernel's outputs at t_k into sensor frame k,
  2. (realtime) the clock waits for t_k, then the port delivers the frame,
  3. the port returns NozzleCommand k, or None when it missed its deadline: the last command
     is held (counted as late),
  4. the plant integrates t_k -> t_{k+1}: command k-1 until t_k + 5 ms, command k after.

The command's effect time is fixed by the frame schedule, never by when it arrived, so a run
without late commands is the same trajectory in every mode. Batch flights (``fly_batch``) run
the same steps with the same kernels fused into one numba loop (rt_sim/run/fused.py); a test holds
it bit-identical to this loop with an ``InProcessPort``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from flight_sw.config import FswConfig
from flight_sw.core import FlightSoftware
from links.messages import (FRAME_PERIOD_NS, N_SENSOR_VECTOR, SV_AID_MASS, SV_AID_THRUST,
                            NozzleCommand, SensorFrame, unflatten_sensor)
from rt_sim.plant import kernel as plant
from rt_sim.plant.model import TruthModel, build_truth_model
from rt_sim.run.outcome import flight_outcome
from rt_sim.scenario import Scenario
from rt_sim.plant.sensors import make_sensor_model
from rt_sim.run.summary import flight_summary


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
    summary: dict = field(default_factory=dict)
    predictive_updates: list = field(default_factory=list)
    timing: dict[str, np.ndarray] = field(default_factory=dict)   # per-frame link/clock data
    sensors: np.ndarray | None = None      # (frames, N_SENSOR_VECTOR): the frames sent
    viewer: object = None                  # a live viewer still running (linked modes)


class InProcessPort:
    """The flight software in this process: batch campaigns."""

    def __init__(self, cfg: FswConfig):
        self.fsw = FlightSoftware(cfg)
        self.rows: list[dict] = []

    def exchange(self, frame: SensorFrame, k: int) -> NozzleCommand | None:
        cmd = self.fsw.step(frame.imu, frame.nav, frame.seq)
        self.rows.append(dict(self.fsw.tlm))
        return cmd

    def telemetry_rows(self, n: int) -> list[dict]:
        """One telemetry dict per frame 0..n-1."""
        return self.rows[:n]

    def predictive_updates(self) -> list:
        return list(getattr(self.fsw.steering, "updates", []))


class AbortFlight(Exception):
    """Raised by a port to end the flight (fault policy ``abort``)."""


class NoClock:
    """As fast as the port allows."""

    def start(self) -> None:
        pass

    def wait_frame(self, k: int) -> int:
        return 0


def rows_to_columns(rows: list[dict]) -> dict[str, np.ndarray]:
    """Per-frame telemetry dicts -> one array per name (NaN where a frame lacks it)."""
    names = sorted({k for row in rows for k in row})
    return {k: np.array([row.get(k, math.nan) for row in rows]) for k in names}


@dataclass
class LoopResult:
    truth: np.ndarray
    cmds: np.ndarray
    tlm: dict
    late: np.ndarray
    lateness_ns: np.ndarray
    compute_ns: np.ndarray
    frames_flown: int
    interrupted: bool = False
    fault: dict | None = None
    sensors: np.ndarray | None = None


def frames_to_fly(scn: Scenario, model: TruthModel) -> int:
    n = model.frames_to_burnout(scn["run.extra_s"])
    if scn["run.stop_s"] > 0.0:
        n = min(n, int(round(scn["run.stop_s"] / 0.01)))
    return n


@dataclass
class LoopStart:
    """What every frame loop starts from: the plant on the pad, the sensor model, and the
    per-frame outputs to fill."""

    sensors: object
    x: np.ndarray               # plant state at t_0
    truth_prev: np.ndarray      # truth at t_0 (aiding reads the previous frame's truth)
    ideal: np.ndarray           # ideal sensor outputs at t_0
    cmd_prev: np.ndarray
    truth: np.ndarray           # (n, N_TRUTH)
    cmds: np.ndarray            # (n, 2)
    sent: np.ndarray            # (n, N_SENSOR_VECTOR)

    @classmethod
    def of(cls, scn: Scenario, model: TruthModel, n: int) -> "LoopStart":
        x = model.initial_state()
        return cls(make_sensor_model(scn["sensors.noise"], scn["seed"], n), x,
                   model.truth_at(x, 0.0), plant.sensor_outputs(x), np.zeros(2),
                   np.empty((n, plant.N_TRUTH)), np.empty((n, 2)),
                   np.empty((n, N_SENSOR_VECTOR)))


def warm_up_kernels(scn: Scenario, model: TruthModel) -> None:
    """Call every plant-side kernel of the frame loop once, so numba compiles (or loads) them
    now, before any handshake or clock: the sensor model, the plant frame, truth at t."""
    st = LoopStart.of(scn, model, 2)
    vec = st.sensors.vector(0, st.ideal, st.sent[0])
    unflatten_sensor(0, 0, vec)
    model.frame(st.x.copy(), 0, st.cmd_prev, np.zeros(2))


def run_frames(scn: Scenario, model: TruthModel, port, clock, on_frame=None) -> LoopResult:
    """The frame loop. ``on_frame(k, t_s, truth_row, cmd, stats)`` (optional) sees every
    frame, e.g. a recorder; ``stats`` holds the frame's ``lateness_us``, ``compute_us``, the
    cumulative ``late`` count and, from a port that has them (``port.frame_stats(stats)``),
    ``round_trip_us`` and the cumulative ``dropped`` count (one dict, reused)."""
    n = frames_to_fly(scn, model)
    st = LoopStart.of(scn, model, n)
    sensors, x, truth_prev, sens, cmd_prev = st.sensors, st.x, st.truth_prev, st.ideal, st.cmd_prev
    truth, cmds, sent = st.truth, st.cmds, st.sent
    aided = scn["fsw.true_thrust_mass"]
    late = np.zeros(n, dtype=bool)
    lateness = np.zeros(n, dtype=np.int64)
    compute = np.zeros(n, dtype=np.int64)
    k = 0
    interrupted = False
    fault = None
    stats: dict[str, float] = {}
    late_total = 0
    port_stats = getattr(port, "frame_stats", None)
    clock.start()
    try:
        for k in range(n):
            c0 = time.perf_counter_ns()
            vec = sensors.vector(k, sens, sent[k])
            if aided:                       # truth thrust and mass (Sec. 7.6), else NaN
                vec[SV_AID_THRUST] = truth_prev[plant.T_FVAC]
                vec[SV_AID_MASS] = truth_prev[plant.T_MASS]
            frame = unflatten_sensor(k, k * FRAME_PERIOD_NS, vec)
            c1 = time.perf_counter_ns()
            lateness[k] = clock.wait_frame(k)
            cmd = port.exchange(frame, k)
            c2 = time.perf_counter_ns()
            if cmd is None:
                late[k] = True
                cmd_new = cmd_prev          # hold the last command
            else:
                cmd_new = np.array([cmd.pitch_rad, cmd.yaw_rad])
            x, sens, truth_prev = model.frame(x, k, cmd_prev, cmd_new)
            truth[k] = truth_prev
            cmds[k] = cmd_new
            cmd_prev = cmd_new
            compute[k] = (c1 - c0) + (time.perf_counter_ns() - c2)
            if on_frame is not None:
                late_total += late[k]
                stats["lateness_us"] = lateness[k] * 1e-3
                stats["compute_us"] = compute[k] * 1e-3
                stats["late"] = late_total
                if port_stats is not None:
                    port_stats(stats)
                on_frame(k, (k + 1) * 0.01, truth_prev, cmd_new, stats)
        k = n
    except KeyboardInterrupt:
        interrupted = True
    except AbortFlight as exc:
        fault = {"reason": str(exc), "frame": k, "t_s": k * 0.01, "policy": "abort"}
    flown = k
    return LoopResult(truth[:flown], cmds[:flown], rows_to_columns(port.telemetry_rows(flown)), late[:flown],
                      lateness[:flown], compute[:flown], flown, interrupted, fault, sent[:flown])


def fly_batch(scn: Scenario) -> FlightRecord:
    """Plant and flight software in one process, no link, no clock: the fused loop."""
    from rt_sim.run.fused import fly_fused
    wall0 = time.perf_counter()
    model = build_truth_model(scn)
    fsw = FlightSoftware(FswConfig.from_options(scn.values))
    res = fly_fused(scn, model, fsw, frames_to_fly(scn, model))
    wall = time.perf_counter() - wall0
    return finish_record(scn, model, res, list(getattr(fsw.steering, "updates", [])), wall,
                         mode="batch")


def fly_batch_stepwise(scn: Scenario) -> FlightRecord:
    """``fly_batch`` through ``run_frames`` and an ``InProcessPort``: a frame at a time, the
    flight software called as the flight-software process calls it (the fused loop's check)."""
    wall0 = time.perf_counter()
    model = build_truth_model(scn)
    port = InProcessPort(FswConfig.from_options(scn.values))
    res = run_frames(scn, model, port, NoClock())
    wall = time.perf_counter() - wall0
    return finish_record(scn, model, res, port.predictive_updates(), wall, mode="batch")


def finish_record(scn, model, res: LoopResult, updates, wall_s, mode) -> FlightRecord:
    n = res.frames_flown
    truth_t = (np.arange(n) + 1) * 0.01
    fsw_t = np.arange(n) * 0.01
    tlm = res.tlm
    t_bo = model.t_burnout_s
    t_tailoff = float(model.thrust_tab[-2, 0])
    summ = {"scenario": scn.name, "steering": scn["fsw.steering"], "mode": mode}
    if n and truth_t[-1] >= t_bo - 1e-9:
        nan = np.full(n, math.nan)
        summ.update(flight_summary(truth_t, res.truth, fsw_t, tlm.get("thrust_est_lbf", nan),
                                   tlm.get("mass_est_slug", nan), t_bo, t_tailoff,
                                   scn["fsw.q_desired_psf"]))
    summ["wall_s"] = wall_s
    summ["realtime_factor"] = (n * 0.01) / wall_s if wall_s > 0 else math.inf
    summ["frames"] = n
    summ["late_commands"] = int(res.late.sum())
    if res.interrupted:
        summ["interrupted"] = True
    if res.fault is not None:
        summ["aborted"] = True
        summ["fault"] = res.fault
    if n * 0.01 < t_bo - 1e-9:
        summ["t_reached_s"] = n * 0.01
    bad = ~np.isfinite(res.truth).all(axis=1)
    if bad.any() and res.fault is None:
        k_bad = int(np.argmax(bad))
        summ["fault"] = {"reason": "plant state not finite", "frame": k_bad,
                         "t_s": (k_bad + 1) * 0.01, "policy": "none"}
    set_outcome(summ, None)
    timing = {"late": res.late, "lateness_ns": res.lateness_ns, "compute_ns": res.compute_ns}
    return FlightRecord(scn, model, truth_t, res.truth, fsw_t, tlm, res.cmds, summ, updates,
                        timing, res.sensors)


def set_outcome(summ: dict, max_late_commands: int | None) -> str:
    """``summ["outcome"]`` from the summary's own fields (rt_sim/run/outcome.py); returns it."""
    out = flight_outcome(interrupted=bool(summ.get("interrupted")),
                         aborted=bool(summ.get("aborted")), fault="fault" in summ,
                         late_commands=int(summ.get("late_commands", 0)),
                         max_late_commands=max_late_commands)
    summ["outcome"] = out.value
    return out.value


def compile_kernels() -> float:
    """Compile (or load) every numba kernel any flight uses, into the cache; returns seconds.

    ``make setup`` runs it (``rtsim compile``), so the first ``make run`` starts flying within
    seconds: the plant's frame-loop kernels, the flight software's under each steering law
    (its own warm-up), and the fused batch loop (a short noisy flight past the first
    predictive update)."""
    from rt_sim.scenario import load_scenario
    t0 = time.perf_counter()
    scn = load_scenario("nominal", ["sensors.noise=realistic", "run.stop_s=12.5"])
    warm_up_kernels(scn, build_truth_model(scn))
    for steering in ("predictive", "logarithmic", "exponential"):
        FlightSoftware(FswConfig.from_options({"fsw.steering": steering})).warm_up()
    fly_batch(scn)
    return time.perf_counter() - t0
