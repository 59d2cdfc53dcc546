"""Plant and flight-software benchmarks (issues 2 and 3), each beside a baseline of the same run.

Machines here swing about 3x from hour to hour, so every number is paired with something
measured in the same process moments apart (or with its stated target).
"""
from __future__ import annotations

import statistics
import time

import numpy as np
from numba import njit

from flight_sw import vehicle_model as vm
from flight_sw.core import FlightSoftware
from flight_sw.predictor import RK4, predictive_update
from flight_sw.wind_dol import NO_WIND
from links.jit import KERNEL
from rt_sim.plant import kernel as plant
from links.messages import FRAME_S, N_SENSOR_VECTOR, STEERING_DIVIDER, unflatten_sensor
from rt_sim.run.flight import fly_batch, fly_batch_stepwise
from rt_sim.plant.model import build_truth_model
from rt_sim.scenario import load_scenario
from rt_sim.plant.sensors import make_sensor_model


# Best of 20 for what takes milliseconds: on a shared host the speed swings by up to 2x from
# one second to the next, and a best of 3 or 5 caught slow phases (the batch flight at 1,062x
# in one make bench, 1,874x in the next, with min-of-60 runs at 2,018-2,084x between them).
REPEAT = 20


def _best(fn, repeat=REPEAT):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


@njit(**KERNEL)
def _trivial_frames(x, n, stages):
    """Baseline: the same RK4 bookkeeping (``stages`` = steps a frame x 4 stages, 24 states) on
    dx = -x."""
    k = np.empty(x.shape[0])
    for _ in range(n):
        for _s in range(stages):
            for i in range(x.shape[0]):
                k[i] = -x[i]
            for i in range(x.shape[0]):
                x[i] += 1e-6 * k[i]
    return x


def plant_benchmarks(results: list) -> None:
    scn = load_scenario("nominal")
    m = build_truth_model(scn)
    x0 = m.initial_state()
    n = m.frames_to_burnout()
    cmd = np.zeros(2)
    args = (m.params, m.thrust_tab, m.wind_tab, m.ca_tab, m.cn_tab, m.xcp_tab)
    stages = 4 * plant.frame_steps(m.params[plant.P_STEP_S])[0]   # RK4 at the default step
    plant.fly_fixed_nozzle(x0, n, cmd, *args)               # compile / load the cache
    _trivial_frames(x0.copy(), 10, stages)
    wall = _best(lambda: plant.fly_fixed_nozzle(x0, n, cmd, *args))
    base = _best(lambda: _trivial_frames(x0.copy(), n, stages))
    results.append({"name": "plant_frame_cost", "value": wall / n * 1e6, "unit": "us/frame",
                    "baseline": {"name": "trivial_rk4_frame_same_bookkeeping",
                                 "value": base / n * 1e6, "unit": "us/frame"}})
    results.append({"name": "fixed_nozzle_flight_realtime_factor", "value": n * FRAME_S / wall,
                    "unit": "x real time",
                    "baseline": {"name": "target", "value": 2000.0, "unit": "x real time"}})
    # the same frames through the Python-level call the executive makes
    x = x0.copy()
    t0 = time.perf_counter()
    for k in range(n):
        x, _s, _t = m.frame(x, k, cmd, cmd)
    py = time.perf_counter() - t0
    results.append({"name": "plant_frame_cost_python_call", "value": py / n * 1e6,
                    "unit": "us/frame",
                    "baseline": {"name": "plant_frame_cost_in_kernel_loop",
                                 "value": wall / n * 1e6, "unit": "us/frame"}})


