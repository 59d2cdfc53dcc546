"""links/wire.py: round trips, every drop reason counted (never raised), fuzzing."""
from __future__ import annotations

import math
import random
import struct
import zlib

import pytest

from links import wire
from links.messages import (
    TELEMETRY_NAMES,
    EndOfRun,
    EndReason,
    FswTelemetry,
    Heartbeat,
    Hello,
    HelloStatus,
    ImuFrame,
    LinkState,
    NavFrame,
    NozzleCommand,
    RefuseReason,
    Role,
    SensorFrame,
)
from links.wire import Decoder, MsgType


def sensor(seq: int = 3, t_ns: int | None = None) -> SensorFrame:
    t = seq * 10_000_000 if t_ns is None else t_ns
    return SensorFrame(
        seq=seq,
        imu=ImuFrame(t, (0.1 + 1e-17, -32.174, 3.0e-300), (1e-9, -2.5e-3, math.pi),
                     0.0123456789, -0.0987654321),
        nav=NavFrame(t, (12345.678, -0.001, 98765.4321), (1500.25, -3.5, 2999.999),
                     98765.4321, (math.sqrt(0.5), 0.0, -math.sqrt(0.5), 1e-12)),
    )


def command(seq: int = 3, pitch: float = 0.0125, yaw: float = -0.0075) -> NozzleCommand:
    return NozzleCommand(seq=seq, t_ns=seq * 10_000_000, pitch_rad=pitch, yaw_rad=yaw)


def hello() -> Hello:
    return Hello(role=Role.FSW, software="rtsim-fsw 0.1.0 \u00e9", run_id="run-42",
                 recording_id="0192f0c4-8d4e-7c1b-9a7e-3f7d2b1c5a60",
                 status=HelloStatus.REQUEST, reason=RefuseReason.NONE, proto_version=1,
                 capabilities=0x5, frame_period_ns=10_000_000, command_delay_ns=5_000_000,
                 seq=7, t_ns=-1)


def heartbeat() -> Heartbeat:
    return Heartbeat(seq=9, t_ns=123_000_000, role=Role.PLANT, state=LinkState.RUNNING,
                     mono_ns=987_654_321_000)


def end_of_run() -> EndOfRun:
    return EndOfRun(seq=1, t_ns=60_000_000_000, role=Role.PLANT, reason=EndReason.BURNOUT,
                    last_seq=6000, detail="motor burnout at t=60.0 s")


def telemetry(seq: int = 3, **over) -> FswTelemetry:
    """Some values, some NaN (not available), some extreme but finite."""
    d = {name: (i + 1) * 0.125 - 1.0 for i, name in enumerate(TELEMETRY_NAMES)}
    d.update(phase=2.0, gamma_cmd_rad=math.nan, kc=-0.0, q1_psf=1.7976931348623157e308,
             q2_psf=5e-324)
    del d["gamma_sim_b_rad"]            # missing -> NaN
    d.update(over)
    return FswTelemetry.from_dict(seq, seq * 10_000_000, d)


ALL = [sensor(), command(), hello(), heartbeat(), end_of_run(), telemetry()]


