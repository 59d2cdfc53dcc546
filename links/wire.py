"""Binary wire format of the plant <-> flight-software link (PROTOCOL.md is the reference).

Every frame is ``header | payload | crc32``, little-endian, fixed layout, no padding inserted by
the encoder beyond the explicit ``reserved`` fields (every field is naturally aligned):

* header, 32 bytes: magic ``b"RTSM"``, protocol version (u16), message type (u16), sequence
  number (u64), sim time (i64 ns), payload length (u32), reserved flags (u32, 0);
* payload: fixed size per message type;
* trailer: ``zlib.crc32(header + payload)`` as u32.

The sequence number is a u64 (never wraps); encoders refuse negative sequence numbers.

Layouts are declared once, as ``(name, struct-format)`` field lists in :data:`LAYOUTS`; the
``struct.Struct`` objects are built from them, and ``tests/test_protocol_doc.py`` checks the
tables of PROTOCOL.md against the same lists.

:class:`Decoder` never raises: a frame it cannot accept is dropped and counted by reason in
``decoder.dropped``; ``decoder.accepted`` counts accepted frames.
"""
from __future__ import annotations

import math
import struct
import zlib
from enum import IntEnum
from typing import Iterable, Union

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

MAGIC = b"RTSM"
PROTOCOL_VERSION = 2          # 2: TELEMETRY gained drag_scale_est, wind_x_est_fps, wind_y_est_fps


class MsgType(IntEnum):
    """Header ``msg_type`` values. Never renumber, only add."""

    SENSOR = 1
    COMMAND = 2
    HELLO = 3
    HEARTBEAT = 4
    END_OF_RUN = 5
    TELEMETRY = 6


# ------------------------------------------------------------------------------------------
# Layouts: the single source of truth for offsets and sizes. (name, struct format) per field;
# "3d" is an array of 3 f64, "32s" a 32-byte NUL-padded UTF-8 string.
# ------------------------------------------------------------------------------------------

Field = tuple[str, str]

HEADER_FIELDS: tuple[Field, ...] = (
    ("magic", "4s"),
    ("version", "H"),
    ("msg_type", "H"),
    ("seq", "Q"),
    ("t_ns", "q"),
    ("payload_len", "I"),
    ("flags", "I"),
)

SENSOR_FIELDS: tuple[Field, ...] = (
    ("dv_body_fps", "3d"),
    ("dtheta_body_rad", "3d"),
    ("nozzle_pitch_rad", "d"),
    ("nozzle_yaw_rad", "d"),
    ("pos_ft", "3d"),
    ("vel_fps", "3d"),
    ("alt_ft", "d"),
    ("quat_be", "4d"),
    ("aid_thrust_lbf", "d"),   # NaN allowed (absent, the normal case)
    ("aid_mass_slug", "d"),    # NaN allowed (absent, the normal case)
)

# Sensor fields that may be NaN (not available); the others must be finite.
SENSOR_NAN_FIELDS: tuple[str, ...] = ("aid_thrust_lbf", "aid_mass_slug")

COMMAND_FIELDS: tuple[Field, ...] = (
    ("pitch_rad", "d"),
    ("yaw_rad", "d"),
    ("status", "I"),
    ("reserved", "I"),
)

HELLO_FIELDS: tuple[Field, ...] = (
    ("role", "B"),
    ("status", "B"),
    ("proto_version", "H"),
    ("reason", "H"),
    ("reserved0", "H"),
    ("capabilities", "I"),
    ("reserved1", "I"),
    ("frame_period_ns", "q"),
    ("command_delay_ns", "q"),
    ("software", "32s"),
    ("run_id", "32s"),
    ("recording_id", "64s"),
)

HEARTBEAT_FIELDS: tuple[Field, ...] = (
    ("role", "B"),
    ("state", "B"),
    ("reserved0", "H"),
    ("reserved1", "I"),
    ("mono_ns", "q"),
)

