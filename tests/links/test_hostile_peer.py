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
from rt_sim.run.linked import fly_linked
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
        return fly_linked(scn, FlyOptions(mode="lockstep", port=port, run_id=run_id,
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
    assert rec.summary["outcome"] == "ok"
    assert np.array_equal(rec.truth, clean.truth)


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