def bits(x: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def floats_of(obj):
    out = []
    if isinstance(obj, float):
        return [obj]
    if isinstance(obj, tuple):
        for v in obj:
            out += floats_of(v)
        return out
    for name in getattr(obj, "__slots__", ()):
        out += floats_of(getattr(obj, name))
    return out


@pytest.mark.parametrize("msg", ALL, ids=lambda m: type(m).__name__)
def test_round_trip_bit_exact(msg):
    buf = wire.encode(msg)
    d = Decoder()
    out = d.decode(buf)
    assert out == msg
    assert type(out) is type(msg)
    assert [bits(x) for x in floats_of(out)] == [bits(x) for x in floats_of(msg)]
    assert d.accepted == 1 and d.total_dropped == 0


def test_special_floats_bit_exact_in_sensor():
    # Finite extremes and signed zeros survive bit for bit.
    vals = (-0.0, 5e-324, 1.7976931348623157e308)
    f = SensorFrame(1, ImuFrame(5, vals, vals, -0.0, 5e-324),
                    NavFrame(5, vals, vals, -1.7976931348623157e308, (-0.0, 0.0, 1.0, -1.0)))
    out = Decoder().decode(wire.encode_sensor(f))
    assert out == f
    assert [bits(x) for x in floats_of(out)] == [bits(x) for x in floats_of(f)]


def test_sizes_and_header():
    assert wire.HEADER_SIZE == 32 and wire.TRAILER_SIZE == 4
    assert wire.FRAME_SIZES == {1: 204, 2: 60, 3: 196, 4: 52, 5: 100, 6: 260}
    assert wire.PAYLOAD_SIZES[MsgType.SENSOR] == 168
    assert wire.PAYLOAD_SIZES[MsgType.TELEMETRY] == 8 * len(TELEMETRY_NAMES) == 224
    for msg in ALL:
        buf = wire.encode(msg)
        magic, ver, mtype, seq, t_ns, plen, flags = wire.HEADER.unpack_from(buf)
        assert magic == b"RTSM" and ver == wire.PROTOCOL_VERSION and flags == 0
        assert len(buf) == wire.HEADER_SIZE + plen + wire.TRAILER_SIZE
        assert wire.FRAME_SIZES[mtype] == len(buf)
        assert struct.unpack_from("<I", buf, len(buf) - 4)[0] == zlib.crc32(buf[:-4])
        assert seq == msg.seq and t_ns == msg.t_ns


def test_decoder_accepts_bytearray_and_memoryview():
    buf = wire.encode_sensor(sensor())
    d = Decoder(seq_check=False)
    assert d.decode(bytearray(buf)) == sensor()
    assert d.decode(memoryview(buf)) == sensor()


def test_encoder_refuses_bad_values():
    with pytest.raises(ValueError):
        wire.encode_command(command(pitch=math.nan))
    with pytest.raises(ValueError):
        wire.encode_command(command(yaw=math.inf))
    with pytest.raises(ValueError):
        wire.encode_command(NozzleCommand(-1, 0, 0.0, 0.0))  # seq is a u64
    bad_t = SensorFrame(1, sensor().imu, NavFrame(1, (0.0,) * 3, (0.0,) * 3, 0.0, (1.0, 0, 0, 0)))
    with pytest.raises(ValueError):
        wire.encode_sensor(bad_t)  # imu.t_ns != nav.t_ns
    short_vec = SensorFrame(1, ImuFrame(0, (1.0, 2.0), (0.0,) * 3, 0.0, 0.0), sensor(0).nav)
    with pytest.raises(ValueError):
        wire.encode_sensor(short_vec)
    with pytest.raises(ValueError):
        wire.encode_hello(Hello(role=Role.FSW, software="x" * 33, run_id="r"))
    with pytest.raises(ValueError):
        wire.encode_end_of_run(EndOfRun(0, 0, Role.FSW, EndReason.ABORT, 0, "a\x00b"))


# ---- every drop reason -------------------------------------------------------------------

def reframe(body: bytes) -> bytes:
    """Header+payload with a correct CRC appended."""
    return body + struct.pack("<I", zlib.crc32(body))


def header(mtype=1, seq=0, t_ns=0, plen=152, version=wire.PROTOCOL_VERSION, magic=b"RTSM", flags=0) -> bytes:
    return wire.HEADER.pack(magic, version, mtype, seq, t_ns, plen, flags)


def only_drop(d: Decoder, reason: str, n: int = 1) -> None:
    nonzero = {k: v for k, v in d.dropped.items() if v}
    assert nonzero == {reason: n}, nonzero


def test_drop_short():
    d = Decoder()
    good = wire.encode_sensor(sensor())
    for buf in (b"", b"RTSM", good[:35], good[:-1]):
        assert d.decode(buf) is None
    only_drop(d, "short", 4)


def test_drop_long():
    d = Decoder()
    assert d.decode(wire.encode_sensor(sensor()) + b"\x00") is None
    only_drop(d, "long")


def test_drop_bad_magic():
    d = Decoder()
    good = wire.encode_command(command())
    assert d.decode(b"XTSM" + good[4:]) is None
    only_drop(d, "bad_magic")


@pytest.mark.parametrize("other", [wire.PROTOCOL_VERSION + 1, wire.PROTOCOL_VERSION - 1, 0])
def test_drop_bad_version(other):
    """A newer and an older version alike (version 1's TELEMETRY is another size)."""
    d = Decoder()
    good = wire.encode_command(command())
    body = bytearray(good[:-4])
    struct.pack_into("<H", body, 4, other)
    assert d.decode(reframe(bytes(body))) is None
    only_drop(d, "bad_version")
    assert d.last_drop == ("bad_version", MsgType.COMMAND, other)


def test_drop_unknown_type():
    d = Decoder()
    assert d.decode(reframe(header(mtype=99, plen=8) + bytes(8))) is None
    only_drop(d, "unknown_type")


def test_drop_bad_length():
    d = Decoder()
    # CRC-valid frames whose payload is 8 bytes short of their type's payload (the old,
    # pre-aid sensor size among them).
    assert d.decode(reframe(header(mtype=1, plen=160) + bytes(160))) is None
    assert d.decode(reframe(header(mtype=1, plen=152) + bytes(152))) is None
    assert d.decode(reframe(header(mtype=6, plen=184) + bytes(184))) is None
    assert d.decode(reframe(header(mtype=6, plen=192) + bytes(192))) is None   # version 1's
    # and 8 bytes long: a payload longer than its type's is no more acceptable
    assert d.decode(reframe(header(mtype=2, plen=32) + bytes(32))) is None
    assert d.decode(reframe(header(mtype=1, plen=176) + bytes(176))) is None
    only_drop(d, "bad_length", 6)


def test_drop_bad_crc_every_byte():
    good = wire.encode_sensor(sensor())
    d = Decoder(seq_check=False)
    # Flip one bit in each payload and trailer byte: all bad CRC.
    for i in range(wire.HEADER_SIZE, len(good)):
        buf = bytearray(good)
        buf[i] ^= 0x10
        assert d.decode(bytes(buf)) is None
    only_drop(d, "bad_crc", len(good) - wire.HEADER_SIZE)
    # Seq / time in the header are CRC-covered too.
    for i in range(8, 24):
        buf = bytearray(good)
        buf[i] ^= 0x01
        assert d.decode(bytes(buf)) is None
    assert d.dropped["bad_crc"] == len(good) - wire.HEADER_SIZE + 16


def test_drop_bad_field():
    d = Decoder()
    raw = bytearray(wire.encode_hello(hello())[:-4])
    raw[wire.HEADER_SIZE] = 9  # role 9
    assert d.decode(reframe(bytes(raw))) is None
    raw = bytearray(wire.encode_hello(hello())[:-4])
    raw[wire.HEADER_SIZE + 32] = 0xFF  # first byte of `software`: not UTF-8
    assert d.decode(reframe(bytes(raw))) is None
    only_drop(d, "bad_field", 2)


@pytest.mark.parametrize("pitch,yaw", [(math.nan, 0.0), (0.0, math.inf), (-math.inf, math.nan)])
def test_drop_non_finite_command(pitch, yaw):
    d = Decoder()
    buf = wire.encode_command(command(pitch=pitch, yaw=yaw), check_finite=False)
    assert d.decode(buf) is None
    only_drop(d, "non_finite")
    assert d.accepted == 0


def test_drop_non_finite_sensor_and_large_finite_accepted():
    d = Decoder(seq_check=False)
    body = bytearray(wire.encode_sensor(sensor())[:-4])
    struct.pack_into("<d", body, wire.HEADER_SIZE + 8 * 14, math.nan)  # alt_ft
    assert d.decode(reframe(bytes(body))) is None
    only_drop(d, "non_finite")
    # Finite values whose sum overflows are still finite: accepted.
    big = 1.7e308
    f = SensorFrame(2, ImuFrame(0, (big, big, big), (0.0,) * 3, 0.0, 0.0), sensor(0).nav)
    assert d.decode(wire.encode_sensor(f)) == f


def test_drop_stale_and_duplicate_per_type():
    d = Decoder(seq_check=True)
    assert d.decode(wire.encode_sensor(sensor(5))) is not None
    assert d.decode(wire.encode_sensor(sensor(5))) is None      # duplicate
    assert d.decode(wire.encode_sensor(sensor(4))) is None      # stale
    assert d.decode(wire.encode_command(command(2))) is not None  # other type: own tracking
    assert d.decode(wire.encode_command(command(2))) is None    # duplicate command
    assert d.decode(wire.encode_sensor(sensor(8))) is not None  # a gap is fine, counted
    assert d.dropped["duplicate"] == 2 and d.dropped["stale"] == 1
    assert d.gaps[MsgType.SENSOR] == 2
    assert d.accepted == 3
    d.reset_seq(MsgType.SENSOR)
    assert d.decode(wire.encode_sensor(sensor(0))) is not None


def test_seq_check_options():
    only_cmd = Decoder(seq_check={MsgType.COMMAND})
    off = Decoder(seq_check=False)
    for d in (only_cmd, off):
        for _ in range(3):
            assert d.decode(wire.encode_sensor(sensor(1))) is not None
    assert only_cmd.decode(wire.encode_command(command(1))) is not None
    assert only_cmd.decode(wire.encode_command(command(1))) is None
    assert only_cmd.dropped["duplicate"] == 1
    assert off.decode(wire.encode_command(command(1))) is not None
    assert off.decode(wire.encode_command(command(1))) is not None
    assert off.total_dropped == 0


def test_bad_input_types_never_raise():
    d = Decoder()
    for junk in (None, 42, "RTSM", object(), [1, 2, 3]):
        assert d.decode(junk) is None
    assert d.dropped["bad_input"] == 5


def test_every_reason_is_listed_and_counted_from_zero():
    d = Decoder()
    assert set(d.dropped) == set(wire.DROP_REASONS)
    assert all(v == 0 for v in d.dropped.values())


# ---- fuzz --------------------------------------------------------------------------------

def test_fuzz_never_raises():
    rng = random.Random(20240611)
    d = Decoder(seq_check=True)
    valid = [wire.encode(m) for m in ALL]
    n = 0
    for _ in range(2000):  # random byte strings, some with a valid-looking header
        size = rng.choice([0, 1, 35, 36, 60, 188, 196, rng.randrange(0, 400)])
        buf = bytes(rng.getrandbits(8) for _ in range(size))
        if size >= 8 and rng.random() < 0.5:
            buf = b"RTSM" + struct.pack("<HH", 1, rng.randrange(0, 8)) + buf[8:]
        d.decode(buf)
        n += 1
    for _ in range(3000):  # mutated valid frames
        buf = bytearray(rng.choice(valid))
        op = rng.randrange(5)
        if op == 0:
            for _ in range(rng.randrange(1, 4)):
                buf[rng.randrange(len(buf))] ^= 1 << rng.randrange(8)
        elif op == 1:
            buf = buf[: rng.randrange(len(buf))]
        elif op == 2:
            buf += bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 16)))
        elif op == 3:  # mutate then re-CRC: exercises the field checks behind the CRC
            i = rng.randrange(len(buf) - 4)
            buf[i] = rng.getrandbits(8)
            buf = bytearray(reframe(bytes(buf[:-4])))
        else:  # a random payload behind a valid header, re-CRC'd
            plen = struct.unpack_from("<I", buf, 24)[0]
            buf = bytearray(reframe(bytes(buf[:32]) + bytes(rng.getrandbits(8)
                                                            for _ in range(plen))))
        out = d.decode(bytes(buf))
        if isinstance(out, NozzleCommand):
            assert math.isfinite(out.pitch_rad) and math.isfinite(out.yaw_rad)
        n += 1
    assert d.accepted + d.total_dropped == n
    assert d.dropped["internal"] == 0
    assert d.dropped["bad_crc"] > 0 and d.dropped["short"] > 0


