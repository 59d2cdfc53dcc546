"""The link's :class:`Decoder` (layouts in links/layouts.py; import it through links.wire).

It validates in the order of PROTOCOL.md section 5, which is part of the protocol: the header
checks (``Decoder._header``: buffer, length, magic, version, payload length, CRC), then the
message type and its payload size, then the payload's fields (one ``_decode_*`` function per
message type, in :data:`_PAYLOADS`), then the sequence checks of the types it is asked to
check. It never raises: a frame it cannot accept is dropped and counted by reason in
``decoder.dropped``; ``decoder.accepted`` counts accepted frames. It runs on every 10 ms
frame of both processes, so the happy path is kept to a few calls.
"""
from __future__ import annotations

import math
import struct
import zlib
from typing import Callable, Iterable, Union

from links.layouts import (HEADER, HEADER_SIZE, MAGIC, MIN_FRAME_SIZE, PAYLOAD_SIZES,
                           PAYLOAD_STRUCTS, PROTOCOL_VERSION, SENSOR_FIELDS, SENSOR_NAN_FIELDS,
                           TRAILER, TRAILER_SIZE, MsgType)
from links.messages import (SV_AID_MASS, SV_AID_THRUST, SV_ALT, SV_DTH, SV_DV, SV_NOZ_P, SV_NOZ_Y,
                            SV_POS, SV_QUAT, SV_VEL, TELEMETRY_NAMES, EndOfRun, EndReason,
                            FswTelemetry, Heartbeat, Hello, HelloStatus, ImuFrame, LinkState,
                            NavFrame, NozzleCommand, RefuseReason, Role, SensorFrame)

DROP_REASONS: tuple[str, ...] = (
    "bad_input",     # not a bytes-like object
    "short",         # fewer bytes than a header + trailer, or than the header's payload_len
    "long",          # more bytes than header + payload_len + trailer
    "bad_magic",     # first 4 bytes are not b"RTSM"
    "bad_version",   # header version != PROTOCOL_VERSION
    "bad_crc",       # CRC32 mismatch
    "unknown_type",  # CRC-valid frame of a message type this decoder does not know
    "wrong_type",    # CRC-valid frame of a known type that its key does not carry
    "bad_length",    # CRC-valid frame whose payload_len is not its type's fixed payload size
    "bad_field",     # a field out of its domain (role, status, string not UTF-8, ...)
    "non_finite",    # an infinite float, or a NaN where NaN is not allowed
    "stale",         # sequence older than the last accepted one of that type
    "duplicate",     # same sequence as the last accepted one of that type
    "future",        # a seq too far ahead: more than max_jump past the last accepted one
                     # (and, at rtsim's plant, a COMMAND for a frame not yet sent)
    "internal",      # a bug in the decoder (caught so decode() still never raises)
)

Message = Union[SensorFrame, NozzleCommand, Hello, Heartbeat, EndOfRun, FswTelemetry]

_V = PROTOCOL_VERSION
_CRC_UNPACK_FROM = TRAILER.unpack_from
_HEADER_UNPACK_FROM = HEADER.unpack_from
_BUFFERS = (bytes, bytearray, memoryview)
_ROLES = (Role.PLANT, Role.FSW)
_HELLO_STATUSES = (0, 1, 2)

_SENSOR_UNPACK_FROM = PAYLOAD_STRUCTS[MsgType.SENSOR].unpack_from
_COMMAND_UNPACK_FROM = PAYLOAD_STRUCTS[MsgType.COMMAND].unpack_from
_HELLO_UNPACK_FROM = PAYLOAD_STRUCTS[MsgType.HELLO].unpack_from
_HEARTBEAT_UNPACK_FROM = PAYLOAD_STRUCTS[MsgType.HEARTBEAT].unpack_from
_EOR_UNPACK_FROM = PAYLOAD_STRUCTS[MsgType.END_OF_RUN].unpack_from
_TLM_UNPACK_FROM = PAYLOAD_STRUCTS[MsgType.TELEMETRY].unpack_from
_T_COMMAND = int(MsgType.COMMAND)

