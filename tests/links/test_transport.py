"""links/transport.py and links/zenoh_config.py over real zenoh sessions on 127.0.0.1.

Every test opens its sessions on a fresh free loopback port, waits only with bounded
timeouts, and closes everything it opened (fixtures close in ``finally``)."""
from __future__ import annotations

import functools
import json
import os
import math
import struct
import threading
import time
import zlib

import pytest

from conftest import poll_until

from links import wire
from links.messages import (
    TELEMETRY_NAMES,
    EndReason,
    FswTelemetry,
    Hello,
    HelloStatus,
    ImuFrame,
    NavFrame,
    NozzleCommand,
    RefuseReason,
    Role,
    SensorFrame,
)
from links.transport import (FswLink, FswLinkConfig, HandshakeError, Keys, PlantLink,
                             PlantLinkConfig, check_run_id)
from links.zenoh_config import (
    DEFAULT_LEASE_MS,
    check_endpoints,
    describe,
    free_loopback_port,
    is_loopback_endpoint,
    make_config,
    tcp_endpoint,
)

WAIT = 15.0  # bound on any wait for an event: a passing wait returns at the event, so only a
#              failing one costs it; generous, for a loaded 2-core machine


def frame(k: int) -> SensorFrame:
    t = k * 10_000_000
    return SensorFrame(
        k,
        ImuFrame(t, (0.1 * k, -32.174 + 1e-9 * k, 1e-300), (1e-6 * k, -2e-6, math.pi / k if k else 0.0),
                 0.001 * k, -0.002 * k),
        NavFrame(t, (1.5 * k, -0.25, 1000.0 + k / 3.0), (10.0, 0.0, 300.0 + k), 1000.0 + k / 3.0,
                 (math.cos(0.001 * k), 0.0, math.sin(0.001 * k), 0.0)),
    )


wait_until = functools.partial(poll_until, timeout=WAIT)


@pytest.fixture
def endpoint():
    return tcp_endpoint(free_loopback_port())


@pytest.fixture(params=["queue", "channel"])
def links(request, endpoint):
    """A plant and a flight software on one fresh port, in each receive mode."""
    run_id = f"t{abs(hash(request.node.name)) % 10**8}"
    opened = []
    try:
        plant = PlantLink(run_id, listen=endpoint, recording_id="rec-1", rx=request.param)
        opened.append(plant)
        fsw = FswLink(run_id, connect=endpoint, recording_id="rec-1", rx=request.param)
        opened.append(fsw)
        yield plant, fsw
    finally:
        for link in reversed(opened):
            link.close()


# ---- zenoh_config -------------------------------------------------------------------------

def test_is_loopback_endpoint():
    assert is_loopback_endpoint("tcp/127.0.0.1:7447")
    assert is_loopback_endpoint("tcp/127.1.2.3:1")
    assert is_loopback_endpoint("tcp/[::1]:7447")
    assert is_loopback_endpoint("tcp/localhost:7447")
    assert is_loopback_endpoint("tls/127.0.0.1:7447#iface=lo")
    assert is_loopback_endpoint("unixsock-stream//tmp/rtsim.sock")
    for ep in ("tcp/0.0.0.0:7447", "tcp/[::]:0", "tcp/192.168.1.10:7447", "tcp/10.0.0.1:1",
               "tcp/example.com:7447", "tcp/127.0.0.1", "tcp/127.0.0.1:http", "127.0.0.1:7447",
               "serial//dev/ttyUSB0", "", "tcp/:7447"):
        assert not is_loopback_endpoint(ep), ep


def test_make_config_defaults():
    ep = tcp_endpoint(free_loopback_port())
    p = describe(make_config("plant", listen=[ep]))
    f = describe(make_config("fsw", connect=[ep]))
    for d in (p, f):
        assert d["mode"] == "peer"
        assert d["scouting/multicast/enabled"] is False
        assert d["scouting/gossip/enabled"] is False
        assert d["transport/unicast/lowlatency"] is True
        assert d["transport/unicast/qos/enabled"] is False
        assert d["transport/link/tx/lease"] == DEFAULT_LEASE_MS == 3000
    assert p["listen/endpoints"] == [ep] and p["connect/endpoints"] == []
    assert f["listen/endpoints"] == [] and f["connect/endpoints"] == [ep]
    assert describe(make_config("plant"))["listen/endpoints"] == ["tcp/127.0.0.1:7447"]
    assert describe(make_config(Role.FSW))["connect/endpoints"] == ["tcp/127.0.0.1:7447"]
    with pytest.raises(ValueError):
        make_config("ground")