# ---- SENSOR study-aid fields -------------------------------------------------------------

def aided(thrust: float, mass: float, seq: int = 4) -> SensorFrame:
    f = sensor(seq)
    return SensorFrame(f.seq, ImuFrame(f.imu.t_ns, f.imu.dv_body_fps, f.imu.dtheta_body_rad,
                                       f.imu.nozzle_pitch_rad, f.imu.nozzle_yaw_rad,
                                       thrust, mass), f.nav)


def test_sensor_aid_fields_layout():
    names = [n for n, _ in wire.SENSOR_FIELDS]
    assert names[-2:] == ["aid_thrust_lbf", "aid_mass_slug"] and names[-3] == "quat_be"
    buf = wire.encode_sensor(aided(123456.5, 789.25))
    assert struct.unpack_from("<2d", buf, wire.HEADER_SIZE + 152) == (123456.5, 789.25)
    nan_buf = wire.encode_sensor(sensor())  # defaults: NaN (absent)
    a, m = struct.unpack_from("<2d", nan_buf, wire.HEADER_SIZE + 152)
    assert math.isnan(a) and math.isnan(m)


@pytest.mark.parametrize("thrust,mass", [(math.nan, math.nan), (180000.0, 720.5),
                                         (math.nan, 650.0), (-0.0, 5e-324)])
