"""Faults (issue 8): a dying or hung flight software, a dying plant, garbage on the link,
two runs side by side, Ctrl-C, a hello of the wrong protocol version."""
import json
import random
import signal
import subprocess
import sys
import threading
import time
import zlib
from pathlib import Path

import numpy as np
import psutil
import pytest
import zenoh

from links import wire
from links.messages import FRAME_S, NozzleCommand
from links.zenoh_config import free_loopback_port, make_config, tcp_endpoint
from rt_sim.run.flight import fly_batch
from rt_sim.api import fly_scenario
from rt_sim.scenario import load_scenario
from rt_sim.run.options import FlyOptions
from conftest import default_sigint

ROOT = Path(__file__).resolve().parents[2]
RTSIM = [sys.executable, "-m", "rt_sim.cli.main"]


def _args(mode, **kw):
    kw.setdefault("no_record", True)
    if kw.get("connect"):
        kw["connect"] = tuple(kw["connect"])
    return FlyOptions(mode=mode, **kw)


KILL_AT_S = 3.0
KILL_FRAME = round(KILL_AT_S / FRAME_S)      # the drill kills it before this frame goes out


def test_fsw_killed_in_lockstep_is_the_fault_at_the_kill_frame_and_the_policy_applies():
    """Lockstep waits for every command: the first frame the dead process cannot answer is the
    fault's, whatever the machine's load."""
    sets = [f"fault.kill_fsw_at_s={KILL_AT_S}", "fault.fsw_loss=center", "run.stop_s=4.0"]
    rec = fly_scenario(load_scenario("nominal", sets), _args("lockstep"))
    fault = rec.summary["fault"]
    assert fault["frame"] == KILL_FRAME, fault
    assert "liveliness" in fault["reason"] and fault["policy"] == "center"
    assert rec.summary["frames"] == round(4.0 / FRAME_S)     # kept flying to the stop time
    assert not rec.timing["late"][:KILL_FRAME].any()         # every earlier command came
    assert np.any(rec.nozzle_cmd[:KILL_FRAME] != 0.0)        # it was steering before ...
    assert np.all(rec.nozzle_cmd[KILL_FRAME:] == 0.0)        # ... and centered from the kill
    assert rec.summary["outcome"] == "fault"


def test_fsw_killed_in_realtime_is_a_fault_by_the_count_rule_at_the_latest():
    """Paced: from the kill on no command comes, so every frame is late; the fault is declared
    on the liveliness token's loss, and at the latest by the late-count rule (max_late in a
    row), however slow the machine is to notice. Counts and order, no clock."""
    max_late = 20
    sets = [f"fault.kill_fsw_at_s={KILL_AT_S}", "fault.fsw_loss=center", "run.stop_s=4.0",
            f"fault.max_consecutive_late={max_late}"]
    rec = fly_scenario(load_scenario("nominal", sets), _args("realtime"))
    fault = rec.summary["fault"]
    k = fault["frame"]
    assert KILL_FRAME <= k <= KILL_FRAME + max_late - 1, fault
    assert fault["policy"] == "center"
    assert "liveliness" in fault["reason"] or (
        "unresponsive" in fault["reason"] and k == KILL_FRAME + max_late - 1), fault
    late = rec.timing["late"]
    assert late[KILL_FRAME:k].all()              # nothing came between the kill and the fault
    assert not late[k + 1:].any()                # then the policy's command, without waiting
    assert rec.summary["frames"] == round(4.0 / FRAME_S)
    assert np.all(rec.nozzle_cmd[k:] == 0.0)                 # centered from the fault on
    assert rec.summary["outcome"] == "fault"


def test_fsw_killed_with_abort_policy_ends_the_run():
    sets = ["fault.kill_fsw_at_s=2.0", "fault.fsw_loss=abort"]
    rec = fly_scenario(load_scenario("nominal", sets), _args("lockstep"))
    s = rec.summary
    assert s["aborted"] and s["fault"]["policy"] == "abort" and s["outcome"] == "aborted"
    assert s["fault"]["frame"] == round(2.0 / FRAME_S)       # lockstep: the kill's frame
    assert s["frames"] == s["fault"]["frame"] and s["t_reached_s"] == pytest.approx(
        s["frames"] * FRAME_S)
    assert "q_err_psf" not in s                              # never reached burnout


