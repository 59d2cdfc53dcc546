"""Trust the outcome (issue 12): a fresh machine's first flight flies; the exit status and the
summary's ``outcome`` tell the truth; the start-up order leaves nothing to compile after the
handshake; every signal reaches the recording in every mode."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from links.messages import ImuFrame, NavFrame, SensorFrame
from links.transport import PlantLink
from links.zenoh_config import free_loopback_port, tcp_endpoint
from rt_sim.plant import kernel as P
from rt_sim.run.flight import fly_batch
from rt_sim.outcome import EXIT_STATUS, Outcome, exit_status
from rt_sim.scenario import load_scenario
from rt_sim.run.options import FlyOptions

ROOT = Path(__file__).resolve().parents[2]
RTSIM = [sys.executable, "-m", "rt_sim.cli.main"]
SLOW_FSW = f"{sys.executable} {ROOT / 'tests' / 'slow_fsw.py'}"


def _rtsim(args, tmp_path, env=None, timeout=600):
    summary = tmp_path / "summary.json"
    proc = subprocess.run(RTSIM + args + ["--summary", str(summary)], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout, env=env)
    s = json.loads(summary.read_text()) if summary.is_file() else None
    return proc, s


@pytest.mark.slow
@pytest.mark.timeout(1000)               # its child compiles every kernel: up to 900 s
def test_first_flight_with_an_empty_numba_cache_flies_as_batch(tmp_path):
    """A machine that never compiled: both processes compile before the handshake, so the
    lockstep flight has no fault and no late command, and its trajectory is the batch one."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    rrd = tmp_path / "cold.rrd"
    proc, s = _rtsim(["fly", "nominal", "--mode", "lockstep", "--record", str(rrd),
                      "--viewer", "none"], tmp_path, env=env, timeout=900)
    assert proc.returncode == 0, proc.stdout[-1500:] + proc.stderr      # the fault's own line
    assert list((tmp_path / "cache" / "rtsim" / "numba").iterdir()), "nothing was compiled"
    assert "plant lost" not in proc.stderr
    assert s["outcome"] == "ok" and s["late_commands"] == 0 and "fault" not in s
    batch = fly_batch(load_scenario("nominal"))
    for key in ("q_burnout_psf", "max_qalpha_deg_psf", "alt_burnout_ft", "v_burnout_fps",
                "thrust_est_max_err_pct", "mass_est_max_err_pct"):
        assert s[key] == batch.summary[key], key
    from rt_sim.record.files import read_scalars
    got = read_scalars(rrd, "/plant/aero/q")["/plant/aero/q"][1][:, 0]
    assert np.array_equal(got, batch.truth[:, P.T_QBAR])