END_OF_RUN_FIELDS: tuple[Field, ...] = (
    ("reason", "H"),
    ("role", "B"),
    ("reserved0", "B"),
    ("reserved1", "I"),
    ("last_seq", "Q"),
    ("detail", "48s"),
)

# One f64 per name of messages.TELEMETRY_NAMES, in that order; NaN allowed in every field.
TELEMETRY_FIELDS: tuple[Field, ...] = tuple((name, "d") for name in TELEMETRY_NAMES)

TRAILER_FIELDS: tuple[Field, ...] = (("crc32", "I"),)

LAYOUTS: dict[str, tuple[Field, ...]] = {
    "HEADER": HEADER_FIELDS,
    "SENSOR": SENSOR_FIELDS,
    "COMMAND": COMMAND_FIELDS,
    "HELLO": HELLO_FIELDS,
    "HEARTBEAT": HEARTBEAT_FIELDS,
    "END_OF_RUN": END_OF_RUN_FIELDS,
    "TELEMETRY": TELEMETRY_FIELDS,
    "TRAILER": TRAILER_FIELDS,
}

PAYLOAD_FIELDS: dict[MsgType, tuple[Field, ...]] = {
    MsgType.SENSOR: SENSOR_FIELDS,
    MsgType.COMMAND: COMMAND_FIELDS,
    MsgType.HELLO: HELLO_FIELDS,
    MsgType.HEARTBEAT: HEARTBEAT_FIELDS,
    MsgType.END_OF_RUN: END_OF_RUN_FIELDS,
    MsgType.TELEMETRY: TELEMETRY_FIELDS,
}

STRING_FIELDS: dict[str, int] = {
    "software": 32,
    "run_id": 32,
    "recording_id": 64,
    "detail": 48,
}


def layout_format(fields: Iterable[Field]) -> str:
    return "".join(fmt for _, fmt in fields)


def layout_offsets(fields: Iterable[Field]) -> list[tuple[str, str, int, int]]:
    """``[(name, fmt, offset, size), ...]`` of a layout (little-endian, no implicit padding)."""
    out = []
    off = 0
    for name, fmt in fields:
        size = struct.calcsize("<" + fmt)
        out.append((name, fmt, off, size))
        off += size
    return out


HEADER = struct.Struct("<" + layout_format(HEADER_FIELDS))
TRAILER = struct.Struct("<" + layout_format(TRAILER_FIELDS))
HEADER_SIZE = HEADER.size          # 32
TRAILER_SIZE = TRAILER.size        # 4
MIN_FRAME_SIZE = HEADER_SIZE + TRAILER_SIZE

PAYLOAD_STRUCTS: dict[int, struct.Struct] = {
    int(t): struct.Struct("<" + layout_format(f)) for t, f in PAYLOAD_FIELDS.items()
}
PAYLOAD_SIZES: dict[int, int] = {t: s.size for t, s in PAYLOAD_STRUCTS.items()}
FRAME_SIZES: dict[int, int] = {t: HEADER_SIZE + n + TRAILER_SIZE for t, n in PAYLOAD_SIZES.items()}

# One struct per message for header + payload: a single pack / unpack call per frame.
_BODY: dict[int, struct.Struct] = {
    t: struct.Struct("<" + layout_format(HEADER_FIELDS) + layout_format(f))
    for t, f in ((int(t), f) for t, f in PAYLOAD_FIELDS.items())
}
_SENSOR_BODY = _BODY[MsgType.SENSOR]
_COMMAND_BODY = _BODY[MsgType.COMMAND]
_HELLO_BODY = _BODY[MsgType.HELLO]
_HEARTBEAT_BODY = _BODY[MsgType.HEARTBEAT]
_EOR_BODY = _BODY[MsgType.END_OF_RUN]
_TLM_BODY = _BODY[MsgType.TELEMETRY]
_SENSOR_PAYLOAD = PAYLOAD_STRUCTS[MsgType.SENSOR]
_COMMAND_PAYLOAD = PAYLOAD_STRUCTS[MsgType.COMMAND]
_HELLO_PAYLOAD = PAYLOAD_STRUCTS[MsgType.HELLO]
_HEARTBEAT_PAYLOAD = PAYLOAD_STRUCTS[MsgType.HEARTBEAT]
_EOR_PAYLOAD = PAYLOAD_STRUCTS[MsgType.END_OF_RUN]
_TLM_PAYLOAD = PAYLOAD_STRUCTS[MsgType.TELEMETRY]
_CRC_PACK = TRAILER.pack
_CRC_UNPACK_FROM = TRAILER.unpack_from
_HEADER_UNPACK_FROM = HEADER.unpack_from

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