def test_make_config_refuses_remote_endpoints():
    with pytest.raises(ValueError, match="192.0.2.7"):
        make_config("fsw", connect=["tcp/192.0.2.7:7447"])
    with pytest.raises(ValueError, match="listen"):
        make_config("plant", listen=["tcp/0.0.0.0:7447"])
    conf = make_config("fsw", connect=["tcp/192.0.2.7:7447"], allow_remote=True)  # not opened
    assert describe(conf)["connect/endpoints"] == ["tcp/192.0.2.7:7447"]
    with pytest.raises(ValueError) as exc:
        check_endpoints(["tcp/127.0.0.1:1", "tcp/[::]:0"], "listen")
    assert "\n" not in str(exc.value) and "tcp/[::]:0" in str(exc.value)


def test_make_config_user_file(tmp_path):
    ep = tcp_endpoint(free_loopback_port())
    plain = tmp_path / "fc.json5"
    plain.write_text(
        "// remote flight computer\n{\n  mode: 'peer',\n"
        f"  connect: {{ endpoints: ['{ep}'], }},\n"
        "  transport: { link: { tx: { lease: 2000 } } },  /* keep */\n}\n"
    )
    d = describe(make_config("fsw", user_config_path=plain))
    assert d["scouting/multicast/enabled"] is False      # forced off: the file is silent
    assert d["scouting/gossip/enabled"] is False
    assert d["listen/endpoints"] == []                   # never the all-interfaces default
    assert d["connect/endpoints"] == [ep]
    assert d["transport/link/tx/lease"] == 2000          # the file wins over our default
    assert d["transport/unicast/lowlatency"] is True

    explicit = tmp_path / "mc.json5"
    explicit.write_text(json.dumps({"scouting": {"multicast": {"enabled": True}},
                                    "connect": {"endpoints": [ep]}}))
    d = describe(make_config("fsw", user_config_path=explicit))
    assert d["scouting/multicast/enabled"] is True       # set explicitly: kept

    remote = tmp_path / "remote.json5"
    remote.write_text('{ connect: { endpoints: ["tcp/198.51.100.4:7447"] } }')
    with pytest.raises(ValueError, match="198.51.100.4"):
        make_config("fsw", user_config_path=remote)
    d = describe(make_config("fsw", user_config_path=remote, allow_remote=True))
    assert d["connect/endpoints"] == ["tcp/198.51.100.4:7447"]
    # An explicit argument beats the file.
    d = describe(make_config("fsw", connect=[ep], user_config_path=remote))
    assert d["connect/endpoints"] == [ep]

    broken = tmp_path / "broken.json5"
    broken.write_text("{ mode: ")
    with pytest.raises(ValueError):
        make_config("fsw", user_config_path=broken)


def test_run_id_validation():
    assert check_run_id("run-1_a.b") == "run-1_a.b"
    for bad in ("", "a/b", "a*", "x" * 33, "sp ace", "$x"):
        with pytest.raises(ValueError):
            check_run_id(bad)


# ---- transport ----------------------------------------------------------------------------

def test_hello_handshake(links):
    plant, fsw = links
    reply = fsw.hello(timeout_s=WAIT)
    assert reply.status == HelloStatus.ACCEPTED and reply.role == Role.PLANT
    assert reply.frame_period_ns == 10_000_000 and reply.command_delay_ns == 5_000_000
    assert reply.run_id == plant.run_id and reply.proto_version == wire.PROTOCOL_VERSION
    got = plant.wait_for_fsw(WAIT)  # hello accepted and the fsw's token seen
    assert got is not None and got.role == Role.FSW and got.recording_id == "rec-1"
    assert plant.fsw_alive and fsw.plant_alive
    assert sum(plant.dropped.values()) == 0 and sum(fsw.dropped.values()) == 0


