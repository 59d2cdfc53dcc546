"""Encoders of the link's frames (layouts in links/layouts.py; import them through links.wire).

Encoders raise ValueError on values that cannot be represented (negative seq, wrong tuple
lengths, over-long strings, non-finite command deflections, infinite telemetry). The sequence
number is a u64 (never wraps); encoders refuse negative sequence numbers.
"""
from __future__ import annotations

import math
import struct
import zlib

from links.layouts import (BODY_STRUCTS, MAGIC, PAYLOAD_SIZES, PROTOCOL_VERSION, STRING_FIELDS,
                           TRAILER, MsgType)
from links.messages import (TELEMETRY_NAMES, EndOfRun, FswTelemetry, Heartbeat, Hello,
                            NozzleCommand, SensorFrame)

_SENSOR_BODY = BODY_STRUCTS[MsgType.SENSOR]
_COMMAND_BODY = BODY_STRUCTS[MsgType.COMMAND]
_HELLO_BODY = BODY_STRUCTS[MsgType.HELLO]
_HEARTBEAT_BODY = BODY_STRUCTS[MsgType.HEARTBEAT]
_EOR_BODY = BODY_STRUCTS[MsgType.END_OF_RUN]
_TLM_BODY = BODY_STRUCTS[MsgType.TELEMETRY]
_CRC_PACK = TRAILER.pack

_V = PROTOCOL_VERSION
_T_SENSOR = int(MsgType.SENSOR)
_T_COMMAND = int(MsgType.COMMAND)
_T_HELLO = int(MsgType.HELLO)
_T_HEARTBEAT = int(MsgType.HEARTBEAT)
_T_EOR = int(MsgType.END_OF_RUN)
_T_TLM = int(MsgType.TELEMETRY)
_N_SENSOR = PAYLOAD_SIZES[_T_SENSOR]
_N_COMMAND = PAYLOAD_SIZES[_T_COMMAND]
_N_HELLO = PAYLOAD_SIZES[_T_HELLO]
_N_HEARTBEAT = PAYLOAD_SIZES[_T_HEARTBEAT]
_N_EOR = PAYLOAD_SIZES[_T_EOR]
_N_TLM = PAYLOAD_SIZES[_T_TLM]
_N_TLM_VALUES = len(TELEMETRY_NAMES)

_crc32 = zlib.crc32
_isfinite = math.isfinite
_INF = math.inf
_NINF = -math.inf


def _pack(body: struct.Struct, what: str, *values) -> bytes:
    """Header + payload packed, CRC appended; a value struct cannot take is a ValueError
    naming the message and its seq (the header's 4th field)."""
    try:
        raw = body.pack(*values)
    except struct.error as exc:
        raise ValueError(f"cannot encode {what} seq={values[3]!r}: {exc}") from None
    return raw + _CRC_PACK(_crc32(raw))


def _str_field(value: str, name: str) -> bytes:
    size = STRING_FIELDS[name]
    raw = value.encode("utf-8")
    if len(raw) > size:
        raise ValueError(f"{name} is {len(raw)} bytes of UTF-8, at most {size} fit: {value!r}")
    if b"\x00" in raw:
        raise ValueError(f"{name} may not contain NUL characters: {value!r}")
    return raw  # struct's "Ns" pads with NULs


def encode_sensor(frame: SensorFrame) -> bytes:
    """SENSOR frame. ``frame.imu.t_ns`` must equal ``frame.nav.t_ns`` (one header time)."""
    imu = frame.imu
    nav = frame.nav
    if imu.t_ns != nav.t_ns:
        raise ValueError(f"imu.t_ns {imu.t_ns} != nav.t_ns {nav.t_ns}: one frame has one time")
    return _pack(
        _SENSOR_BODY, "sensor frame",
        MAGIC, _V, _T_SENSOR, frame.seq, imu.t_ns, _N_SENSOR, 0,
        *imu.dv_body_fps, *imu.dtheta_body_rad, imu.nozzle_pitch_rad, imu.nozzle_yaw_rad,
        *nav.pos_ft, *nav.vel_fps, nav.alt_ft, *nav.quat_be,
        imu.aid_thrust_lbf, imu.aid_mass_slug,
    )


