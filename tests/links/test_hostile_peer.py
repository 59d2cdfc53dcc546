"""What stands behind the closed door (tests/links/test_closed_door.py): a hostile third peer
that got in, on 127.0.0.1, the door held open for it (``--no-auth``, more than one session;
every peer bounded in count and time).

* Frames typed by key: a CRC-valid frame of another message type on a key is dropped and
  counted as ``wrong_type``, never decoded as what it is not; every other type sent on the
  command, telemetry and control keys, with the seq the plant waits for, changes nothing in a
  lockstep flight.
* Sequence rules a peer cannot poison: a forged SENSOR seq far ahead is ``future`` at the
  flight software, and the real frames still get through.
* One flight software per run: a hello in mid-flight is refused BUSY.
* Evidence of a second writer, whatever the door (PROTOCOL.md section 2, "What the plant
  sees"): a foreign HELLO, a second different COMMAND for a seq, a frame on the plant's own
  keys from another session: counted, and a fault (never ``ok``); the flight itself flies on.
* A second ``alive/fsw`` token cannot hide the flight software's death: its session's end
  is seen.
"""
from __future__ import annotations

import threading
import time

import numpy as np
import zenoh

from links import wire
from links.messages import (EndOfRun, FswTelemetry, Heartbeat, Hello, ImuFrame, NavFrame,
                            NozzleCommand, Role, SensorFrame, TELEMETRY_NAMES)
from links.wire import Decoder, MsgType
from links.zenoh_config import free_loopback_port, make_config, tcp_endpoint
from rt_sim.run.flight import fly_batch
from rt_sim.api import fly_scenario
from rt_sim.run.options import FlyOptions
from rt_sim.scenario import load_scenario