# Sensor payload (all f64, in messages.SENSOR_FIELDS order): values [0, SV_AID_THRUST) must be
# finite; the two trailing aid fields may be NaN. Their byte offsets in the frame:
assert tuple(n for n, _ in SENSOR_FIELDS[-2:]) == SENSOR_NAN_FIELDS
assert (SV_AID_THRUST, SV_AID_MASS) == (PAYLOAD_SIZES[MsgType.SENSOR] // 8 - 2,
                                        PAYLOAD_SIZES[MsgType.SENSOR] // 8 - 1)
_CORE = slice(0, SV_AID_THRUST)
_DV, _DTH = slice(SV_DV, SV_DV + 3), slice(SV_DTH, SV_DTH + 3)
_POS, _VEL = slice(SV_POS, SV_POS + 3), slice(SV_VEL, SV_VEL + 3)
_QUAT = slice(SV_QUAT, SV_QUAT + 4)
_AID_ABS = HEADER_SIZE + 8 * SV_AID_THRUST         # both aid fields: 16 bytes from here
_TLM_ABS = tuple(HEADER_SIZE + 8 * i for i in range(len(TELEMETRY_NAMES)))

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
_TWO_NANS = _NAN_BYTES + _NAN_BYTES                # both aid fields absent: the normal case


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


# ---- payloads: (buf, seq, t_ns) -> the message, or the drop reason (a str) -------------------

def _aid(x: float, raw, off: int) -> float | None:
    """An aid field (NaN allowed: absent) as decoded, or None if it is infinite."""
    if x != x:
        return _NAN if raw[off:off + 8] == _NAN_BYTES else x
    if x == _INF or x == _NINF:
        return None
    return x


def _decode_sensor(buf, seq: int, t_ns: int) -> SensorFrame | str:
    v = _SENSOR_UNPACK_FROM(buf, HEADER_SIZE)
    core = v[_CORE]
    if not _isfinite(sum(core)) and not all(map(_isfinite, core)):
        return "non_finite"
    aids = buf[_AID_ABS:_AID_ABS + 16]
    if aids == _TWO_NANS:
        a_thrust = a_mass = _NAN
    else:
        a_thrust = _aid(v[SV_AID_THRUST], aids, 0)
        a_mass = _aid(v[SV_AID_MASS], aids, 8)
        if a_thrust is None or a_mass is None:
            return "non_finite"
    return SensorFrame(
        seq,
        ImuFrame(t_ns, v[_DV], v[_DTH], v[SV_NOZ_P], v[SV_NOZ_Y], a_thrust, a_mass),
        NavFrame(t_ns, v[_POS], v[_VEL], v[SV_ALT], v[_QUAT]),
    )


def _decode_command(buf, seq: int, t_ns: int) -> NozzleCommand | str:
    p, y, _status, _r = _COMMAND_UNPACK_FROM(buf, HEADER_SIZE)
    if not (_isfinite(p) and _isfinite(y)):
        return "non_finite"
    return NozzleCommand(seq, t_ns, p, y)


def _decode_hello(buf, seq: int, t_ns: int) -> Hello | str:
    (role, status, pver, reason, _r0, caps, _r1, period, delay,
     sw, run, rec) = _HELLO_UNPACK_FROM(buf, HEADER_SIZE)
    if role not in _ROLES or status not in _HELLO_STATUSES:
        return "bad_field"
    try:
        sw, run, rec = _cstr(sw), _cstr(run), _cstr(rec)
    except UnicodeDecodeError:
        return "bad_field"
    return Hello(
        role=Role(role), software=sw, run_id=run, recording_id=rec,
        status=HelloStatus(status), reason=_enum(RefuseReason, reason),
        proto_version=pver, capabilities=caps, frame_period_ns=period,
        command_delay_ns=delay, seq=seq, t_ns=t_ns,
    )


def _decode_heartbeat(buf, seq: int, t_ns: int) -> Heartbeat | str:
    role, state, _r0, _r1, mono = _HEARTBEAT_UNPACK_FROM(buf, HEADER_SIZE)
    if role not in _ROLES:
        return "bad_field"
    return Heartbeat(seq, t_ns, Role(role), _enum(LinkState, state), mono)


def _decode_end_of_run(buf, seq: int, t_ns: int) -> EndOfRun | str:
    reason, role, _r0, _r1, last, detail = _EOR_UNPACK_FROM(buf, HEADER_SIZE)
    if role not in _ROLES:
        return "bad_field"
    try:
        detail = _cstr(detail)
    except UnicodeDecodeError:
        return "bad_field"
    return EndOfRun(seq, t_ns, Role(role), _enum(EndReason, reason), last, detail)


def _decode_telemetry(buf, seq: int, t_ns: int) -> FswTelemetry | str:
    v = _TLM_UNPACK_FROM(buf, HEADER_SIZE)
    s = sum(v)
    if not _isfinite(s):
        # NaN (not available) is allowed, an infinity is not. (A finite sum is conclusive; an
        # infinite or NaN one needs the per-value look.)
        if _INF in v or _NINF in v:
            return "non_finite"
        if s != s:
            v = tuple(_NAN if (x != x and buf[o:o + 8] == _NAN_BYTES) else x
                      for x, o in zip(v, _TLM_ABS))
    return FswTelemetry(seq, t_ns, v)


# msg_type -> (payload size, payload decoder): the types this decoder knows.
_PAYLOADS: dict[int, tuple[int, Callable]] = {
    int(t): (PAYLOAD_SIZES[t], fn) for t, fn in (
        (MsgType.SENSOR, _decode_sensor),
        (MsgType.COMMAND, _decode_command),
        (MsgType.HELLO, _decode_hello),
        (MsgType.HEARTBEAT, _decode_heartbeat),
        (MsgType.END_OF_RUN, _decode_end_of_run),
        (MsgType.TELEMETRY, _decode_telemetry),
    )
}
assert set(_PAYLOADS) == {int(t) for t in MsgType}
_PAYLOAD_OF = _PAYLOADS.get
_UNKNOWN_TYPE = (-1, None)                         # no payload_len (a u32) is -1
_COMMAND_STATUS_ABS = HEADER_SIZE + 16             # COMMAND's status u32, after two f64
_U32_UNPACK_FROM = TRAILER.unpack_from             # "<I"


class Decoder:
    """Validates and decodes frames; never raises.

    ``accept``: the message types of the key this decoder reads (None: all); a CRC-valid frame
    of another known type is ``wrong_type``.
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
                 "last_seq", "last_drop", "last_status", "_check", "_accept", "max_jump")

    def __init__(self, seq_check: bool | Iterable[int] = True,
                 accept: Iterable[int] | None = None, max_jump: int | None = None):
        self.seq_check = seq_check
        # with max_jump, a seq-checked frame more than max_jump past the last accepted one
        # (the first: past -1) is `future`: a forged seq 2^64-1 cannot lock the real ones out
        self.max_jump = max_jump
        # the types the key it reads carries (None: every known type); a CRC-valid frame of
        # another is dropped as wrong_type, never decoded as what it is not
        self._accept = frozenset(int(t) for t in (MsgType if accept is None else accept))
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
        """The message of a valid frame, or None (the drop counted in ``dropped``)."""
        try:
            head = self._header(buf)
            if head is None:
                return None
            _magic, version, mtype, seq, t_ns, plen, _flags = head
            size, decode_payload = _PAYLOAD_OF(mtype, _UNKNOWN_TYPE)
            if mtype not in self._accept:
                return self._drop("wrong_type" if size >= 0 else "unknown_type", mtype, version)
            if plen != size:
                return self._drop("bad_length", mtype, version)
            msg = decode_payload(buf, seq, t_ns)
            if msg.__class__ is str:
                return self._drop(msg, mtype, version)
            if mtype in self._check:  # check 8, inline: it runs on every data frame
                last = self.last_seq.get(mtype)
                if self.max_jump is not None and seq > (-1 if last is None else last) + self.max_jump:
                    return self._drop("future", mtype, version)
                if last is not None:
                    if seq <= last:
                        return self._drop("stale" if seq < last else "duplicate", mtype, version)
                    if seq > last + 1:
                        self.gaps[mtype] += seq - last - 1
                self.last_seq[mtype] = seq
            if mtype == _T_COMMAND:
                self.last_status = _U32_UNPACK_FROM(buf, _COMMAND_STATUS_ABS)[0]
            self.accepted += 1
            self.accepted_by_type[mtype] += 1
            return msg
        except Exception:  # pragma: no cover - a bug; counted, never propagated
            return self._drop("internal")

    def _header(self, buf) -> tuple | None:
        """Checks 1-5 of PROTOCOL.md section 5, in order: the header ``(magic, version,
        msg_type, seq, t_ns, payload_len, flags)`` of a frame whose length, magic, version and
        CRC are right, or None (the drop counted)."""
        try:
            n = len(buf)
        except TypeError:
            return self._drop("bad_input")
        if not isinstance(buf, _BUFFERS):
            return self._drop("bad_input")
        if n < MIN_FRAME_SIZE:
            return self._drop("short")
        head = _HEADER_UNPACK_FROM(buf, 0)
        if head[0] != MAGIC:
            return self._drop("bad_magic")
        if head[1] != _V:
            return self._drop("bad_version", head[2], head[1])
        total = MIN_FRAME_SIZE + head[5]
        if n != total:
            return self._drop("short" if n < total else "long", head[2], head[1])
        end = total - TRAILER_SIZE
        if _crc32(buf[:end]) != _CRC_UNPACK_FROM(buf, end)[0]:
            return self._drop("bad_crc", head[2], head[1])
        return head
