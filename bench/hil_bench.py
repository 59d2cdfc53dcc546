"""HIL benchmarks (issue 4): lockstep speed, realtime frame lateness beside a bare loop, and
how soon an orphaned flight software exits once its plant is killed.

Targets: lockstep >= 50x real time; realtime p99 lateness <= 200 us and no late commands over
a full flight on 2 cores. The bare sleep-and-spin loop at 100 Hz, measured in the same run, is
the floor this machine allows at that moment (a shared VM can stall for ~100 ms).

Issue 16's realtime case: RECORDED_FLIGHTS consecutive nominal flights with the recording on
(an .rrd, no viewer): their late commands together (``realtime_recorded_late_commands``, goal
0), the worst of their round-trip p99s (``realtime_recorded_rtt_p99_worst``; beside it the
unrecorded flight's) and their worst frame lateness (a late command beside a frame itself
milliseconds late is the host stalling the plant, not the link). The floor under both is
``link.zenoh_pingpong_floor_10ms_realtime_*`` (bench/link_bench.py).
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from links.messages import FRAME_PERIOD_NS
from rt_sim.run.clock import SPIN_NS
from rt_sim.api import fly_scenario
from rt_sim.scenario import load_scenario
from rt_sim.run.options import FlyOptions


RECORDED_FLIGHTS = 3


def _args(mode):
    return FlyOptions(mode=mode, no_record=True)


def recorded_realtime_flights(n: int = RECORDED_FLIGHTS) -> list:
    """``n`` nominal realtime flights in a row, each writing its recording; their summaries."""
    with tempfile.TemporaryDirectory() as tmp:
        return [fly_scenario(load_scenario("nominal"),
                           FlyOptions(mode="realtime", record=str(Path(tmp) / f"rt{i}.rrd"),
                                      viewer="none")).summary for i in range(n)]


def bare_loop_lateness_us(frames: int) -> np.ndarray:
    period = FRAME_PERIOD_NS
    t0 = time.monotonic_ns() + period
    out = np.empty(frames)
    for k in range(frames):
        d = t0 + k * period
        now = time.monotonic_ns()
        if d - now > SPIN_NS:
            time.sleep((d - now - SPIN_NS) * 1e-9)
        while time.monotonic_ns() < d:
            pass
        out[k] = (time.monotonic_ns() - d) / 1000.0
    return out


def plant_loss_to_fsw_exit_s(trials: int = 3) -> list[float]:
    """SIGKILL a realtime plant 1 s into its flight; seconds until the flight software it
    started has exited (it sees the plant's liveliness token go)."""
    import os
    import signal
    import subprocess
    import sys

    import psutil
    out = []
    for _ in range(trials):
        p = subprocess.Popen([sys.executable, "-m", "rt_sim.cli", "fly", "nominal", "--mode",
                              "realtime", "--no-record"], stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, text=True)
        try:
            for line in p.stdout:
                if "flight started" in line:
                    break
            kids = psutil.Process(p.pid).children()
            time.sleep(1.0)
            t0 = time.monotonic()
            os.kill(p.pid, signal.SIGKILL)
            p.wait(10)
            _gone, alive = psutil.wait_procs(kids, timeout=30)
            out.append(time.monotonic() - t0 if not alive else float("nan"))
            for k in alive:
                k.kill()
        finally:
            if p.poll() is None:
                p.kill()
                p.wait()
    return out


def run(results: list) -> None:
    lock = fly_scenario(load_scenario("nominal"), _args("lockstep")).summary
    results.append({"name": "lockstep_nominal_realtime_factor", "value": lock["realtime_factor"],
                    "unit": "x real time",
                    "baseline": {"name": "target", "value": 50.0, "unit": "x real time"}})
    results.append({"name": "lockstep_rtt_p50", "value": lock["rtt_us"]["p50"], "unit": "us",
                    "baseline": {"name": "lockstep_rtt_p99", "value": lock["rtt_us"]["p99"],
                                 "unit": "us"}})
    rt = fly_scenario(load_scenario("nominal"), _args("realtime")).summary
    bare = bare_loop_lateness_us(rt["frames"])
    for q in ("p50", "p99", "max"):
        base = {"p50": np.percentile(bare, 50), "p99": np.percentile(bare, 99),
                "max": bare.max()}[q]
        results.append({"name": f"realtime_frame_lateness_{q}", "value": rt["frame_lateness_us"][q],
                        "unit": "us", "baseline": {"name": f"bare_sleep_spin_loop_{q}",
                                                   "value": float(base), "unit": "us"}})
    results.append({"name": "realtime_late_commands", "value": float(rt["late_commands"]),
                    "unit": f"of {rt['frames']} frames",
                    "baseline": {"name": "bare_loop_frames_over_5ms",
                                 "value": float((bare > 5000).sum()), "unit": "frames"}})
    results.append({"name": "realtime_rtt_p99", "value": rt["rtt_us"]["p99"], "unit": "us",
                    "baseline": {"name": "command_deadline", "value": 5000.0, "unit": "us"}})
    recorded = recorded_realtime_flights()
    results.append({"name": "realtime_recorded_late_commands",
                    "value": float(sum(s["late_commands"] for s in recorded)),
                    "unit": f"in {len(recorded)} flights of {rt['frames']} frames",
                    "baseline": {"name": "target", "value": 0.0, "unit": "late commands"}})
    results.append({"name": "realtime_recorded_frame_lateness_max",
                    "value": max(s["frame_lateness_us"]["max"] for s in recorded), "unit": "us",
                    "baseline": {"name": "bare_sleep_spin_loop_max", "value": float(bare.max()),
                                 "unit": "us"}})
    results.append({"name": "realtime_recorded_rtt_p99_worst",
                    "value": max(s["rtt_us"]["p99"] for s in recorded), "unit": "us",
                    "baseline": {"name": "realtime_rtt_p99 (recording off)",
                                 "value": rt["rtt_us"]["p99"], "unit": "us"}})
    loss = plant_loss_to_fsw_exit_s()
    results.append({"name": "plant_killed_to_fsw_exit_max", "value": float(np.nanmax(loss)),
                    "unit": f"s (worst of {len(loss)})",
                    "baseline": {"name": "fsw_silence_limit_paced", "value": 2.0, "unit": "s"}})


if __name__ == "__main__":
    out: list = []
    run(out)
    for r in out:
        print(r)