def test_fsw_hung_in_lockstep_is_a_fault_at_the_first_missed_command():
    """SIGSTOP at 2.0 s: frame 200 gets no command within the timeout, and that one miss is
    the fault (lockstep flies the batch trajectory or says it did not); the policy holds."""
    sets = ["fault.stop_fsw_at_s=2.0", "fault.max_consecutive_late=50", "fault.fsw_loss=hold",
            "run.lockstep_timeout_s=1.0", "run.stop_s=3.0"]
    rec = fly_scenario(load_scenario("nominal", sets), _args("lockstep"))
    s = rec.summary
    assert "unresponsive" in s["fault"]["reason"] and "lockstep" in s["fault"]["reason"]
    assert s["fault"]["frame"] == 200 and s["fault"]["policy"] == "hold"
    assert not rec.timing["late"][:200].any() and rec.timing["late"][200:].all()
    assert s["outcome"] == "fault" and s["frames"] == 300
    held = rec.nozzle_cmd[200:]
    assert np.all(held == held[0])


def test_fsw_hung_paced_counts_late_commands_then_applies_the_policy():
    """SIGSTOP at 2.0 s: frames from 200 on are late; the max_late-th in a row trips the fault.
    (Paced, 50 frames = 500 ms: a shared VM's own stalls, 200 ms beside two suites, must not
    trip it first.)"""
    max_late = 50
    sets = ["fault.stop_fsw_at_s=2.0", f"fault.max_consecutive_late={max_late}",
            "fault.fsw_loss=hold", "run.stop_s=3.0"]
    rec = fly_scenario(load_scenario("nominal", sets), _args("realtime"))
    fault = rec.summary["fault"]
    assert "unresponsive" in fault["reason"] and fault["policy"] == "hold"
    # every frame from the stop on is late, and the fault trips once max_late are late in a
    # row: at frame 200 + max_late - 1, or a little sooner if the machine's own stall made
    # the frames just before the stop late too (the run of lates then starts earlier)
    k = fault["frame"]
    assert 200 <= k <= 200 + max_late + 1, fault
    assert rec.timing["late"][200:k + 1].all()
    assert rec.timing["late"][k - max_late + 1:k + 1].all()
    assert rec.summary["late_commands"] >= 100 - max_late
    assert rec.summary["outcome"] == "fault"
    held = rec.nozzle_cmd[fault["frame"]:]
    assert np.all(held == held[0])


EXIT_WAIT_S = 30.0     # bound on waiting for a process that must exit (it fails past this)


def _wait_gone(p: psutil.Process, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if p.status() == psutil.STATUS_ZOMBIE:
                return True
        except psutil.NoSuchProcess:
            return True
        time.sleep(0.02)
    return False


def _end(proc, fsw=None) -> None:
    """End what this test started, by pid: the rtsim process, its flight-software child."""
    kids = _children(proc.pid) if proc.poll() is None else []
    for p in ([fsw] if fsw is not None else []) + kids:
        try:
            p.kill()
        except psutil.NoSuchProcess:
            pass
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=30)


def _children(pid):
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _started(proc) -> psutil.Process:
    """Wait for the 'flight started' line; return the flight-software child process."""
    for line in proc.stdout:
        if "flight started" in line:
            break
    kids = [p for p in _children(proc.pid) if "flight_sw" in " ".join(p.cmdline())]
    assert kids, "no flight software child"
    return kids[0]


