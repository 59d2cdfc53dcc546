"""The HIL link modes (issue 4): lockstep == batch, realtime == lockstep, a swapped flight
software, loopback-only sockets."""
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import psutil
import pytest

from rt_sim.executive import fly_batch
from rt_sim.hil import fly_linked
from rt_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
LINK_ONLY = {"wall_s", "realtime_factor", "mode", "run_id", "recording_id", "startup_s",
             "dropped_frames", "late_arrivals", "frame_lateness_us", "rtt_us", "fsw", "steering",
             "scheduling"}


def _args(mode, fsw="builtin"):
    return SimpleNamespace(mode=mode, run_id=None, port=0, listen=None, zenoh_config=None,
                           allow_remote=False, fsw=fsw)


@pytest.fixture(scope="module")
def lockstep_nominal():
    return fly_linked(load_scenario("nominal"), _args("lockstep"))


def test_lockstep_over_zenoh_is_bit_identical_to_batch(lockstep_nominal):
    batch = fly_batch(load_scenario("nominal"))
    lock = lockstep_nominal
    assert lock.summary["late_commands"] == 0
    assert np.array_equal(lock.truth, batch.truth)
    assert np.array_equal(lock.nozzle_cmd, batch.nozzle_cmd)
    a = {k: v for k, v in batch.summary.items() if k not in LINK_ONLY}
    b = {k: v for k, v in lock.summary.items() if k not in LINK_ONLY}
    assert a == b
    # the flight software's telemetry crossed the link intact
    assert np.array_equal(lock.fsw["thrust_est_lbf"], batch.fsw["thrust_est_lbf"])


def test_lockstep_summary_has_the_link_numbers(lockstep_nominal):
    s = lockstep_nominal.summary
    for key in ("run_id", "frames", "late_commands", "dropped_frames", "rtt_us",
                "frame_lateness_us"):
        assert key in s
    assert s["frames"] == 4320
    assert s["rtt_us"]["p50"] > 0 and s["rtt_us"]["p99"] >= s["rtt_us"]["p50"]
    assert s["dropped_frames"] == {}


def test_realtime_matches_lockstep_while_no_command_is_late(lockstep_nominal):
    """10 s paced to the wall clock. The command's effect time is fixed by the schedule, so
    every frame before the first late command is the lockstep trajectory; a late command is
    counted and the previous one held. (On a quiet machine no command is late; a shared VM
    can stall ~100 ms at a time, which is exactly the late-command policy's business.)"""
    scn = load_scenario("nominal", ["run.stop_s=10.0"])
    rt = fly_linked(scn, _args("realtime"))
    n = rt.truth.shape[0]
    assert n == 1000
    late = np.flatnonzero(rt.timing["late"])
    first_late = late[0] if late.size else n
    assert first_late >= 100, f"late from frame {first_late}: {late[:20]}"
    assert np.array_equal(rt.truth[:first_late], lockstep_nominal.truth[:first_late])
    for k in late:
        if k > 0:
            assert np.array_equal(rt.nozzle_cmd[k], rt.nozzle_cmd[k - 1])   # held
    assert rt.summary["late_commands"] == late.size
    assert rt.summary["frame_lateness_us"]["p50"] < 1000.0


def test_the_example_flight_software_flies_a_full_run():
    example = f"{sys.executable} {ROOT / 'examples' / 'gravity_turn_fsw.py'}"
    rec = fly_linked(load_scenario("nominal"), _args("lockstep", fsw=example))
    s = rec.summary
    assert s["frames"] == 4320 and s["late_commands"] == 0
    assert s["steering"] == "external"
    # a gravity turn without steering to an end condition: flies, but misses 1200 psf
    assert math.isfinite(s["q_burnout_psf"]) and abs(s["q_err_psf"]) > 50.0
    assert s["max_qalpha_deg_psf"] < 12_000.0
    # nothing in the example imports the flight software
    assert "flight_sw" not in (ROOT / "examples" / "gravity_turn_fsw.py").read_text().split('"""')[2]


def test_default_run_listens_on_loopback_only(tmp_path):
    out = tmp_path / "s.json"
    proc = subprocess.Popen([sys.executable, "-m", "rt_sim.cli", "fly", "nominal", "--mode",
                             "lockstep", "--summary", str(out)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    seen = set()
    saw_fsw = False
    deadline = time.monotonic() + 120
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            try:
                procs = [psutil.Process(proc.pid)] + psutil.Process(proc.pid).children(True)
            except psutil.NoSuchProcess:
                break
            for p in procs:
                try:
                    conns = p.net_connections(kind="inet")
                except (psutil.NoSuchProcess, psutil.AccessDenied):
                    continue
                if len(procs) > 1:
                    saw_fsw = True
                for c in conns:
                    if c.status == psutil.CONN_LISTEN or c.type == 2:   # listening or UDP
                        seen.add(c.laddr.ip)
                    if c.raddr:
                        seen.add(c.raddr.ip)
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    assert proc.returncode == 0, proc.stderr.read().decode()
    assert saw_fsw
    assert seen and seen <= {"127.0.0.1"}, seen
    assert json.loads(out.read_text())["late_commands"] == 0
