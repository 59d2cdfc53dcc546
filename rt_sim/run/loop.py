"""THE frame loop: plant -> sensor frame -> flight software -> command -> plant.

One loop serves every mode; what differs is behind three small interfaces:

* a **source** of sensor frames: ``TruthSource`` (the truth plant and its sensor model:
  rt_sim/plant/) or ``ReplaySource`` (a golden's recorded sensor frames, open loop);
* a **port** to the flight software (rt_sim/run/ports.py): in this process, or behind the
  zenoh link;
* a **clock** (rt_sim/run/clock.py): none, or absolute 10 ms wall-clock deadlines.

Each frame k:

  1. the source gives sensor frame k (the sensor model on the plant's outputs at t_k),
  2. (realtime) the clock waits for t_k, then the port delivers the frame,
  3. the port returns NozzleCommand k, or None when it missed its deadline: the last command
     is held (counted as late),
  4. the source advances t_k -> t_{k+1}: command k-1 until t_k + 5 ms, command k after;
  5. a frame that ends with the vehicle below ground (``plant.below_ground``) is the last.

The command's effect time is fixed by the frame schedule, never by when it arrived, so a run
without late commands is the same trajectory in every mode. Batch flights run the same steps
with the same kernels fused into one numba loop (rt_sim/run/fused.py), its fast path; a test
holds the two bit-identical.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from links.realtime import is_interrupt
from links.messages import (FRAME_PERIOD_NS, FRAME_S, N_SENSOR_VECTOR, SV_AID_MASS,
                            SV_AID_THRUST, frame_time_s, unflatten_sensor)
from rt_sim.plant import kernel as plant
from rt_sim.plant.model import TruthModel
from rt_sim.plant.sensors import make_sensor_model
from rt_sim.run.summary import Fault
from rt_sim.scenario import Scenario


class AbortFlight(Exception):
    """Raised by a port to end the flight (fault policy ``abort``)."""


@runtime_checkable
class Source(Protocol):
    """Where the loop's sensor frames come from (``TruthSource``, ``ReplaySource``)."""

    n: int                       # frames it can give
    sent: np.ndarray             # (n, N_SENSOR_VECTOR): the frames given, by frame

    def sense(self, k: int) -> np.ndarray:
        """Sensor frame k as a vector (links.messages.SENSOR_FIELDS order)."""

    def advance(self, k: int, cmd_prev: np.ndarray, cmd_new: np.ndarray) -> np.ndarray:
        """t_k -> t_{k+1} under command k-1 then k: the truth row at t_{k+1} (NaN: none)."""


@runtime_checkable
class Port(Protocol):
    """The flight software as the loop sees it (rt_sim/run/ports.py)."""

    def exchange(self, frame, k: int):
        """Sensor frame k in, NozzleCommand k out (None: it missed its deadline)."""

    def frame_stats(self, stats: dict) -> None:
        """The port's per-frame numbers into the loop's ``stats`` (none: leave it as is)."""

    def telemetry_rows(self, n: int) -> list[dict]:
        """The flight software's telemetry of frames 0..n-1, one dict a frame."""


@runtime_checkable
class Clock(Protocol):
    """The loop's pacing (rt_sim/run/clock.py)."""

    def start(self) -> None:
        """The flight starts now."""

    def wait_frame(self, k: int) -> int:
        """Wait for frame k's deadline; its lateness, ns."""

    def deadline_ns(self, k: int) -> int:
        """Frame k's deadline on the monotonic clock, ns."""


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
    fault: Fault | None = None
    sensors: np.ndarray | None = None
    wall_s: float = math.nan        # the frames' wall time: no set-up, compile or prelaunch


def hit_ground(res: LoopResult) -> bool:
    """Did the flight end because the vehicle hit the ground (its last frame ended below)?"""
    return res.frames_flown > 0 and bool(plant.below_ground(res.truth[res.frames_flown - 1]))


def frames_to_fly(scn: Scenario, model: TruthModel) -> int:
    n = model.frames_to_burnout(scn["run.extra_s"])
    if scn["run.stop_s"] > 0.0:
        n = min(n, int(round(scn["run.stop_s"] / FRAME_S)))
    return n


def rows_to_columns(rows: list[dict]) -> dict[str, np.ndarray]:
    """Per-frame telemetry dicts -> one array per name (NaN where a frame lacks it)."""
    names = sorted({k for row in rows for k in row})
    return {k: np.array([row.get(k, math.nan) for row in rows]) for k in names}


@dataclass
class LoopStart:
    """What every frame loop over the truth plant starts from: the plant on the pad, the
    sensor model, and the per-frame outputs to fill."""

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