def test_sensor_aid_round_trip_bit_exact(thrust, mass):
    f = aided(thrust, mass)
    out = Decoder().decode(wire.encode_sensor(f))
    assert out == f  # a decoded canonical NaN is math.nan itself, so == holds
    assert [bits(x) for x in floats_of(out)] == [bits(x) for x in floats_of(f)]
    assert bits(out.imu.aid_thrust_lbf) == bits(thrust)
    assert bits(out.imu.aid_mass_slug) == bits(mass)


def test_sensor_aid_other_nan_bit_patterns_kept():
    neg_nan = struct.unpack("<d", struct.pack("<Q", 0xFFF8000000000000))[0]
    payload_nan = struct.unpack("<d", struct.pack("<Q", 0x7FF0000000000001))[0]  # signalling
    f = aided(neg_nan, payload_nan)
    out = Decoder().decode(wire.encode_sensor(f))
    assert out is not None
    assert bits(out.imu.aid_thrust_lbf) == 0xFFF8000000000000
    assert bits(out.imu.aid_mass_slug) == 0x7FF0000000000001


@pytest.mark.parametrize("thrust,mass", [(math.inf, 700.0), (180000.0, -math.inf),
                                         (math.nan, math.inf), (-math.inf, math.nan)])
def test_sensor_aid_infinite_dropped(thrust, mass):
    d = Decoder()
    assert d.decode(wire.encode_sensor(aided(thrust, mass))) is None
    only_drop(d, "non_finite")


