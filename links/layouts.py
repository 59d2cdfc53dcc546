"""Byte layouts of the link's frames: the single source of truth for offsets and sizes.

Every frame is ``header | payload | crc32``, little-endian, fixed layout, no padding inserted by
the encoder beyond the explicit ``reserved`` fields (every field is naturally aligned):

* header, 32 bytes: magic ``b"RTSM"``, protocol version (u16), message type (u16), sequence
  number (u64), sim time (i64 ns), payload length (u32), reserved flags (u32, 0);
* payload: fixed size per message type;
* trailer: ``zlib.crc32(header + payload)`` as u32.

Layouts are declared once, as ``(name, struct-format)`` field lists in :data:`LAYOUTS`; the
``struct.Struct`` objects are built from them (here), the encoders (links/encoders.py) and the
decoder (links/decoder.py) use those, and ``tests/links/test_protocol_doc.py`` checks the tables of
PROTOCOL.md against the same lists. Import them through :mod:`links.wire`.
"""
from __future__ import annotations

import struct
from enum import IntEnum
from typing import Iterable

from links.messages import SENSOR_LAYOUT, TELEMETRY_NAMES

MAGIC = b"RTSM"
PROTOCOL_VERSION = 3          # 2: TELEMETRY gained drag_scale_est, wind_x_est_fps, wind_y_est_fps;
                              # 3: sounding_factor


class MsgType(IntEnum):
    """Header ``msg_type`` values. Never renumber, only add."""

    SENSOR = 1
    COMMAND = 2
    HELLO = 3
    HEARTBEAT = 4
    END_OF_RUN = 5
    TELEMETRY = 6


# (name, struct format) per field; "3d" is an array of 3 f64, "32s" a 32-byte NUL-padded UTF-8
# string.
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

# One f64 (array) per field of messages.SENSOR_LAYOUT, in that order: dv_body_fps (3d),
# dtheta_body_rad (3d), nozzle_pitch_rad, nozzle_yaw_rad, pos_ft (3d), vel_fps (3d), alt_ft,
# quat_be (4d), aid_thrust_lbf, aid_mass_slug.
SENSOR_FIELDS: tuple[Field, ...] = tuple(
    (name, "d" if len(slots) == 1 else f"{len(slots)}d") for name, slots in SENSOR_LAYOUT)

# Sensor fields that may be NaN (not available, the normal case); the others must be finite.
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

# One struct per message for header + payload: a single pack call per frame (the encoders').
BODY_STRUCTS: dict[int, struct.Struct] = {
    int(t): struct.Struct("<" + layout_format(HEADER_FIELDS) + layout_format(f))
    for t, f in PAYLOAD_FIELDS.items()
}
