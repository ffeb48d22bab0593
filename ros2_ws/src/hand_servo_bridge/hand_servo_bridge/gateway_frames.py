"""The forearm gateway's message format: what travels in one ISO-TP message (or CAN-FD frame).

Request (bridge -> gateway):  seq | Futaba command packet | Futaba command packet | ...
Response (gateway -> bridge): seq | record | record | ...   one record per request packet,
    record = status | n | n bytes as they came off the RS-485 line.
The package README gives the whole gateway spec; this module is its codec (pure).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from hand_servo_bridge import protocol as p


class RecordStatus(IntEnum):
    REPLY = 0x00        # bytes are what the line returned (the reply, maybe with noise)
    NO_REPLY = 0x01     # the packet asks for no reply (long, broadcast, flags 0): sent
    TIMEOUT = 0x02      # no complete reply within the gateway's wait; bytes = what came
    REJECTED = 0x03     # the packet did not parse (checksum, length): not sent


@dataclass(frozen=True)
class Record:
    status: RecordStatus
    raw: bytes = b""


class FrameError(ValueError):
    pass


def encode_request(seq: int, packets: list[bytes]) -> bytes:
    return bytes([seq & 0xFF]) + b"".join(packets)


def decode_request(payload: bytes) -> tuple[int, list[bytes]]:
    """seq and the packets as raw bytes, in order; bytes between packets are dropped, a
    packet that fails its checksum comes back as-is so the gateway can mark it REJECTED."""
    if not payload:
        raise FrameError("empty gateway request")
    seq, body = payload[0], payload[1:]
    packets: list[bytes] = []
    i = 0
    while i + 7 <= len(body):
        if body[i:i + 2] != p.COMMAND_HEADER:
            i += 1
            continue
        size = p.FIXED_BYTES + body[i + 5] * body[i + 6]
        packets.append(bytes(body[i:i + size]))
        i += size
    return seq, packets


def encode_response(seq: int, records: list[Record]) -> bytes:
    out = bytearray([seq & 0xFF])
    for r in records:
        if len(r.raw) > 0xFF:
            raise FrameError("a record holds at most 255 bytes")
        out += bytes([int(r.status), len(r.raw)]) + r.raw
    return bytes(out)


def decode_response(payload: bytes) -> tuple[int, list[Record]]:
    if not payload:
        raise FrameError("empty gateway response")
    seq, i, records = payload[0], 1, []
    while i < len(payload):
        if i + 2 > len(payload):
            raise FrameError("truncated record header")
        try:
            status = RecordStatus(payload[i])
        except ValueError:
            raise FrameError(f"unknown record status 0x{payload[i]:02X}") from None
        n = payload[i + 1]
        if i + 2 + n > len(payload):
            raise FrameError("truncated record")
        records.append(Record(status, bytes(payload[i + 2:i + 2 + n])))
        i += 2 + n
    return seq, records
