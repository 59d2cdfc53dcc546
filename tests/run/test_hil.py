"""The HIL link modes (issue 4): lockstep == batch, realtime == lockstep, a swapped flight
software, loopback-only sockets."""
import ast
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from rt_sim.run.flight import fly_batch
from rt_sim.api import fly_scenario
from rt_sim.scenario import load_scenario
from rt_sim.run.options import FlyOptions

ROOT = Path(__file__).resolve().parents[2]
# The nominal motor burns out at 43.2 s (thesis Appendix A, Fig. 2-2): a flight to burnout is
# that many 10 ms frames (the 10 ms control cycle, links.messages.FRAME_PERIOD_NS).
NOMINAL_BURNOUT_S = 43.2
NOMINAL_FRAMES = round(NOMINAL_BURNOUT_S / 0.010)
LINK_ONLY = {"wall_s", "realtime_factor", "mode", "run_id", "recording_id", "startup_s",
             "dropped_frames", "late_arrivals", "frame_lateness_us", "rtt_us", "fsw", "steering",
             "scheduling", "fsw_exit_status", "fsw_scheduling"}


def _args(mode, fsw="builtin"):
    return FlyOptions(mode=mode, fsw=fsw, no_record=True)


@pytest.fixture(scope="module")
def lockstep_nominal():
    return fly_scenario(load_scenario("nominal"), _args("lockstep"))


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
    assert s["frames"] == NOMINAL_FRAMES
    assert s["rtt_us"]["p50"] > 0 and s["rtt_us"]["p99"] >= s["rtt_us"]["p50"]
    assert s["dropped_frames"] == {}


class _LateReplica:
    """The in-process flight software, its answers to the given frames withheld (late)."""

    def __init__(self, late_frames):
        from flight_sw.config import FswConfig
        from rt_sim.run.ports import InProcessPort
        self.inner = InProcessPort(FswConfig())
        self.late = set(int(k) for k in late_frames)

    def exchange(self, frame, k):
        cmd = self.inner.exchange(frame, k)        # it computes it either way, as over the link
        return None if k in self.late else cmd

    def telemetry_rows(self, n):
        return self.inner.telemetry_rows(n)


@pytest.mark.slow
def test_realtime_is_the_lockstep_trajectory_given_its_late_frames(lockstep_nominal):
    """10 s paced to the wall clock. A command's effect time is fixed by the schedule and a late
    one is replaced by the previous command, so the realtime trajectory is exactly the one an
    unpaced run gives with the same frames late: with none late (a quiet machine), the lockstep
    trajectory itself. (A shared VM can stall ~100 ms at a time: that is what the policy is for.)"""
    from rt_sim.run.clock import NoClock
    from rt_sim.run.loop import TruthSource, frames_to_fly, run_frames
    from rt_sim.plant.model import build_truth_model
    scn = load_scenario("nominal", ["run.stop_s=10.0"])
    rt = fly_scenario(scn, _args("realtime"))
    assert rt.truth.shape[0] == 1000
    late = np.flatnonzero(rt.timing["late"])
    assert rt.summary["late_commands"] == late.size
    if late.size == 0:
        assert np.array_equal(rt.truth, lockstep_nominal.truth[:1000])
    model = build_truth_model(scn)
    replica = run_frames(TruthSource(scn, model, frames_to_fly(scn, model)), _LateReplica(late),
                         NoClock())
    assert np.array_equal(rt.truth, replica.truth)
    assert np.array_equal(rt.nozzle_cmd, replica.cmds)
    first = late[0] if late.size else 1000
    assert np.array_equal(rt.truth[:first], lockstep_nominal.truth[:first])
    # paced: every frame has a measured lateness (how late is make bench's business: hil_bench)
    lat = rt.summary["frame_lateness_us"]
    assert all(math.isfinite(lat[q]) and lat[q] >= 0.0 for q in ("p50", "p99", "max"))
    assert lat["p50"] <= lat["p99"] <= lat["max"]
    # the flight software rtsim started paced with what the plant got (or says why not)
    s = rt.summary
    assert s["fsw_scheduling"] == s["scheduling"] or s["fsw_scheduling"].startswith("normal ("), s


def test_the_example_flight_software_flies_a_full_run():
    example = f"{sys.executable} {ROOT / 'examples' / 'gravity_turn_fsw.py'}"
    rec = fly_scenario(load_scenario("nominal"), _args("lockstep", fsw=example))
    s = rec.summary
    assert s["frames"] == NOMINAL_FRAMES and s["late_commands"] == 0
    assert s["steering"] == "external"
    # a gravity turn without steering to an end condition: flies, but misses 1200 psf
    assert math.isfinite(s["q_burnout_psf"]) and abs(s["q_err_psf"]) > 50.0
    assert s["max_qalpha_deg_psf"] < 12_000.0
    # nothing in the example imports the flight software (its docstring may name it)
    tree = ast.parse((ROOT / "examples" / "gravity_turn_fsw.py").read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module.split(".")[0])
    assert "links" in imported and "flight_sw" not in imported and "rt_sim" not in imported


def test_default_run_listens_on_loopback_only(tmp_path):
    out = tmp_path / "s.json"
    proc = subprocess.Popen([sys.executable, "-m", "rt_sim.cli.main", "fly", "nominal", "--mode",
                             "lockstep", "--summary", str(out), "--viewer", "none",
                             "--record", str(tmp_path / "run.rrd")], cwd=ROOT,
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


def test_a_lockstep_recording_holds_both_processes_and_the_summary_numbers(tmp_path):
    """Issue 5: one recording id, /plant and /fsw from the two processes, values read back with
    rerun's own reader equal to the summary's; passes `rerun rrd verify`."""
    from rt_sim.record.files import entity_paths, read_scalars, recording_ids, verify_recording
    from rt_sim.cli.main import main
    rrd, summ = tmp_path / "run.rrd", tmp_path / "s.json"
    assert main(["fly", "nominal", "--mode", "lockstep", "--viewer", "none", "--record", str(rrd),
                 "--summary", str(summ)]) == 0
    s = json.loads(summ.read_text())
    ok, msg = verify_recording(rrd)
    assert ok, msg
    assert recording_ids(rrd) == [s["recording_id"]]
    paths = entity_paths(rrd)
    assert {"/plant/aero/q", "/fsw/steering", "/link/timing"} <= paths
    d = read_scalars(rrd, "/plant/aero")
    t_q, q = d["/plant/aero/q"]
    t_qa, qa = d["/plant/aero/qalpha"]
    assert np.interp(s["t_burnout_s"], t_q, q[:, 0]) == pytest.approx(s["q_burnout_psf"], rel=1e-6)
    assert np.nanmax(qa[:, 0]) == pytest.approx(s["max_qalpha_deg_psf"], rel=1e-6)