def _frames(seq: int) -> dict[MsgType, bytes]:
    """One CRC-valid frame of every type, stamped ``seq`` (and its frame time, within i64)."""
    t = min(seq, 2**30) * 10_000_000
    sensor = SensorFrame(seq, ImuFrame(t, (0.3, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, 0.0),
                         NavFrame(t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, (1.0, 0.0, 0.0, 0.0)))
    return {
        MsgType.SENSOR: wire.encode_sensor(sensor),
        MsgType.COMMAND: wire.encode_command(NozzleCommand(seq, t, 0.05, -0.05)),
        MsgType.HELLO: wire.encode_hello(Hello(role=Role.FSW, software="x", run_id="x",
                                               seq=seq)),
        MsgType.HEARTBEAT: wire.encode_heartbeat(Heartbeat(seq, t, Role.FSW)),
        MsgType.END_OF_RUN: wire.encode_end_of_run(EndOfRun(seq, t, Role.FSW, 1, seq)),
        MsgType.TELEMETRY: wire.encode_telemetry(
            FswTelemetry(seq, t, tuple(0.0 for _ in TELEMETRY_NAMES))),
    }


def test_a_decoder_takes_only_its_keys_types():
    frames = _frames(7)
    for accepted in MsgType:
        d = Decoder(seq_check=False, accept={accepted})
        for t, raw in frames.items():
            got = d.decode(raw)
            assert (got is not None) == (t == accepted), (accepted, t)
        assert d.dropped["wrong_type"] == len(MsgType) - 1
        assert d.last_drop[0] == "wrong_type" or d.accepted == 1


# key -> the types that do not belong there (the plant's inputs)
HOSTILE = {"command": [t for t in MsgType if t != MsgType.COMMAND],
           "telemetry": [t for t in MsgType if t != MsgType.TELEMETRY],
           "control/fsw": [MsgType.SENSOR, MsgType.COMMAND, MsgType.TELEMETRY]}


def _hostile_peer(run_id: str, endpoint: str, stop: threading.Event, sent: list) -> None:
    """Follow the plant's sensor seq and send, whenever it moved on, every wrong type on every
    key of the plant's with the seq it waits for next: bounded (at most 200 rounds, 60 s)."""
    s = zenoh.open(make_config("fsw", connect=[endpoint]))
    seen = {"seq": None}

    def on_sensor(sample):
        h = wire.peek_header(sample.payload.to_bytes())
        if h is not None:
            seen["seq"] = h[3]
    sub = s.declare_subscriber(f"rtsim/{run_id}/sensors", on_sensor)
    pubs = {k: s.declare_publisher(f"rtsim/{run_id}/{k}") for k in HOSTILE}
    deadline = time.monotonic() + 60.0
    rounds, last = 0, None
    try:
        while not stop.is_set() and time.monotonic() < deadline and rounds < 200:
            seq = seen["seq"]
            if seq is None or seq == last:
                time.sleep(0.001)
                continue
            last = seq
            frames = _frames(seq + 1)            # the seq the plant will wait for next
            for key, types in HOSTILE.items():
                for t in types:
                    pubs[key].put(frames[t])
                    sent.append((key, t))
            rounds += 1
    finally:
        sub.undeclare()
        s.close()


def _fly_beside(scn, run_id: str, peer_fn, out: list, open_door: dict):
    """A lockstep flight, door held open, with ``peer_fn(run_id, endpoint, stop, out)``
    running beside it as a third peer on the plant's endpoint; the peer is stopped and joined
    after the flight."""
    port = free_loopback_port()
    stop = threading.Event()
    peer = threading.Thread(target=peer_fn, args=(run_id, tcp_endpoint(port), stop, out),
                            daemon=True)
    peer.start()
    try:
        return fly_scenario(scn, FlyOptions(mode="lockstep", port=port, run_id=run_id,
                                          no_record=True, **open_door))
    finally:
        stop.set()
        peer.join(70)


def test_a_hostile_peer_sending_other_types_on_the_plants_keys_changes_nothing(open_door):
    scn = load_scenario("nominal", ["run.stop_s=20.0"])
    clean = fly_batch(scn)
    sent: list = []
    rec = _fly_beside(scn, "wrongtype", _hostile_peer, sent, open_door)
    s = rec.summary
    assert len(sent) >= 10 * sum(len(v) for v in HOSTILE.values()), len(sent)
    assert s["outcome"] == "ok" and "fault" not in s, s
    assert np.array_equal(rec.truth, clean.truth)
    assert np.array_equal(rec.nozzle_cmd, clean.nozzle_cmd)
    assert s["dropped_frames"].get("wrong_type", 0) > 0, s["dropped_frames"]


def _mid_flight_hello(run_id: str, endpoint: str, stop: threading.Event, answers: list) -> None:
    """Once sensor frames flow, say hello as a second flight software (bounded: 20 hellos,
    60 s) and collect the plant's answers to it."""
    s = zenoh.open(make_config("fsw", connect=[endpoint]))
    flowing = threading.Event()
    dec = Decoder(seq_check=False, accept={MsgType.HELLO})

    def on_answer(sample):
        msg = dec.decode(sample.payload.to_bytes())
        if msg is not None and msg.seq >= 1000:          # answers to our hellos only
            answers.append(msg)
    subs = [s.declare_subscriber(f"rtsim/{run_id}/sensors", lambda _s: flowing.set()),
            s.declare_subscriber(f"rtsim/{run_id}/control/plant", on_answer)]
    try:
        if flowing.wait(60.0):
            for i in range(20):
                if stop.is_set() or answers:
                    break
                s.put(f"rtsim/{run_id}/control/fsw", wire.encode_hello(
                    Hello(role=Role.FSW, software="intruder", run_id=run_id, seq=1000 + i)))
                time.sleep(0.05)
    finally:
        for sub in subs:
            sub.undeclare()
        s.close()


def test_a_second_hello_mid_flight_is_refused_busy_and_changes_nothing(open_door):
    from links.messages import HelloStatus, RefuseReason
    scn = load_scenario("nominal", ["run.stop_s=30.0"])
    clean = fly_batch(scn)
    answers: list = []
    rec = _fly_beside(scn, "busyrun", _mid_flight_hello, answers, open_door)
    assert answers, "the plant did not answer the second hello"
    assert all(a.status == HelloStatus.REFUSED and a.reason == RefuseReason.BUSY for a in answers)
    s = rec.summary
    assert s["outcome"] == "fault" and s["second_writer"].get("foreign_hellos", 0) >= 1, dict(s)
    assert s["fault"]["reason"].startswith("second writer on the link"), s["fault"]
    assert s["fault"]["policy"] == "none"
    assert np.array_equal(rec.truth, clean.truth)     # evidence is recorded, not acted on
    assert s["door"] and any("--no-auth" in n for n in s["door"]), s.get("door")


def test_a_forged_sensor_seq_far_ahead_does_not_lock_the_real_frames_out():
    """A peer publishing SENSOR seq 2^64-1 on the run's sensors key before and between the
    plant's frames: the flight software's link drops it as ``future`` and accepts 0..n."""
    from links.transport import FswLink, PlantLink
    endpoint = tcp_endpoint(free_loopback_port())
    with PlantLink("forged", listen=endpoint) as plant, \
            FswLink("forged", connect=endpoint) as fsw:
        fsw.hello(timeout_s=10.0)
        assert plant.wait_for_fsw(10.0) is not None
        forged = _frames(2**64 - 1)[MsgType.SENSOR]
        got = []
        for k in range(20):
            plant.session.put(plant.keys.sensors, forged)
            plant.publish_sensor(SensorFrame(k, ImuFrame(k * 10_000_000, (0.3, 0.0, 0.0),
                                                         (0.0, 0.0, 0.0), 0.0, 0.0),
                                             NavFrame(k * 10_000_000, (0.0, 0.0, 0.0),
                                                      (0.0, 0.0, 0.0), 0.0, (1.0, 0.0, 0.0, 0.0))))
            frame = fsw.recv_sensor(5.0)
            while frame is not None and frame.seq != k:
                frame = fsw.recv_sensor(5.0)
            got.append(None if frame is None else frame.seq)
        assert got == list(range(20))
        assert fsw.decoder.dropped["future"] >= 19 and fsw.decoder.dropped["stale"] == 0


def _forger(run_id: str, endpoint: str, stop: threading.Event, out: list,
            what: str = "command") -> None:
    """Follow the plant's sensor seq and, each time it moves on, race the flight software
    (``what`` = "command": a COMMAND for that seq, other deflections) or forge the plant
    ("plant": a SENSOR frame of that seq and a plant END_OF_RUN). Bounded: 100 rounds, 60 s."""
    s = zenoh.open(make_config("fsw", connect=[endpoint]))
    seen = {"seq": None}

    def on_sensor(sample):
        h = wire.peek_header(sample.payload.to_bytes())
        if h is not None:
            seen["seq"] = h[3]
    sub = s.declare_subscriber(f"rtsim/{run_id}/sensors", on_sensor)
    deadline = time.monotonic() + 60.0
    last = None
    try:
        while not stop.is_set() and time.monotonic() < deadline and len(out) < 100:
            seq = seen["seq"]
            if seq is None or seq == last:
                time.sleep(0.0005)
                continue
            last = seq
            f = _frames(seq)
            if what == "command":
                s.put(f"rtsim/{run_id}/command", f[MsgType.COMMAND])
            else:
                s.put(f"rtsim/{run_id}/sensors", f[MsgType.SENSOR])
                s.put(f"rtsim/{run_id}/control/plant", wire.encode_end_of_run(
                    EndOfRun(seq, 0, Role.PLANT, 1, seq)))
            out.append(seq)
    finally:
        sub.undeclare()
        s.close()


def test_forged_commands_for_the_current_seq_are_a_fault(open_door):
    """The race the open door allows (--no-auth with a second session): a forged COMMAND
    for the seq the plant waits for. Whichever of the two answers wins, the other is a second,
    different COMMAND for that seq: counted, and a fault."""
    scn = load_scenario("nominal", ["run.stop_s=10.0"])
    sent: list = []
    rec = _fly_beside(scn, "forgecmd", _forger, sent, open_door)
    s = rec.summary
    assert len(sent) >= 10, len(sent)
    assert s["outcome"] == "fault", dict(s)
    assert s["second_writer"]["conflicting_commands"] >= 1, s["second_writer"]
    assert s["fault"]["reason"].startswith("second writer on the link"), s["fault"]


def test_forged_plant_frames_are_a_fault(open_door):
    """SENSOR frames and a plant END_OF_RUN from another session (what a client-mode flight
    software would be forwarded): the plant sees them on its own keys, and faults."""
    import functools
    scn = load_scenario("nominal", ["run.stop_s=10.0"])
    sent: list = []
    rec = _fly_beside(scn, "forgeplant", functools.partial(_forger, what="plant"), sent,
                      open_door)
    s = rec.summary
    assert sent and s["outcome"] == "fault", dict(s)
    assert s["second_writer"]["forged_plant_frames"] >= 1, s["second_writer"]


def _token_holder(run_id: str, endpoint: str, stop: threading.Event, out: list) -> None:
    """A second peer holding an ``alive/fsw`` token of its own (bounded: 60 s)."""
    s = zenoh.open(make_config("fsw", connect=[endpoint]))
    token = s.liveliness().declare_token(f"rtsim/{run_id}/alive/fsw")
    out.append(1)
    try:
        stop.wait(60.0)
    finally:
        token.undeclare()
        s.close()


def test_a_second_token_cannot_hide_the_flight_softwares_death_behind_an_open_door(open_door):
    """The flight software is killed at 2.0 s while a second peer holds an ``alive/fsw``
    token (zenoh merges the two: no liveliness DELETE comes). Its session's end is seen: the
    fault is at the kill's frame, not after the 10 s lockstep timeout."""
    kill_frame = 200
    scn = load_scenario("nominal", ["fault.kill_fsw_at_s=2.0", "fault.fsw_loss=center",
                                    "run.stop_s=3.0"])
    out: list = []
    rec = _fly_beside(scn, "token2", _token_holder, out, open_door)
    fault = rec.summary["fault"]
    assert out and fault["frame"] <= kill_frame + 3, fault
    # the holder's token kept liveliness up: the session's end is what showed the death
    assert "session closed" in fault["reason"] or "liveliness" in fault["reason"], fault
    assert any("sessions at frame 0" in n for n in rec.summary["door"]), rec.summary["door"]
    assert rec.summary["outcome"] == "fault"
    assert np.all(rec.nozzle_cmd[kill_frame + 3:] == 0.0)


def test_a_client_mode_flight_software_forwarded_forged_sensor_frames_says_so(open_door,
                                                                              tmp_path):
    """Behind an open door, a client-mode flight software is forwarded a second peer's SENSOR
    frames (the plant routes for a client). The plant sees them on its own key and faults;
    the flight software, seeing a seq twice, ends with exit status 6 (PROTOCOL.md section 9)
    instead of 0, which is a fault of the flight too. (The forged END_OF_RUN it is forwarded
    as well may end it early: what section 2 says does not hold for a client behind an open
    door.)"""
    import functools
    import sys
    client = tmp_path / "client.json5"
    client.write_text('{mode: "client"}\n')
    fsw = f"{sys.executable} -m flight_sw --zenoh-config {client}"
    scn = load_scenario("nominal", ["run.stop_s=5.0"])
    sent: list = []
    port = free_loopback_port()
    stop = threading.Event()
    peer = threading.Thread(target=functools.partial(_forger, what="plant"), daemon=True,
                            args=("clientfsw", tcp_endpoint(port), stop, sent))
    peer.start()
    try:
        rec = fly_scenario(scn, FlyOptions(mode="lockstep", port=port, run_id="clientfsw",
                                         no_record=True, fsw=fsw, **open_door))
    finally:
        stop.set()
        peer.join(70)
    s = rec.summary
    assert sent and s["outcome"] == "fault", dict(s)
    assert s["second_writer"]["forged_plant_frames"] >= 1, s["second_writer"]
    # each forged SENSOR repeats a seq the plant sends too, whichever comes first: the flight
    # software ends (the forged END_OF_RUN may end it early) with 6, never 0
    assert s["fsw_exit_status"] == 6, s