def test_hello_refused_timing_and_foreign_version(endpoint):
    run = "refuse"
    with PlantLink(run, listen=endpoint) as plant, \
            FswLink(run, connect=endpoint, expect_frame_period_ns=20_000_000) as fsw:
        with pytest.raises(HandshakeError, match="TIMING") as exc:
            fsw.hello(timeout_s=WAIT)
        assert exc.value.reply.reason == RefuseReason.TIMING
        assert plant.fsw_hello is None and plant.refused_hellos >= 1
        # A hello framed in the next protocol version: the plant answers REFUSED/VERSION in
        # its own.
        body = bytearray(wire.encode_hello(Hello(role=Role.FSW, software="next", run_id=run,
                                                 seq=50))[:-4])
        struct.pack_into("<H", body, 4, wire.PROTOCOL_VERSION + 1)
        fsw.session.put(fsw.keys.control_fsw, bytes(body) + struct.pack("<I", zlib.crc32(body)))
        answers = []

        def got_version_refusal():
            m = fsw.poll_control()
            if m is not None:
                answers.append(m)
            return any(isinstance(a, Hello) and a.reason == RefuseReason.VERSION
                       and a.seq == 50 for a in answers)

        assert wait_until(got_version_refusal)
        assert plant.control_decoder.dropped["bad_version"] == 1


def test_200_frames_round_trip(links):
    plant, fsw = links
    fsw.hello(timeout_s=WAIT)
    assert plant.wait_for_fsw(WAIT)
    for k in range(200):
        f = frame(k)
        plant.publish_sensor(f)
        s = fsw.recv_sensor(timeout_s=WAIT)
        assert s == f  # bit-exact: dataclass equality of the floats themselves
        fsw.send_command(NozzleCommand(s.seq, s.t_ns, 0.001 * k, -0.0005 * k))
        c = plant.recv_command(timeout_s=WAIT)
        assert c == NozzleCommand(k, k * 10_000_000, 0.001 * k, -0.0005 * k)
    assert plant.poll_command() is None and fsw.poll_sensor() is None
    assert fsw.decoder.accepted == 200 and plant.decoder.accepted == 200
    assert sum(plant.dropped.values()) == 0 and sum(fsw.dropped.values()) == 0


def test_recv_timeout_is_bounded_and_close_unblocks(links):
    plant, fsw = links
    # nothing sent: each wait returns None (that it returns at all is the bound; a wait that
    # hung would trip the test's timeout), and it waited its timeout, not less
    t0 = time.perf_counter()
    assert plant.recv_command(timeout_s=0.05) is None
    assert time.perf_counter() - t0 >= 0.04     # waited (about) its timeout
    assert fsw.recv_sensor(timeout_s=0.05) is None
    assert plant.recv_command(timeout_s=0.0) is None and plant.poll_command() is None
    out = []
    th = threading.Thread(target=lambda: out.append(fsw.recv_sensor(timeout_s=None)))
    th.start()
    time.sleep(0.1)
    fsw.close()
    th.join(WAIT)
    assert not th.is_alive() and out == [None]
    fsw.close()  # idempotent


def test_queue_overflow_drops_oldest(endpoint):
    with PlantLink("ovf", listen=endpoint, command_capacity=8) as plant, \
            FswLink("ovf", connect=endpoint) as fsw:
        fsw.hello(timeout_s=WAIT)
        for k in range(20):
            fsw.send_command(NozzleCommand(k, k * 10_000_000, 0.0, 0.0))
        assert wait_until(lambda: plant.overflow == 12)
        got = []
        while (c := plant.poll_command()) is not None:
            got.append(c.seq)
        assert got == list(range(12, 20))  # the newest 8, in order


def test_an_end_is_configured_by_one_object_or_its_fields(endpoint):
    """PlantLinkConfig / FswLinkConfig: one object for an end's settings; keywords are its
    fields (over the object when both are given); a field neither has is a TypeError naming
    the configuration."""
    plant_cfg = PlantLinkConfig(listen=endpoint, command_capacity=8, software="cfg-plant")
    fsw_cfg = FswLinkConfig(connect=endpoint, software="cfg-fsw")
    with PlantLink("cfg", plant_cfg, telemetry_capacity=4) as plant, \
            FswLink("cfg", fsw_cfg) as fsw:
        assert plant.settings == PlantLinkConfig(listen=endpoint, command_capacity=8,
                                                 software="cfg-plant", telemetry_capacity=4)
        assert plant.telemetry_capacity == 4 and plant.capacity == 8
        assert fsw.hello(timeout_s=WAIT).software == "cfg-plant"
        assert plant.fsw_hello.software == "cfg-fsw"
    with pytest.raises(TypeError, match="PlantLinkConfig.*capacity_of_commands"):
        PlantLink("cfg", listen=endpoint, capacity_of_commands=8)
    with pytest.raises(TypeError, match="FswLinkConfig expected"):
        FswLink("cfg", plant_cfg)


