"""Binary wire format of the plant <-> flight-software link (PROTOCOL.md is the reference).

Every frame is ``header | payload | crc32``, little-endian, fixed layout (links/layouts.py).
This module is the one to import: it gathers what three files define, each once:

* links/layouts.py: ``MAGIC``, ``PROTOCOL_VERSION``, ``MsgType``, the field lists in
  :data:`LAYOUTS` (``tests/links/test_protocol_doc.py`` checks PROTOCOL.md's tables against them)
  and the structs and sizes built from them;
* links/encoders.py: ``encode_sensor`` ... ``encode(msg)``; they raise ValueError on values
  that cannot be represented (the sequence number is a u64: never negative, never wraps);
* links/decoder.py: :class:`Decoder`, which never raises: a frame it cannot accept is dropped
  and counted by reason in ``decoder.dropped``; ``decoder.accepted`` counts accepted frames.
"""
from __future__ import annotations

from links.decoder import DROP_REASONS, Decoder, Message, peek_header
from links.encoders import (
    encode,
    encode_command,
    encode_end_of_run,
    encode_heartbeat,
    encode_hello,
    encode_sensor,
    encode_telemetry,
)
from links.layouts import (
    COMMAND_FIELDS,
    END_OF_RUN_FIELDS,
    FRAME_SIZES,
    HEADER,
    HEADER_FIELDS,
    HEADER_SIZE,
    HEARTBEAT_FIELDS,
    HELLO_FIELDS,
    LAYOUTS,
    MAGIC,
    MIN_FRAME_SIZE,
    PAYLOAD_FIELDS,
    PAYLOAD_SIZES,
    PAYLOAD_STRUCTS,
    PROTOCOL_VERSION,
    SENSOR_FIELDS,
    SENSOR_NAN_FIELDS,
    STRING_FIELDS,
    TELEMETRY_FIELDS,
    TRAILER,
    TRAILER_FIELDS,
    TRAILER_SIZE,
    Field,
    MsgType,
    layout_format,
    layout_offsets,
)

__all__ = [
    "MAGIC", "PROTOCOL_VERSION", "MsgType", "LAYOUTS", "PAYLOAD_FIELDS", "HEADER_FIELDS",
    "TRAILER_FIELDS", "HEADER", "TRAILER", "HEADER_SIZE", "TRAILER_SIZE", "MIN_FRAME_SIZE",
    "PAYLOAD_STRUCTS", "PAYLOAD_SIZES", "FRAME_SIZES", "STRING_FIELDS", "DROP_REASONS",
    "layout_format", "layout_offsets", "encode", "encode_sensor", "encode_command",
    "encode_hello", "encode_heartbeat", "encode_end_of_run", "encode_telemetry", "peek_header",
    "Decoder", "Message", "TELEMETRY_FIELDS", "SENSOR_NAN_FIELDS", "SENSOR_FIELDS", "Field",
    "COMMAND_FIELDS", "HELLO_FIELDS", "HEARTBEAT_FIELDS", "END_OF_RUN_FIELDS",
]
