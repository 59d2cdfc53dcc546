"""The executive: runs frames of plant -> sensor frame -> flight software -> command -> plant.

This module holds the frame loop shared by every mode and the batch mode (flight software
in-process, as fast as the machine allows). Each frame k:

  1. the sensor model turns the kernel's outputs at t_k into SensorFrame k,
  2. the flight software answers with NozzleCommand k,
  3. the plant integrates t_k -> t_{k+1}, command k-1 until t_k + 5 ms, command k after.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from flight_sw.config import FswConfig
from flight_sw.core import FlightSoftware
from links.messages import FRAME_PERIOD_NS, SensorFrame
from rt_sim import plant
from rt_sim.model import TruthModel, build_truth_model
from rt_sim.scenario import Scenario
from rt_sim.sensors import make_sensor_model
from rt_sim.summary import flight_summary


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


def aiding_for(scn: Scenario, truth_prev: np.ndarray) -> tuple[float, float]:
    if scn["fsw.true_thrust_mass"]:
        return float(truth_prev[plant.T_FVAC]), float(truth_prev[plant.T_MASS])
    return math.nan, math.nan


def with_aiding(frame: SensorFrame, aid: tuple[float, float]) -> SensorFrame:
    if math.isnan(aid[0]):
        return frame
    from dataclasses import replace
    return replace(frame, imu=replace(frame.imu, aid_thrust_lbf=aid[0], aid_mass_slug=aid[1]))


def fly_batch(scn: Scenario) -> FlightRecord:
    """Plant and flight software in one process, no link, no clock."""
    wall0 = time.perf_counter()
    model = build_truth_model(scn)
    sensors = make_sensor_model(scn["sensors.noise"], scn["seed"])
    fsw = FlightSoftware(FswConfig.from_options(scn.values))
    n = model.frames_to_burnout(scn["run.extra_s"])
    x = model.initial_state()
    truth_prev = model.truth_at(x, 0.0)
    sens = plant.sensor_outputs(x)
    cmd_prev = np.zeros(2)
    truth = np.empty((n, plant.N_TRUTH))
    cmds = np.empty((n, 2))
    tlm_rows: list[dict] = []
    for k in range(n):
        frame = sensors.frame(k, k * FRAME_PERIOD_NS, sens)
        frame = with_aiding(frame, aiding_for(scn, truth_prev))
        cmd = fsw.step(frame.imu, frame.nav, k)
        cmd_new = np.array([cmd.pitch_rad, cmd.yaw_rad])
        x, sens, truth_prev = model.frame(x, k, cmd_prev, cmd_new)
        truth[k] = truth_prev
        cmds[k] = cmd_new
        cmd_prev = cmd_new
        tlm_rows.append(dict(fsw.tlm))
    wall = time.perf_counter() - wall0
    return finish_record(scn, model, truth, tlm_rows, cmds, fsw, wall, mode="batch")


def finish_record(scn, model, truth, tlm_rows, cmds, fsw, wall_s, mode) -> FlightRecord:
    n = truth.shape[0]
    truth_t = (np.arange(n) + 1) * 0.01
    fsw_t = np.arange(n) * 0.01
    names = sorted({k for row in tlm_rows for k in row})
    tlm = {k: np.array([row.get(k, math.nan) for row in tlm_rows]) for k in names}
    t_bo = model.t_burnout_s
    t_tailoff = float(model.thrust_tab[-2, 0])
    summ = {"scenario": scn.name, "steering": scn["fsw.steering"], "mode": mode}
    summ.update(flight_summary(truth_t, truth, fsw_t, tlm["thrust_est_lbf"],
                               tlm["mass_est_slug"], t_bo, t_tailoff, scn["fsw.q_desired_psf"]))
    summ["wall_s"] = wall_s
    summ["realtime_factor"] = (n * 0.01) / wall_s if wall_s > 0 else math.inf
    summ["frames"] = n
    ups = list(getattr(fsw.steering, "updates", []))
    return FlightRecord(scn, model, truth_t, truth, fsw_t, tlm, cmds, summ, ups)