@pytest.mark.parametrize("index", range(19))
def test_sensor_nan_only_allowed_in_aid_fields(index):
    d = Decoder(seq_check=False)
    body = bytearray(wire.encode_sensor(aided(180000.0, 720.5))[:-4])
    struct.pack_into("<d", body, wire.HEADER_SIZE + 8 * index, math.nan)
    assert d.decode(reframe(bytes(body))) is None
    struct.pack_into("<d", body, wire.HEADER_SIZE + 8 * index, math.inf)
    assert d.decode(reframe(bytes(body))) is None
    only_drop(d, "non_finite", 2)


# ---- TELEMETRY ---------------------------------------------------------------------------

def test_telemetry_names_once_and_layout():
    assert len(TELEMETRY_NAMES) == len(set(TELEMETRY_NAMES)) == 28
    assert TELEMETRY_NAMES[0] == "phase" and TELEMETRY_NAMES[-1] == "sounding_factor"
    assert wire.LAYOUTS["TELEMETRY"] == tuple((n, "d") for n in TELEMETRY_NAMES)
    assert MsgType.TELEMETRY == 6


def test_telemetry_from_dict_and_as_dict():
    t = FswTelemetry.from_dict(7, 70_000_000, {"gamma_rad": 1.25, "phase": 3, "t_s": 0.07,
                                               "no_such_signal": 1.0})
    assert t.seq == 7 and t.t_ns == 70_000_000 and len(t.values) == len(TELEMETRY_NAMES)
    d = t.as_dict()
    assert list(d) == list(TELEMETRY_NAMES)
    assert d["gamma_rad"] == 1.25 and d["phase"] == 3.0 and type(d["phase"]) is float
    assert t["gamma_rad"] == 1.25
    assert sum(math.isnan(v) for v in t.values) == len(TELEMETRY_NAMES) - 2
    assert "t_s" not in d and "no_such_signal" not in d
    assert FswTelemetry.from_dict(7, 70_000_000, d) == t  # as_dict -> from_dict round trip