def test_plant_killed_makes_the_flight_software_exit(tmp_path):
    """The orphaned flight software notices its plant is gone and exits by itself (how fast:
    make bench, hil_bench's plant-loss figure). A bounded wait on the event, no clock."""
    proc = subprocess.Popen(RTSIM + ["fly", "nominal", "--mode", "realtime", "--no-record"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    fsw = None
    try:
        fsw = _started(proc)
        time.sleep(2.0)                                       # mid-flight
        proc.kill()
        proc.wait(timeout=30)
        # the orphan is reaped by init, not by us: "exited" is zombie or gone
        assert _wait_gone(fsw, EXIT_WAIT_S), "the flight software outlived its plant"
    finally:
        _end(proc, fsw)
    err = proc.stderr.read().strip().splitlines()
    # its one line says what happened (its exit status goes to init: the line is the evidence)
    assert any(line.startswith("flight_sw: plant lost after frame") for line in err), err


def test_sigint_stops_both_and_leaves_an_interrupted_summary(tmp_path):
    out = tmp_path / "s.json"
    rrd = tmp_path / "run.rrd"
    proc = subprocess.Popen(RTSIM + ["fly", "nominal", "--mode", "realtime", "--summary", str(out),
                                     "--viewer", "none", "--record", str(rrd)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=default_sigint)
    fsw = None
    try:
        fsw = _started(proc)
        time.sleep(3.0)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        fsw.wait(timeout=EXIT_WAIT_S)          # it was told the run ended, and went
    finally:
        _end(proc, fsw)
    err = proc.stderr.read()
    assert proc.returncode == 130, err                # the reason, if it ever is not
    assert "plant lost" not in err                    # an orderly end, not a lost plant
    s = json.loads(out.read_text())
    assert s["interrupted"] is True and 0.5 < s["t_reached_s"] < 40.0
    assert "INTERRUPTED at" in proc.stdout.read()
    # the recording was flushed and loads, both processes' parts in it
    from rt_sim.record.files import entity_paths, recording_ids, verify_recording
    ok, msg = verify_recording(rrd)
    assert ok, msg
    assert len(recording_ids(rrd)) == 1
    paths = entity_paths(rrd)
    assert any(p.startswith("/plant") for p in paths) and any(p.startswith("/fsw") for p in paths)


def _wait_listening(port: int, timeout_s: float) -> bool:
    import socket
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            socket.create_connection(("127.0.0.1", port), 0.2).close()
            return True
        except OSError:
            time.sleep(0.05)
    return False


def _garbage(run_id: str, endpoint: str, count: int, stop: threading.Event, sent: dict):
    """Publish ``count`` bad frames on the run's own keys: random, truncated, oversized, wrong
    version or type, bad CRC, replayed, out of order."""
    rng = random.Random(1234)
    _wait_listening(int(endpoint.rsplit(":", 1)[1]), 120)      # the plant is listening
    s = zenoh.open(make_config("fsw", connect=[endpoint]))
    flying = threading.Event()
    seen = {"sensor": None, "command": None}

    def capture(name):
        check = wire.Decoder(seq_check=False)

        def cb(sample):
            raw = sample.payload.to_bytes()
            if check.decode(raw) is not None:     # our own garbage comes back too: skip it
                seen[name] = raw
                flying.set()
        return cb
    subs = [s.declare_subscriber(f"rtsim/{run_id}/sensors", capture("sensor")),
            s.declare_subscriber(f"rtsim/{run_id}/command", capture("command"))]
    keys = [f"rtsim/{run_id}/{k}" for k in ("command", "sensors", "telemetry", "control/fsw")]
    pubs = [s.declare_publisher(k) for k in keys]
    good = wire.encode_command(NozzleCommand(0, 0, 0.001, 0.0))
    flying.wait(120)                            # send while the flight is on
    try:
        for i in range(count):
            if stop.is_set():
                break
            kind = i % 8
            if kind == 0:
                frame = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300)))
            elif kind == 1:
                frame = good[: rng.randint(0, len(good) - 1)]
            elif kind == 2:
                frame = good + bytes(rng.randint(1, 64))
            elif kind == 3:
                frame = good[:4] + (7).to_bytes(2, "little") + good[6:]       # version 7
            elif kind == 4:
                body = bytearray(good[:-4])
                body[6:8] = (99).to_bytes(2, "little")                         # type 99
                frame = bytes(body) + zlib.crc32(body).to_bytes(4, "little")
            elif kind == 5:
                frame = good[:-4] + bytes(4)                                          # bad CRC
            elif kind == 6:                                                    # replay
                name = rng.choice(("sensor", "command"))
                frame = seen[name] or good
                pubs[1 if name == "sensor" else 0].put(frame)
                sent[kind] = sent.get(kind, 0) + 1
                continue
            else:                                                              # out of order
                if seen["command"] is None:
                    # before the first real command a seq-0 command would be a forgery the
                    # plant waits for (a race it may win behind an open door: the closed
                    # door's tests keep such a peer out), not an out-of-order frame
                    continue
                hdr = wire.peek_header(seen["command"])
                cmd = NozzleCommand(max(0, hdr[3] - rng.randint(1, 50)), 0, 0.002, 0.0)
                pubs[0].put(wire.encode_command(cmd))
                sent[kind] = sent.get(kind, 0) + 1
                continue
            pubs[rng.randrange(len(pubs))].put(frame)
            sent[kind] = sent.get(kind, 0) + 1
            if i % 100 == 0:
                time.sleep(0.005)
    finally:
        for sub in subs:
            sub.undeclare()
        s.close()