# Sensor payload (all f64): values [0, _N_SENSOR_FINITE) must be finite; the two trailing aid
# fields may be NaN. Their index in the unpacked tuple and byte offset in the frame:
assert tuple(n for n, _ in SENSOR_FIELDS[-2:]) == SENSOR_NAN_FIELDS == (
    "aid_thrust_lbf", "aid_mass_slug")
_N_SENSOR_FINITE = (_N_SENSOR - 16) // 8                     # 19
_I_AID_THRUST = _N_SENSOR_FINITE
_I_AID_MASS = _N_SENSOR_FINITE + 1
_AID_THRUST_ABS = HEADER_SIZE + 8 * _I_AID_THRUST
_AID_MASS_ABS = HEADER_SIZE + 8 * _I_AID_MASS
_TLM_ABS = tuple(HEADER_SIZE + 8 * i for i in range(_N_TLM_VALUES))

_crc32 = zlib.crc32
_isfinite = math.isfinite
_INF = math.inf
_NINF = -math.inf
# The canonical quiet NaN (math.nan's bits). A decoded NaN with exactly these bits is returned
# as the math.nan object itself, so that a decoded message compares equal (==) to one built
# with math.nan (Python compares NaN by identity inside tuples and dataclasses); any other NaN
# bit pattern is returned as it came: the round trip stays bit-exact either way.
_NAN = math.nan
_NAN_BYTES = struct.pack("<d", math.nan)


# ------------------------------------------------------------------------------------------
# Encoding. Encoders raise ValueError on values that cannot be represented (negative seq,
# wrong tuple lengths, over-long strings, non-finite command deflections, infinite telemetry).
# ------------------------------------------------------------------------------------------

def _pack(body: struct.Struct, what: str, *values) -> bytes:
    """Header + payload packed, CRC appended; a value struct cannot take is a ValueError
    naming the message and its seq (the header's 4th field)."""
    try:
        raw = body.pack(*values)
    except struct.error as exc:
        raise ValueError(f"cannot encode {what} seq={values[3]!r}: {exc}") from None
    return raw + _CRC_PACK(_crc32(raw))


def _str_field(value: str, size: int, name: str) -> bytes:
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
        _str_field(h.software, 32, "software"),
        _str_field(h.run_id, 32, "run_id"),
        _str_field(h.recording_id, 64, "recording_id"),
    )


def encode_heartbeat(hb: Heartbeat) -> bytes:
    return _pack(_HEARTBEAT_BODY, "heartbeat",
                 MAGIC, _V, _T_HEARTBEAT, hb.seq, hb.t_ns, _N_HEARTBEAT, 0,
                 hb.role, hb.state, 0, 0, hb.mono_ns)


def encode_end_of_run(e: EndOfRun) -> bytes:
    return _pack(_EOR_BODY, "end-of-run",
                 MAGIC, _V, _T_EOR, e.seq, e.t_ns, _N_EOR, 0,
                 e.reason, e.role, 0, 0, e.last_seq, _str_field(e.detail, 48, "detail"))