def test_rx_mode_validated(endpoint):
    with pytest.raises(ValueError, match="rx"):
        PlantLink("bad", listen=endpoint, rx="callback")


def test_liveliness_loss_detected(endpoint):
    lost = threading.Event()
    plant = PlantLink("live", listen=endpoint, on_fsw_lost=lost.set)
    fsw = None
    try:
        fsw = FswLink("live", connect=endpoint)
        assert plant.wait_fsw_alive(WAIT) and fsw.wait_plant_alive(WAIT)
        fsw.close()
        assert lost.wait(WAIT)                     # the event, once (how fast: make bench)
        assert not plant.fsw_alive and plant.peer_lost_count == 1
        # A new flight software comes back: seen alive again.
        fsw = FswLink("live", connect=endpoint)
        assert plant.wait_fsw_alive(WAIT)
        plant_lost = threading.Event()
        fsw.on_peer_lost = plant_lost.set
        plant.close()
        assert plant_lost.wait(WAIT) and not fsw.plant_alive
    finally:
        plant.close()
        if fsw is not None:
            fsw.close()


def test_a_runs_drop_counters_end_with_its_flight_software(endpoint):
    """What a peer sends after the flight software's session ended (a holder of the credential
    taking the freed session) is counted by the link but not as the run's."""
    plant = PlantLink("cnt", listen=endpoint)
    fsw = later = None
    try:
        fsw = FswLink("cnt", connect=endpoint)
        assert plant.wait_fsw_alive(WAIT)
        fsw.session.put(plant.keys.control_fsw, b"junk")       # decoded on arrival
        assert wait_until(lambda: plant.total_dropped == 1)
        assert plant.dropped_while_peer_connected()["short"] == 1      # live while connected
        fsw.close()
        assert wait_until(lambda: not plant.fsw_alive)
        later = FswLink("cnt", connect=endpoint)
        assert plant.wait_fsw_alive(WAIT)
        later.session.put(plant.keys.control_fsw, b"more junk")
        assert wait_until(lambda: plant.total_dropped == 2)
        assert plant.dropped["short"] == 2
        assert plant.dropped_while_peer_connected()["short"] == 1
    finally:
        for link in (later, fsw, plant):
            if link is not None:
                link.close()


def test_malformed_frames_counted_not_raised(links):
    plant, fsw = links
    fsw.hello(timeout_s=WAIT)
    keys = plant.keys
    good = wire.encode_sensor(frame(1))
    bad_crc = bytearray(good)
    bad_crc[40] ^= 0xFF
    junk = [b"", b"hello world", b"XTSM" + good[4:], bytes(bad_crc), good + b"!", good[:100]]
    for j in junk:
        plant.session.put(keys.sensors, j)
    plant.publish_sensor(frame(1))
    plant.publish_sensor(frame(1))   # duplicate
    plant.publish_sensor(frame(0))   # stale
    plant.publish_sensor(frame(2))   # sentinel
    assert fsw.recv_sensor(timeout_s=WAIT) == frame(1)
    assert fsw.recv_sensor(timeout_s=WAIT) == frame(2)
    d = fsw.decoder.dropped
    assert d["short"] == 3 and d["bad_magic"] == 1 and d["bad_crc"] == 1 and d["long"] == 1
    assert d["duplicate"] == 1 and d["stale"] == 1
    # And a NaN command put directly on the command key never reaches the plant.
    nan = wire.encode_command(NozzleCommand(5, 50_000_000, math.nan, 0.0), check_finite=False)
    fsw.session.put(keys.command, nan)
    fsw.session.put(keys.command, b"\x00" * 60)
    fsw.send_command(NozzleCommand(6, 60_000_000, 0.01, 0.02))
    assert plant.recv_command(timeout_s=WAIT) == NozzleCommand(6, 60_000_000, 0.01, 0.02)
    assert plant.decoder.dropped["non_finite"] == 1 and plant.decoder.dropped["bad_magic"] == 1
    with pytest.raises(ValueError):
        fsw.send_command(NozzleCommand(7, 70_000_000, math.inf, 0.0))
    # Junk on the control key too.
    fsw.session.put(keys.control_fsw, b"garbage")
    assert wait_until(lambda: plant.control_decoder.dropped["short"] == 1)