def test_garbage_on_the_link_changes_nothing(open_door):
    """Bit-identical summary with 10,000+ bad frames on the run's keys, from a peer that got
    in (the door held open: tests/links/test_closed_door.py keeps it out)."""
    clean = fly_batch(load_scenario("nominal"))
    port = free_loopback_port()
    run_id = "garbagerun"
    stop = threading.Event()
    sent: dict = {}
    t = threading.Thread(target=_garbage, args=(run_id, tcp_endpoint(port), 12_000, stop, sent))
    rec = {}

    def fly():
        rec["r"] = fly_scenario(load_scenario("nominal"),
                              _args("lockstep", port=port, run_id=run_id, **open_door))
    f = threading.Thread(target=fly)
    t.start()
    f.start()
    t.join(timeout=200)
    f.join(timeout=300)
    stop.set()
    assert not f.is_alive() and not t.is_alive(), "the flight or the garbage thread hung"
    r = rec["r"]
    assert sum(sent.values()) >= 10_000
    keep = {"q_burnout_psf", "q_err_psf", "max_qalpha_deg_psf", "t_max_qalpha_s",
            "alt_burnout_ft", "v_burnout_fps", "thrust_est_max_err_pct", "mass_est_max_err_pct"}
    assert {k: r.summary[k] for k in keep} == {k: clean.summary[k] for k in keep}
    assert np.array_equal(r.truth, clean.truth)
    dropped = r.summary["dropped_frames"]
    assert sum(dropped.values()) > 0
    for reason in ("short", "long", "bad_magic", "bad_version", "bad_crc", "unknown_type",
                   "stale"):
        assert dropped.get(reason, 0) > 0, (reason, dropped)


def test_two_runs_on_one_network_do_not_see_each_other(open_door):
    """Run B's plant is connected to run A's: their keys differ only by run id. (Run A holds
    its door open for B's session; B's own is closed, and its outgoing connection needs no
    credential.)"""
    port_a = free_loopback_port()
    out = {}

    def fly(name, **kw):
        out[name] = fly_scenario(load_scenario("nominal", ["run.stop_s=8.0"]),
                               _args("lockstep", **kw))
    a = threading.Thread(target=fly, args=("a",),
                         kwargs=dict(port=port_a, run_id="runA", **open_door))
    a.start()
    assert _wait_listening(port_a, 120), "run A's plant never listened"   # then B connects
    b = threading.Thread(target=fly, args=("b",),
                         kwargs=dict(run_id="runB", connect=[tcp_endpoint(port_a)]))
    b.start()
    a.join(300)
    b.join(300)
    assert not a.is_alive() and not b.is_alive(), "a run hung"
    for name in "ab":
        s = out[name].summary
        assert s["late_commands"] == 0 and s["dropped_frames"] == {}, (name, s)
    assert np.array_equal(out["a"].truth, out["b"].truth)