def _pad_frame(k: int) -> SensorFrame:
    t = k * 10_000_000
    return SensorFrame(k, ImuFrame(t, (0.32174, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0),
                       NavFrame(t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0,
                                (0.0, 0.7071067811865476, 0.0, 0.7071067811865476)))


def test_flight_software_silence_timer_starts_at_the_first_frame():
    """A paced flight software gives up after 2 s of silence, but only once frames flow: a
    plant that takes 3 s between the handshake and frame 0 still gets every answer."""
    endpoint = tcp_endpoint(free_loopback_port())
    with PlantLink("silence", listen=endpoint) as plant:
        fsw = subprocess.Popen([sys.executable, "-m", "flight_sw", "--run-id", "silence",
                                "--connect", endpoint, "--realtime", "--hello-timeout", "120"],
                               cwd=ROOT, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 120.0
            while plant.wait_for_fsw(0.2) is None:      # fails fast if the child dies
                assert fsw.poll() is None, fsw.stderr.read()
                assert time.monotonic() < deadline, "no hello within 120 s"
            time.sleep(3.0)
            answered = 0
            for k in range(30):
                plant.publish_sensor(_pad_frame(k))
                cmd = plant.recv_command(5.0)
                answered += cmd is not None and cmd.seq == k
            plant.send_end_of_run(1, t_ns=30 * 10_000_000, last_seq=29)
            code = fsw.wait(timeout=30)
        finally:
            if fsw.poll() is None:
                fsw.kill()
                fsw.wait()
    assert answered == 30
    assert code == 0, fsw.stderr.read()


def test_exit_status_table_is_one_definition():
    assert exit_status("ok") == 0 and exit_status(Outcome.INTERRUPTED) == 130
    codes = list(EXIT_STATUS.values())
    assert len(set(codes)) == len(codes) and 1 not in codes and 2 not in codes
    readme = (ROOT / "README.md").read_text()
    for outcome, code in EXIT_STATUS.items():
        assert f"| `{outcome.value}` | {code} |" in readme, outcome


@pytest.mark.parametrize("sets,outcome", [
    (["fault.kill_fsw_at_s=1.0"], "fault"),
    (["fault.kill_fsw_at_s=1.0", "fault.fsw_loss=abort"], "aborted"),
    (["fault.stop_fsw_at_s=1.0", "run.lockstep_timeout_s=0.05"], "fault"),
])
def test_a_fault_drill_is_never_exit_0(tmp_path, sets, outcome):
    args = ["fly", "nominal", "--mode", "lockstep", "--no-record", "--set", "run.stop_s=2.0"]
    for item in sets:
        args += ["--set", item]
    proc, s = _rtsim(args, tmp_path)
    assert s["outcome"] == outcome
    assert proc.returncode == exit_status(outcome) != 0
    assert f"(exit {proc.returncode})" in proc.stdout


def test_late_commands_past_the_budget_make_the_outcome_late(tmp_path):
    """Frames 20-25 answered 8 ms late (the deadline is 5 ms): at least 6 late commands (the
    queue behind them can add a few). A run of late commands is not what this test is about,
    so fault.max_consecutive_late is set out of reach; over a budget of 3 the flight is late
    (exit 4), within a budget of 300 (more than its 60 frames) it is ok."""
    base = ["fly", "nominal", "--mode", "realtime", "--no-record", "--fsw", f"{SLOW_FSW} 20 26 8 0",
            "--set", "run.stop_s=0.6", "--set", "fault.max_consecutive_late=1000"]
    proc, s = _rtsim(base + ["--set", "run.max_late_commands=3"], tmp_path)
    assert s["late_commands"] >= 6 and "fault" not in s, s
    assert s["outcome"] == "late" and proc.returncode == 4
    assert "more than run.max_late_commands" in proc.stdout
    proc, s = _rtsim(base + ["--set", "run.max_late_commands=300"], tmp_path)
    assert s["outcome"] == "ok" and proc.returncode == 0, s


def test_a_flight_software_that_exits_with_an_error_is_a_fault(tmp_path):
    proc, s = _rtsim(["fly", "nominal", "--mode", "lockstep", "--no-record", "--fsw",
                      f"{SLOW_FSW} 0 0 0 7", "--set", "run.stop_s=0.3"], tmp_path)
    assert s["fsw_exit_status"] == 7
    assert s["outcome"] == "fault" and "status 7" in s["fault"]["reason"]
    assert proc.returncode == 3


def test_a_fault_drill_where_it_cannot_happen_is_refused(tmp_path):
    proc, _ = _rtsim(["fly", "nominal", "--mode", "batch", "--no-record", "--set",
                      "fault.kill_fsw_at_s=2"], tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "rtsim: error: fault.kill_fsw_at_s: a fault drill needs a flight-software process "
        "(--mode lockstep or realtime), not --mode batch"]


def _linked_args(**kw):
    return FlyOptions(**{"mode": "lockstep", "viewer": "none", **kw})


def test_lockstep_and_batch_recordings_hold_the_same_signals(tmp_path):
    """One telemetry vocabulary: the linked recording has every entity the batch one has, and
    the plant's record of a linked flight has every telemetry signal the batch one has; the
    Link tab's round trip and dropped counts are logged per frame."""
    from rt_sim.api import fly_scenario
    from rt_sim.record.batch import record_flight
    from rt_sim.record.files import entity_paths, read_scalars
    scn = load_scenario("nominal", ["run.stop_s=13.0"])
    lock = fly_scenario(scn, _linked_args(record=str(tmp_path / "lock.rrd")))
    batch = fly_batch(scn)
    record_flight(batch, tmp_path / "batch.rrd")
    assert entity_paths(tmp_path / "lock.rrd") == entity_paths(tmp_path / "batch.rrd")
    assert set(batch.fsw) <= set(lock.fsw)
    for name in ("drag_scale_est", "wind_x_est_fps", "wind_y_est_fps"):
        assert np.array_equal(lock.fsw[name], batch.fsw[name]), name
    t, timing = read_scalars(tmp_path / "lock.rrd", "/link/timing")["/link/timing"]
    assert np.isfinite(timing[:, 2]).all() and len(t) == lock.summary["frames"]
    t, counts = read_scalars(tmp_path / "lock.rrd", "/link/counts")["/link/counts"]
    assert np.array_equal(counts[:, 1], np.zeros(len(t)))          # dropped, cumulative


def test_a_flight_software_that_records_nothing_has_its_telemetry_recorded_by_the_plant(tmp_path):
    """A flight software of the user's own (here rtsim's, started as a --fsw command, which
    writes no Rerun part of its own) is recorded by what its TELEMETRY frames carried: the
    plant's recording holds its signals, as the batch recording does."""
    import sys

    from rt_sim.api import fly_scenario
    from rt_sim.record.files import read_scalars
    scn = load_scenario("nominal", ["run.stop_s=13.0"])
    cmd = f"{sys.executable} -m flight_sw --run-id {{run_id}} --connect {{endpoint}}"
    rec = fly_scenario(scn, _linked_args(record=str(tmp_path / "own.rrd"), fsw=cmd))
    assert rec.summary.outcome == "ok"
    thrust = [e for e in read_scalars(tmp_path / "own.rrd", "/fsw") if "thrust" in e]
    assert thrust, "no flight-software thrust signal in the plant's recording"
    t, v = read_scalars(tmp_path / "own.rrd", thrust[0])[thrust[0]]
    assert len(t) == rec.summary["frames"] and np.isfinite(v[len(t) // 2:]).any()