def fsw_benchmarks(results: list) -> None:
    ref_state = (2700.0, np.radians(60.0), 30000.0, 560.0, 101020.0)
    args = (*ref_state, vm.NOMINAL_THRUST_TABLE, 1200.0, 0.1, RK4, 1.0, 1.0, 0.2, 0.0, NO_WIND,
            vm.ISP_S)
    predictive_update(*args)
    reps = 200
    t_upd = _best(lambda: [predictive_update(*args) for _ in range(reps)]) / reps
    results.append({"name": "predictive_update_cost", "value": t_upd * 1e6, "unit": "us",
                    "baseline": {"name": "target", "value": 200.0, "unit": "us"}})
    # ... through a sounding as the program's set flies one: 400 levels 250 ft apart with the
    # day's pressure, on the path of zero air-relative alpha (the wind and the pressure are
    # looked up at every stage of the forecast)
    alt = np.arange(0.0, 100_000.0, 250.0)
    sounding = np.ascontiguousarray(np.column_stack(
        (alt, -0.5e-3 * alt, 0.2e-3 * alt, 2116.2 * np.exp(-alt / 27_000.0))))
    args_snd = (*args[:13], sounding, vm.ISP_S, True, 0.0)
    predictive_update(*args_snd)
    t_snd = _best(lambda: [predictive_update(*args_snd) for _ in range(reps)]) / reps
    results.append({"name": "predictive_update_cost_sounding", "value": t_snd * 1e6,
                    "unit": "us", "baseline": {"name": "predictive_update_cost",
                                               "value": t_upd * 1e6, "unit": "us"}})
    # one step(): replay the sensor frames of a nominal batch flight into a fresh instance
    scn = load_scenario("nominal")
    model = build_truth_model(scn)
    n = model.frames_to_burnout()
    sensors = make_sensor_model("off", 0, n)
    x = model.initial_state()
    sens = plant.sensor_outputs(x)
    frames = []
    cmd = np.zeros(2)
    fsw = FlightSoftware()
    vec = np.empty(N_SENSOR_VECTOR)
    for k in range(n):
        fr = unflatten_sensor(k, k * 10_000_000, sensors.vector(k, sens, vec))
        frames.append(fr)
        c = fsw.step(fr.imu, fr.nav, k)
        new = np.array([c.pitch_rad, c.yaw_rad])
        x, sens, _t = model.frame(x, k, cmd, new)
        cmd = new
    fresh = FlightSoftware()
    per = []
    for fr in frames:
        t0 = time.perf_counter()
        fresh.step(fr.imu, fr.nav, fr.seq)
        per.append(time.perf_counter() - t0)
    steer = [p for i, p in enumerate(per) if i and i % STEERING_DIVIDER == 0]
    ctrl = [p for i, p in enumerate(per) if i % STEERING_DIVIDER]
    results.append({"name": "fsw_step_cost_control_cycle", "value": statistics.median(ctrl) * 1e6,
                    "unit": "us (median)",
                    "baseline": {"name": "frame_period", "value": 10_000.0, "unit": "us"}})
    results.append({"name": "fsw_step_cost_steering_cycle_p99",
                    "value": float(np.percentile(np.array(steer) * 1e6, 99)), "unit": "us (p99)",
                    "baseline": {"name": "command_deadline", "value": 5_000.0, "unit": "us"}})
    fly_batch(scn)
    fly_batch_stepwise(scn)
    wall = _best(lambda: fly_batch(scn))
    wall_step = _best(lambda: fly_batch_stepwise(scn), repeat=3)
    flight_s = model.frames_to_burnout() * FRAME_S
    plant_alone = next(r["value"] for r in results
                       if r["name"] == "fixed_nozzle_flight_realtime_factor")
    results.append({"name": "batch_predictive_flight_realtime_factor", "value": flight_s / wall,
                    "unit": "x real time",
                    "baseline": {"name": "fixed_nozzle_plant_alone", "value": plant_alone,
                                 "unit": "x real time"}})
    # the fused loop (rt_sim/run/fused.py) against the same flight a frame at a time through Python
    results.append({"name": "batch_fused_speedup_vs_stepwise", "value": wall_step / wall,
                    "unit": "x",
                    "baseline": {"name": "stepwise_flight_realtime_factor",
                                 "value": flight_s / wall_step, "unit": "x real time"}})


def cold_start_benchmark(results: list) -> None:
    """``rtsim compile`` with an empty numba cache (a fresh machine's first flight pays it):
    its own process, XDG_CACHE_HOME a new empty directory. Baseline: the same command again,
    loading the cache it just wrote."""
    import os
    import subprocess
    import sys
    import tempfile

    def timed(env) -> float:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "rt_sim.cli.main", "compile"], env=env,
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as cache:
        # this process's NUMBA_CACHE_DIR (flight_sw/_numba_cache.py set it) would win
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        env["XDG_CACHE_HOME"] = cache
        cold = timed(env)
        warm = timed(env)
    results.append({"name": "cold_start_compile_s", "value": cold, "unit": "s",
                    "baseline": {"name": "warm_start_cache_load_s", "value": warm, "unit": "s"}})


def run(results: list) -> None:
    plant_benchmarks(results)
    fsw_benchmarks(results)
    cold_start_benchmark(results)


if __name__ == "__main__":
    out: list = []
    run(out)
    for r in out:
        print(r)