def encode(msg) -> bytes:
    """Encode any link message by its type."""
    if isinstance(msg, SensorFrame):
        return encode_sensor(msg)
    if isinstance(msg, NozzleCommand):
        return encode_command(msg)
    if isinstance(msg, Hello):
        return encode_hello(msg)
    if isinstance(msg, Heartbeat):
        return encode_heartbeat(msg)
    if isinstance(msg, EndOfRun):
        return encode_end_of_run(msg)
    if isinstance(msg, FswTelemetry):
        return encode_telemetry(msg)
    raise TypeError(f"not a link message: {type(msg).__name__}")


# ------------------------------------------------------------------------------------------
# Decoding
# ------------------------------------------------------------------------------------------

DROP_REASONS: tuple[str, ...] = (
    "bad_input",     # not a bytes-like object
    "short",         # fewer bytes than a header + trailer, or than the header's payload_len
    "long",          # more bytes than header + payload_len + trailer
    "bad_magic",     # first 4 bytes are not b"RTSM"
    "bad_version",   # header version != PROTOCOL_VERSION
    "bad_crc",       # CRC32 mismatch
    "unknown_type",  # CRC-valid frame of a message type this decoder does not know
    "bad_length",    # CRC-valid frame whose payload_len is not its type's fixed payload size
    "bad_field",     # a field out of its domain (role, status, string not UTF-8, ...)
    "non_finite",    # an infinite float, or a NaN where NaN is not allowed
    "stale",         # sequence older than the last accepted one of that type
    "duplicate",     # same sequence as the last accepted one of that type
    "internal",      # a bug in the decoder (caught so decode() still never raises)
)

Message = Union[SensorFrame, NozzleCommand, Hello, Heartbeat, EndOfRun, FswTelemetry]


def _enum(cls, value):
    try:
        return cls(value)
    except ValueError:
        return value


def _cstr(raw: bytes) -> str:
    """NUL-padded UTF-8 -> str; raises UnicodeDecodeError on bad UTF-8 (caller counts it)."""
    n = raw.find(b"\x00")
    if n >= 0:
        raw = raw[:n]
    return raw.decode("utf-8")


def peek_header(buf) -> tuple | None:
    """``(magic, version, msg_type, seq, t_ns, payload_len, flags)`` of a frame, or None if it
    is shorter than a header. No validation; never raises."""
    try:
        if len(buf) < HEADER_SIZE:
            return None
        return _HEADER_UNPACK_FROM(buf, 0)
    except Exception:
        return None