def test_a_hello_of_another_protocol_version_is_refused_with_one_line(tmp_path):
    fake = tmp_path / "fake_fsw.py"
    fake.write_text(
        "import os, time, zenoh\n"
        "from links import wire\n"
        "from links.messages import Hello, HelloStatus, Role\n"
        "from links.zenoh_config import make_config\n"
        "s = zenoh.open(make_config('fsw', connect=[os.environ['RTSIM_ENDPOINT']],\n"
        "                           credential_file=os.environ['RTSIM_CREDENTIAL_FILE']))\n"
        "run = os.environ['RTSIM_RUN_ID']\n"
        "h = Hello(role=Role.FSW, software='old', run_id=run, recording_id='',\n"
        "          status=HelloStatus.REQUEST, proto_version=1)\n"
        "raw = bytearray(wire.encode_hello(h)); raw[4:6] = (1).to_bytes(2, 'little')\n"
        "import zlib; body = bytes(raw[:-4]); raw = body + zlib.crc32(body).to_bytes(4, 'little')\n"
        "time.sleep(0.5)\n"
        "for _ in range(20):\n"
        "    s.put(f'rtsim/{run}/control/fsw', raw); time.sleep(0.1)\n"
        "s.close()\n")
    proc = subprocess.run(RTSIM + ["fly", "nominal", "--mode", "lockstep", "--no-record", "--fsw",
                                   f"{sys.executable} {fake}"], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and "protocol version" in err[0], err


def test_non_loopback_endpoint_needs_allow_remote(capsys):
    from rt_sim.cli.main import main
    assert main(["fly", "nominal", "--mode", "lockstep", "--listen", "tcp/10.1.2.3:7447"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "10.1.2.3" in err


STAND_IN_PLANT = """
import sys, time
from links.messages import ImuFrame, NavFrame, SensorFrame
from links.transport import PlantLink
from links.zenoh_config import make_config
link = PlantLink(sys.argv[1], config=make_config('plant', listen=[sys.argv[2]]))
assert link.wait_for_fsw(60) is not None
print('flying', flush=True)
k = answered = 0
while True:                                   # pad frames at 100 Hz until killed
    t = k * 10_000_000
    link.publish_sensor(SensorFrame(k, ImuFrame(t, (0.32174, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0),
                                    NavFrame(t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0,
                                             (0.0, 0.7071067811865476, 0.0, 0.7071067811865476))))
    if link.recv_command(0.01) is not None:
        answered += 1
        if answered == 10:
            print('answered', flush=True)     # the flight software is flying it
    k += 1
    time.sleep(0.01)
"""


def test_flight_software_exit_status_when_its_plant_dies(tmp_path):
    """The same, with the flight software as our own child, to read its exit status."""
    script = tmp_path / "plant.py"
    script.write_text(STAND_IN_PLANT)
    endpoint = tcp_endpoint(free_loopback_port())
    plant = subprocess.Popen([sys.executable, str(script), "standin", endpoint], cwd=ROOT,
                             stdout=subprocess.PIPE, text=True)
    fsw = subprocess.Popen([sys.executable, "-m", "flight_sw", "--run-id", "standin",
                            "--connect", endpoint], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        assert plant.stdout.readline().strip() == "flying"
        assert plant.stdout.readline().strip() == "answered"    # 10 commands came back
        assert fsw.poll() is None
        plant.kill()
        plant.wait(timeout=30)
        code = fsw.wait(timeout=EXIT_WAIT_S)       # it exits by itself (how fast: make bench)
    finally:
        for p in (plant, fsw):
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)
    assert code == 3
    err = fsw.stderr.read().strip().splitlines()
    assert len(err) == 1 and err[0].startswith("flight_sw: plant lost after frame"), err