class TruthSource:
    """The truth plant as the loop sees it: sensor frame k out; commands in, truth row out."""

    def __init__(self, scn: Scenario, model: TruthModel, n: int):
        self.n = n
        self.model = model
        self.st = LoopStart.of(scn, model, n)
        self.aided = bool(scn["fsw.true_thrust_mass"])

    def sense(self, k: int) -> np.ndarray:
        st = self.st
        vec = st.sensors.vector(k, st.ideal, st.sent[k])
        if self.aided:                  # truth thrust and mass (Sec. 7.6), else NaN
            vec[SV_AID_THRUST] = st.truth_prev[plant.T_FVAC]
            vec[SV_AID_MASS] = st.truth_prev[plant.T_MASS]
        return vec

    def advance(self, k: int, cmd_prev: np.ndarray, cmd_new: np.ndarray) -> np.ndarray:
        st = self.st
        st.x, st.ideal, st.truth_prev = self.model.frame(st.x, k, cmd_prev, cmd_new)
        return st.truth_prev

    @property
    def sent(self) -> np.ndarray:
        return self.st.sent


class ReplaySource:
    """Recorded sensor frames, open loop: the commands change nothing, and there is no truth
    (its rows are NaN). What ``rtsim replay`` feeds a flight software."""

    def __init__(self, sensors: np.ndarray):
        self.sent = np.ascontiguousarray(sensors, dtype=np.float64)
        self.n = len(self.sent)
        self._nan = np.full(plant.N_TRUTH, math.nan)

    def sense(self, k: int) -> np.ndarray:
        return self.sent[k]

    def advance(self, k: int, cmd_prev: np.ndarray, cmd_new: np.ndarray) -> np.ndarray:
        return self._nan


def warm_up_kernels(scn: Scenario, model: TruthModel) -> None:
    """Call every plant-side kernel of the frame loop once, so numba compiles (or loads) them
    now, before any handshake or clock: the sensor model, the plant frame, truth at t."""
    src = TruthSource(scn, model, 2)          # a throwaway: its own state is stepped
    unflatten_sensor(0, 0, src.sense(0))
    src.advance(0, src.st.cmd_prev, np.zeros(2))


FrameSink = Callable[[int, float, np.ndarray, np.ndarray, dict], None]


def run_frames(source: Source, port: Port, clock: Clock,
               on_frame: FrameSink | None = None) -> LoopResult:
    """The frame loop over ``source.n`` frames. ``on_frame(k, t_s, truth_row, cmd, stats)``
    (optional) sees every frame, e.g. a recorder; ``stats`` holds the frame's
    ``lateness_us``, ``compute_us``, the cumulative ``late`` count and what the port adds
    (``port.frame_stats(stats)``: the link's ``round_trip_us`` and cumulative ``dropped``
    count) (one dict, reused)."""
    n = source.n
    truth = np.empty((n, plant.N_TRUTH))
    cmds = np.empty((n, 2))
    cmd_prev = np.zeros(2)
    late = np.zeros(n, dtype=bool)
    lateness = np.zeros(n, dtype=np.int64)
    compute = np.zeros(n, dtype=np.int64)
    k = 0
    interrupted = False
    fault = None
    stats: dict[str, float] = {}
    late_total = 0
    clock.start()
    wall0 = time.perf_counter()
    try:
        for k in range(n):
            c0 = time.perf_counter_ns()
            frame = unflatten_sensor(k, k * FRAME_PERIOD_NS, source.sense(k))
            c1 = time.perf_counter_ns()
            lateness[k] = clock.wait_frame(k)
            cmd = port.exchange(frame, k)
            c2 = time.perf_counter_ns()
            if cmd is None:
                late[k] = True
                cmd_new = cmd_prev          # hold the last command
            else:
                cmd_new = np.array([cmd.pitch_rad, cmd.yaw_rad])
            truth_row = source.advance(k, cmd_prev, cmd_new)
            truth[k] = truth_row
            cmds[k] = cmd_new
            cmd_prev = cmd_new
            compute[k] = (c1 - c0) + (time.perf_counter_ns() - c2)
            if on_frame is not None:
                late_total += late[k]
                stats["lateness_us"] = lateness[k] * 1e-3
                stats["compute_us"] = compute[k] * 1e-3
                stats["late"] = late_total
                port.frame_stats(stats)
                on_frame(k, (k + 1) * FRAME_S, truth_row, cmd_new, stats)
            if plant.below_ground(truth_row):
                k += 1                      # ground impact: this frame was the flight's last
                break
        else:
            k = n
    except AbortFlight as exc:
        fault = Fault(str(exc), k, frame_time_s(k), "abort")
    except BaseException as exc:        # Ctrl-C, also from inside a numba kernel
        if not is_interrupt(exc):
            raise
        interrupted = True
    wall_s = time.perf_counter() - wall0
    flown = k
    return LoopResult(truth[:flown], cmds[:flown], rows_to_columns(port.telemetry_rows(flown)),
                      late[:flown], lateness[:flown], compute[:flown], flown, interrupted,
                      fault, source.sent[:flown], wall_s)