class Decoder:
    """Validates and decodes frames; never raises.

    ``seq_check``: ``True`` applies the stale/duplicate checks to every message type, ``False``
    to none, or a collection of :class:`MsgType` to apply them to those types only (the flight
    software checks ``{MsgType.SENSOR}``, the plant ``{MsgType.COMMAND}``). Tracking is per
    message type; :meth:`reset_seq` forgets it (new peer, new run).

    After each call: ``accepted`` (total), ``accepted_by_type``, ``dropped`` (reason -> count,
    every reason present, 0 included), ``gaps`` (msg_type -> number of sequence numbers skipped
    between accepted frames), ``last_drop`` (``(reason, msg_type, version)`` of the most
    recent drop, msg_type/version None where unknown) and ``last_status`` (the status/flags u32
    of the last accepted COMMAND).

    Floats must be finite, except where NaN means "not available": SENSOR's
    ``aid_thrust_lbf`` / ``aid_mass_slug`` and every TELEMETRY value (an infinity is still
    ``non_finite`` there). A NaN with math.nan's bits decodes to the ``math.nan`` object itself
    (so decoded messages compare equal to ones built with ``math.nan``); other NaN bit patterns
    are kept as they came.
    """

    __slots__ = ("seq_check", "accepted", "accepted_by_type", "dropped", "gaps",
                 "last_seq", "last_drop", "last_status", "_check")

    def __init__(self, seq_check: bool | Iterable[int] = True):
        self.seq_check = seq_check
        if seq_check is True:
            self._check = frozenset(int(t) for t in MsgType)
        elif seq_check is False or seq_check is None:
            self._check = frozenset()
        else:
            self._check = frozenset(int(t) for t in seq_check)
        self.accepted = 0
        self.accepted_by_type: dict[int, int] = {int(t): 0 for t in MsgType}
        self.dropped: dict[str, int] = {r: 0 for r in DROP_REASONS}
        self.gaps: dict[int, int] = {int(t): 0 for t in MsgType}
        self.last_seq: dict[int, int] = {}
        self.last_drop: tuple | None = None
        self.last_status = 0

    def reset_seq(self, msg_type: int | None = None) -> None:
        """Forget the last accepted sequence number of one type (or of all)."""
        if msg_type is None:
            self.last_seq.clear()
        else:
            self.last_seq.pop(int(msg_type), None)

    @property
    def total_dropped(self) -> int:
        return sum(self.dropped.values())

    def _drop(self, reason: str, msg_type=None, version=None) -> None:
        self.dropped[reason] += 1
        self.last_drop = (reason, msg_type, version)
        return None

    def decode(self, buf) -> Message | None:
        try:
            return self._decode(buf)
        except Exception:  # pragma: no cover - a bug; counted, never propagated
            return self._drop("internal")

    def _decode(self, buf):
        try:
            n = len(buf)
        except TypeError:
            return self._drop("bad_input")
        if not isinstance(buf, (bytes, bytearray, memoryview)):
            return self._drop("bad_input")
        if n < MIN_FRAME_SIZE:
            return self._drop("short")
        magic, version, mtype, seq, t_ns, plen, _flags = _HEADER_UNPACK_FROM(buf, 0)
        if magic != MAGIC:
            return self._drop("bad_magic")
        if version != _V:
            return self._drop("bad_version", mtype, version)
        total = HEADER_SIZE + plen + TRAILER_SIZE
        if n < total:
            return self._drop("short", mtype, version)
        if n > total:
            return self._drop("long", mtype, version)
        end = HEADER_SIZE + plen
        if _crc32(buf[:end]) != _CRC_UNPACK_FROM(buf, end)[0]:
            return self._drop("bad_crc", mtype, version)

        if mtype == _T_SENSOR:
            if plen != _N_SENSOR:
                return self._drop("bad_length", mtype, version)
            v = _SENSOR_PAYLOAD.unpack_from(buf, HEADER_SIZE)
            core = v[:_N_SENSOR_FINITE]
            if not _isfinite(sum(core)) and not all(map(_isfinite, core)):
                return self._drop("non_finite", mtype, version)
            a_thrust = v[_I_AID_THRUST]
            a_mass = v[_I_AID_MASS]
            if a_thrust != a_thrust:  # NaN: allowed (absent)
                if buf[_AID_THRUST_ABS:_AID_THRUST_ABS + 8] == _NAN_BYTES:
                    a_thrust = _NAN
            elif a_thrust == _INF or a_thrust == _NINF:
                return self._drop("non_finite", mtype, version)
            if a_mass != a_mass:
                if buf[_AID_MASS_ABS:_AID_MASS_ABS + 8] == _NAN_BYTES:
                    a_mass = _NAN
            elif a_mass == _INF or a_mass == _NINF:
                return self._drop("non_finite", mtype, version)
            msg = SensorFrame(
                seq,
                ImuFrame(t_ns, v[0:3], v[3:6], v[6], v[7], a_thrust, a_mass),
                NavFrame(t_ns, v[8:11], v[11:14], v[14], v[15:19]),
            )
        elif mtype == _T_COMMAND:
            if plen != _N_COMMAND:
                return self._drop("bad_length", mtype, version)
            p, y, status, _r = _COMMAND_PAYLOAD.unpack_from(buf, HEADER_SIZE)
            if not (_isfinite(p) and _isfinite(y)):
                return self._drop("non_finite", mtype, version)
            msg = NozzleCommand(seq, t_ns, p, y)
            status_out = status
        elif mtype == _T_HELLO:
            if plen != _N_HELLO:
                return self._drop("bad_length", mtype, version)
            (role, status, pver, reason, _r0, caps, _r1, period, delay,
             sw, run, rec) = _HELLO_PAYLOAD.unpack_from(buf, HEADER_SIZE)
            if role not in (Role.PLANT, Role.FSW) or status not in (0, 1, 2):
                return self._drop("bad_field", mtype, version)
            try:
                sw, run, rec = _cstr(sw), _cstr(run), _cstr(rec)
            except UnicodeDecodeError:
                return self._drop("bad_field", mtype, version)
            msg = Hello(
                role=Role(role), software=sw, run_id=run, recording_id=rec,
                status=HelloStatus(status), reason=_enum(RefuseReason, reason),
                proto_version=pver, capabilities=caps, frame_period_ns=period,
                command_delay_ns=delay, seq=seq, t_ns=t_ns,
            )
        elif mtype == _T_HEARTBEAT:
            if plen != _N_HEARTBEAT:
                return self._drop("bad_length", mtype, version)
            role, state, _r0, _r1, mono = _HEARTBEAT_PAYLOAD.unpack_from(buf, HEADER_SIZE)
            if role not in (Role.PLANT, Role.FSW):
                return self._drop("bad_field", mtype, version)
            msg = Heartbeat(seq, t_ns, Role(role), _enum(LinkState, state), mono)
        elif mtype == _T_EOR:
            if plen != _N_EOR:
                return self._drop("bad_length", mtype, version)
            reason, role, _r0, _r1, last, detail = _EOR_PAYLOAD.unpack_from(buf, HEADER_SIZE)
            if role not in (Role.PLANT, Role.FSW):
                return self._drop("bad_field", mtype, version)
            try:
                detail = _cstr(detail)
            except UnicodeDecodeError:
                return self._drop("bad_field", mtype, version)
            msg = EndOfRun(seq, t_ns, Role(role), _enum(EndReason, reason), last, detail)
        elif mtype == _T_TLM:
            if plen != _N_TLM:
                return self._drop("bad_length", mtype, version)
            v = _TLM_PAYLOAD.unpack_from(buf, HEADER_SIZE)
            s = sum(v)
            if not _isfinite(s):
                # NaN (not available) is allowed, an infinity is not. (A finite sum is
                # conclusive; an infinite or NaN one needs the per-value look.)
                if _INF in v or _NINF in v:
                    return self._drop("non_finite", mtype, version)
                if s != s:
                    v = tuple(_NAN if (x != x and buf[o:o + 8] == _NAN_BYTES) else x
                              for x, o in zip(v, _TLM_ABS))
            msg = FswTelemetry(seq, t_ns, v)
        else:
            return self._drop("unknown_type", mtype, version)

        if mtype in self._check:
            last = self.last_seq.get(mtype)
            if last is not None:
                if seq < last:
                    return self._drop("stale", mtype, version)
                if seq == last:
                    return self._drop("duplicate", mtype, version)
                if seq > last + 1:
                    self.gaps[mtype] += seq - last - 1
            self.last_seq[mtype] = seq
        if mtype == _T_COMMAND:
            self.last_status = status_out
        self.accepted += 1
        self.accepted_by_type[mtype] += 1
        return msg


__all__ = [
    "MAGIC", "PROTOCOL_VERSION", "MsgType", "LAYOUTS", "PAYLOAD_FIELDS", "HEADER_FIELDS",
    "TRAILER_FIELDS", "HEADER", "TRAILER", "HEADER_SIZE", "TRAILER_SIZE", "MIN_FRAME_SIZE",
    "PAYLOAD_STRUCTS", "PAYLOAD_SIZES", "FRAME_SIZES", "STRING_FIELDS", "DROP_REASONS",
    "layout_format", "layout_offsets", "encode", "encode_sensor", "encode_command",
    "encode_hello", "encode_heartbeat", "encode_end_of_run", "encode_telemetry", "peek_header",
    "Decoder", "Message", "TELEMETRY_FIELDS", "SENSOR_NAN_FIELDS",
]