def test_telemetry_round_trip_with_nans():
    t = telemetry(11)
    buf = wire.encode_telemetry(t)
    assert len(buf) == wire.FRAME_SIZES[MsgType.TELEMETRY] == 260
    hdr = wire.HEADER.unpack_from(buf)
    assert hdr[2] == 6 and hdr[3] == 11 and hdr[4] == 110_000_000 and hdr[5] == 224
    d = Decoder()
    out = d.decode(buf)
    assert out == t and type(out) is FswTelemetry
    assert [bits(x) for x in out.values] == [bits(x) for x in t.values]
    assert math.isnan(out.as_dict()["gamma_cmd_rad"]) and math.isnan(out["gamma_sim_b_rad"])
    assert d.accepted_by_type[MsgType.TELEMETRY] == 1
    all_nan = FswTelemetry.from_dict(12, 120_000_000, {})
    out = d.decode(wire.encode_telemetry(all_nan))
    assert out == all_nan and all(math.isnan(v) for v in out.values)
    assert wire.encode(t) == buf


def test_telemetry_other_nan_bit_patterns_kept():
    neg_nan = struct.unpack("<d", struct.pack("<Q", 0xFFF8000000000000))[0]
    t = telemetry(1, gamma_rad=neg_nan)
    out = Decoder().decode(wire.encode_telemetry(t))
    assert [bits(x) for x in out.values] == [bits(x) for x in t.values]


def test_telemetry_encoder_refuses():
    with pytest.raises(ValueError, match="infinite"):
        wire.encode_telemetry(telemetry(kb=math.inf))
    with pytest.raises(ValueError, match="infinite"):
        wire.encode_telemetry(telemetry(q1_psf=-math.inf))
    with pytest.raises(ValueError, match="values"):
        wire.encode_telemetry(FswTelemetry(1, 0, (0.0,) * 23))
    with pytest.raises(ValueError):
        wire.encode_telemetry(FswTelemetry(-1, 0, telemetry().values))  # seq is a u64


@pytest.mark.parametrize("name", ["phase", "kb", "gamma_sim_b_rad"])
@pytest.mark.parametrize("value", [math.inf, -math.inf])
def test_telemetry_drop_non_finite_inf(name, value):
    d = Decoder()
    buf = wire.encode_telemetry(telemetry(**{name: value}), check_finite=False)
    assert d.decode(buf) is None
    only_drop(d, "non_finite")
    assert d.accepted == 0


def test_telemetry_finite_values_whose_sum_overflows_accepted():
    big = {n: 1.7e308 for n in TELEMETRY_NAMES}
    t = FswTelemetry.from_dict(1, 0, big)
    assert Decoder().decode(wire.encode_telemetry(t)) == t


def test_telemetry_drop_bad_crc_and_short():
    good = wire.encode_telemetry(telemetry())
    d = Decoder(seq_check=False)
    for i in range(8, len(good)):  # seq, t_ns, payload_len, flags, payload, trailer
        buf = bytearray(good)
        buf[i] ^= 0x04
        d.decode(bytes(buf))
    # A flipped payload_len byte makes the length wrong (short / long) before the CRC check.
    n_len = d.dropped["short"] + d.dropped["long"]
    assert n_len == 4
    assert d.dropped["bad_crc"] == len(good) - 8 - 4
    assert d.accepted == 0
    d = Decoder(seq_check=False)
    for buf in (good[:35], good[:36], good[:-1], good[:100]):
        assert d.decode(buf) is None
    only_drop(d, "short", 4)


def test_telemetry_stale_and_duplicate_when_seq_checked():
    d = Decoder(seq_check={MsgType.TELEMETRY})
    assert d.decode(wire.encode_telemetry(telemetry(5))) is not None
    assert d.decode(wire.encode_telemetry(telemetry(5))) is None       # duplicate
    assert d.decode(wire.encode_telemetry(telemetry(4))) is None       # stale
    assert d.decode(wire.encode_sensor(sensor(4))) is not None         # other type: unchecked
    assert d.decode(wire.encode_telemetry(telemetry(9))) is not None   # gap: accepted, counted
    assert d.dropped["duplicate"] == 1 and d.dropped["stale"] == 1
    assert d.gaps[MsgType.TELEMETRY] == 3
    # Not configured: no seq checks on telemetry (the flight software's decoder, say).
    d = Decoder(seq_check={MsgType.SENSOR})
    for _ in range(3):
        assert d.decode(wire.encode_telemetry(telemetry(5))) is not None
    assert d.total_dropped == 0