def encode_command(cmd: NozzleCommand, *, status: int = 0, check_finite: bool = True) -> bytes:
    """COMMAND frame answering sensor frame ``cmd.seq`` (stamped ``cmd.t_ns``).

    Non-finite deflections raise ValueError (``check_finite=False`` exists for tests only).
    """
    p = cmd.pitch_rad
    y = cmd.yaw_rad
    if check_finite and not (_isfinite(p) and _isfinite(y)):
        raise ValueError(f"non-finite nozzle command seq={cmd.seq}: pitch={p!r} yaw={y!r}")
    return _pack(_COMMAND_BODY, "command",
                 MAGIC, _V, _T_COMMAND, cmd.seq, cmd.t_ns, _N_COMMAND, 0, p, y, status, 0)


def encode_telemetry(tel: FswTelemetry, *, check_finite: bool = True) -> bytes:
    """TELEMETRY frame for sensor frame ``tel.seq`` (stamped ``tel.t_ns``).

    ``tel.values`` must hold one float per name of ``TELEMETRY_NAMES``. NaN ("not available")
    is fine; an infinity raises ValueError, since the receiver would drop the frame
    (``check_finite=False`` exists for tests only).
    """
    v = tel.values
    if len(v) != _N_TLM_VALUES:
        raise ValueError(f"telemetry seq={tel.seq!r} has {len(v)} values, "
                         f"TELEMETRY_NAMES has {_N_TLM_VALUES}")
    if check_finite and (_INF in v or _NINF in v):
        bad = [n for n, x in zip(TELEMETRY_NAMES, v) if x in (_INF, _NINF)]
        raise ValueError(f"infinite telemetry seq={tel.seq}: {', '.join(bad)}")
    return _pack(_TLM_BODY, "telemetry",
                 MAGIC, _V, _T_TLM, tel.seq, tel.t_ns, _N_TLM, 0, *v)


def encode_hello(h: Hello) -> bytes:
    return _pack(
        _HELLO_BODY, "hello",
        MAGIC, _V, _T_HELLO, h.seq, h.t_ns, _N_HELLO, 0,
        h.role, h.status, h.proto_version, h.reason, 0, h.capabilities, 0,
        h.frame_period_ns, h.command_delay_ns,
        _str_field(h.software, "software"),
        _str_field(h.run_id, "run_id"),
        _str_field(h.recording_id, "recording_id"),
    )


def encode_heartbeat(hb: Heartbeat) -> bytes:
    return _pack(_HEARTBEAT_BODY, "heartbeat",
                 MAGIC, _V, _T_HEARTBEAT, hb.seq, hb.t_ns, _N_HEARTBEAT, 0,
                 hb.role, hb.state, 0, 0, hb.mono_ns)


def encode_end_of_run(e: EndOfRun) -> bytes:
    return _pack(_EOR_BODY, "end-of-run",
                 MAGIC, _V, _T_EOR, e.seq, e.t_ns, _N_EOR, 0,
                 e.reason, e.role, 0, 0, e.last_seq, _str_field(e.detail, "detail"))


_ENCODERS = {
    SensorFrame: encode_sensor,
    NozzleCommand: encode_command,
    Hello: encode_hello,
    Heartbeat: encode_heartbeat,
    EndOfRun: encode_end_of_run,
    FswTelemetry: encode_telemetry,
}


def encode(msg) -> bytes:
    """Encode any link message by its type."""
    for cls, enc in _ENCODERS.items():
        if isinstance(msg, cls):
            return enc(msg)
    raise TypeError(f"not a link message: {type(msg).__name__}")