def test_end_of_run_and_heartbeat(links):
    plant, fsw = links
    fsw.hello(timeout_s=WAIT)
    fsw.send_heartbeat(t_ns=0)
    assert wait_until(lambda: plant.peer_heartbeat is not None)
    assert plant.peer_heartbeat.role == Role.FSW
    plant.send_end_of_run(EndReason.BURNOUT, t_ns=60_000_000_000, last_seq=6000,
                          detail="burnout")
    e = fsw.wait_end_of_run(WAIT)
    assert e is not None and e.reason == EndReason.BURNOUT and e.last_seq == 6000
    assert e.role == Role.PLANT and e.detail == "burnout" and e.t_ns == 60_000_000_000


def test_two_run_ids_do_not_see_each_other(endpoint):
    opened = []
    try:
        plant_a = PlantLink("run-a", listen=endpoint)
        opened.append(plant_a)
        fsw_a = FswLink("run-a", connect=endpoint)
        opened.append(fsw_a)
        fsw_b = FswLink("run-b", connect=endpoint)
        opened.append(fsw_b)
        fsw_a.hello(timeout_s=WAIT)
        assert fsw_a.plant_alive
        with pytest.raises(HandshakeError):
            fsw_b.hello(timeout_s=0.5)  # no plant on run-b
        assert not fsw_b.plant_alive
        for k in range(5):
            plant_a.publish_sensor(frame(k))
        for k in range(5):
            assert fsw_a.recv_sensor(timeout_s=WAIT) == frame(k)
        assert fsw_b.recv_sensor(timeout_s=0.2) is None
        assert fsw_b.decoder.accepted == 0 and sum(fsw_b.dropped.values()) == 0
        fsw_b.send_command(NozzleCommand(0, 0, 0.1, 0.1))
        assert plant_a.recv_command(timeout_s=0.2) is None
        assert plant_a.fsw_hello.run_id == "run-a"
        # Keys differ only by the run id.
        assert Keys.for_run("run-a").sensors == "rtsim/run-a/sensors"
        assert Keys.for_run("run-a").telemetry == "rtsim/run-a/telemetry"
    finally:
        for link in reversed(opened):
            link.close()


def tlm(k: int, **over) -> FswTelemetry:
    d = {name: 0.001 * k + i for i, name in enumerate(TELEMETRY_NAMES)}
    d["gamma_cmd_rad"] = math.nan if k < 50 else 0.5   # not available before "steering"
    del d["kb"]                                         # never available: NaN
    d.update(over)
    return FswTelemetry.from_dict(k, k * 10_000_000, d)


def drain_n(plant: PlantLink, n: int, timeout: float = WAIT) -> list[FswTelemetry]:
    got: list[FswTelemetry] = []
    deadline = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < deadline:
        got += plant.drain_telemetry(timeout_s=max(0.0, deadline - time.monotonic()))
    return got


def test_100_telemetry_frames_drained_in_order(links):
    plant, fsw = links
    fsw.hello(timeout_s=WAIT)
    assert plant.wait_for_fsw(WAIT)
    assert plant.poll_telemetry() is None and plant.drain_telemetry() == []
    sent = [tlm(k) for k in range(100)]
    for t in sent:
        fsw.send_telemetry(t)
    got = drain_n(plant, 100)
    assert [t.seq for t in got] == list(range(100))
    assert got == sent  # values bit for bit, NaN included (canonical NaN decodes to math.nan)
    assert all(math.isnan(t["kb"]) for t in got)
    assert plant.telemetry_decoder.accepted == 100 and plant.telemetry_overflow == 0
    assert plant.drain_telemetry() == [] and plant.poll_telemetry() is None
    # Telemetry does not touch the command path, and nothing was dropped anywhere.
    assert plant.poll_command() is None and plant.decoder.accepted == 0
    assert sum(plant.dropped.values()) == 0 and sum(fsw.dropped.values()) == 0


def test_telemetry_poll_drops_and_bounded_waits(links):
    plant, fsw = links
    fsw.hello(timeout_s=WAIT)
    assert plant.wait_for_fsw(WAIT)
    t0 = time.perf_counter()
    assert plant.drain_telemetry(timeout_s=0.05) == []
    assert time.perf_counter() - t0 >= 0.04     # waited (about) its timeout
    key = plant.keys.telemetry
    good = wire.encode_telemetry(tlm(3))
    bad_crc = bytearray(good)
    bad_crc[60] ^= 0xFF
    inf = wire.encode_telemetry(tlm(4, q1_psf=math.inf), check_finite=False)
    for raw in (bytes(bad_crc), good[:100], inf):
        fsw.session.put(key, raw)
    fsw.send_telemetry(tlm(3))
    fsw.send_telemetry(tlm(3))   # duplicate
    fsw.send_telemetry(tlm(2))   # stale
    fsw.send_telemetry(tlm(5))   # sentinel
    got = drain_n(plant, 2)
    assert [t.seq for t in got] == [3, 5]
    d = plant.telemetry_decoder.dropped
    assert d["bad_crc"] == 1 and d["short"] == 1 and d["non_finite"] == 1
    assert d["duplicate"] == 1 and d["stale"] == 1
    total = plant.dropped
    assert total["bad_crc"] == 1 and total["non_finite"] == 1 and total["stale"] == 1
    assert plant.decoder.total_dropped == 0     # the command path saw none of it
    with pytest.raises(ValueError):
        fsw.send_telemetry(tlm(6, kc=-math.inf))
    fsw.send_telemetry(tlm(7))
    assert wait_until(lambda: (t := plant.poll_telemetry()) is not None and t.seq == 7)
    # close() unblocks a drain waiting without a bound.
    out = []
    th = threading.Thread(target=lambda: out.append(plant.drain_telemetry(timeout_s=None)))
    th.start()
    time.sleep(0.1)
    plant.close()
    th.join(WAIT)
    assert not th.is_alive() and out == [[]]
    assert plant.drain_telemetry(timeout_s=1.0) == []  # closed: at once


def test_telemetry_queue_overflow_drops_oldest(endpoint):
    with PlantLink("tovf", listen=endpoint, telemetry_capacity=8) as plant, \
            FswLink("tovf", connect=endpoint) as fsw:
        fsw.hello(timeout_s=WAIT)
        for k in range(20):
            fsw.send_telemetry(tlm(k))
        assert wait_until(lambda: plant.telemetry_overflow == 12)
        assert [t.seq for t in plant.drain_telemetry()] == list(range(12, 20))


def _own_listening_sockets() -> list[tuple[str, int]]:
    """(ip hex, port) of every TCP socket in LISTEN state owned by this process (Linux)."""
    import os
    from links.procfs import socket_inodes
    inodes = socket_inodes([os.getpid()])
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as fh:
            for line in fh.readlines()[1:]:
                cols = line.split()
                local, state, inode = cols[1], cols[3], cols[9]
                if state == "0A" and inode in inodes:
                    ip, port = local.split(":")
                    out.append((ip, int(port, 16)))
    return out


@pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="needs Linux /proc")
def test_sessions_listen_on_loopback_only(endpoint):
    before = set(_own_listening_sockets())
    port = int(endpoint.rsplit(":", 1)[1])
    with PlantLink("lo-only", listen=endpoint) as plant, \
            FswLink("lo-only", connect=endpoint) as fsw:
        assert fsw.hello(timeout_s=WAIT) and plant.wait_for_fsw(WAIT)
        new = set(_own_listening_sockets()) - before
    # Exactly one new listener: the plant's, on 127.0.0.1 (hex 0100007F); the flight
    # software listens nowhere, and nothing listens on a wildcard address.
    assert new == {("0100007F", port)}
    assert set(_own_listening_sockets()) - before == set()  # closed again
