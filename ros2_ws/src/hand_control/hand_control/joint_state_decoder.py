"""Serialized sensor_msgs/JointState (CDR, as a raw rclpy subscription hands it over)
decoded straight into numpy views, no middleware import.

The controller reads 250 joint states a second from publishers whose frame_id and names
never change (sim, bridge). rclpy's own deserializer builds a message with 23 name
strings and three array.array per message, which the controller would then convert to
numpy again. Here the header-and-names part of a message is compared, as bytes, with the
previous one: when it matches (always, for a fixed publisher) the names are the cached
tuple and the three arrays are `numpy.frombuffer` views at offsets read from the
sequence lengths. The counterpart of hand_runtime.fixed_layout_encoders.JointStateEncoder;
rclpy.serialization is the oracle in the tests.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

_CDR_LE = b"\x00\x01"  # encapsulation: plain CDR, little-endian (2 option bytes follow)
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_BODY = 4  # CDR alignment counts from after the encapsulation header


class DecodeError(ValueError):
    """Not a little-endian CDR JointState, or truncated."""


@dataclass(frozen=True)
class DecodedJointState:
    sec: int
    nanosec: int
    names: tuple[str, ...]  # the same object while the names part does not change
    position: np.ndarray    # read-only views into the message bytes
    velocity: np.ndarray
    effort: np.ndarray


class JointStateDecoder:
    """Decodes JointStates, fast while the frame_id and names stay those of the last one."""

    def __init__(self) -> None:
        self._head = b""       # bytes from the frame_id's length to the end of the names
        self._names: tuple[str, ...] = ()
        self.layout_changes = 0

    def decode(self, data: bytes) -> DecodedJointState:
        if data[:2] != _CDR_LE:
            raise DecodeError("not a little-endian CDR message")
        try:
            sec, nanosec = _STAMP.unpack_from(data, _BODY)
            start = _BODY + 8
            if self._head and data.startswith(self._head, start):
                offset = start + len(self._head)
            else:
                offset = self._read_names(data, start)
            arrays = []
            for _ in range(3):
                offset += -(offset - _BODY) % 4
                (count,) = _U32.unpack_from(data, offset)
                offset += 4
                if count:
                    offset += -(offset - _BODY) % 8
                if offset + 8 * count > len(data):
                    raise DecodeError("truncated float64 sequence")
                arrays.append(np.frombuffer(data, "<f8", count, offset))
                offset += 8 * count
        except struct.error as exc:
            raise DecodeError(f"truncated message: {exc}") from None
        return DecodedJointState(sec, nanosec, self._names, *arrays)

    def _read_names(self, data: bytes, start: int) -> int:
        """Parse frame_id and names from `start`; remember them; the offset after."""
        offset = start
        _, offset = _string(data, offset)  # frame_id: not used, but part of the layout
        offset += -(offset - _BODY) % 4
        (count,) = _U32.unpack_from(data, offset)
        offset += 4
        if count > len(data):
            raise DecodeError("name count beyond the message")
        names = []
        for _ in range(count):
            offset += -(offset - _BODY) % 4
            name, offset = _string(data, offset)
            names.append(name)
        self._head, self._names = bytes(data[start:offset]), tuple(names)
        self.layout_changes += 1
        return offset


def _string(data: bytes, offset: int) -> tuple[str, int]:
    (length,) = _U32.unpack_from(data, offset)
    offset += 4
    end = offset + length
    if length == 0 or end > len(data) or data[end - 1] != 0:
        raise DecodeError("malformed string")
    try:
        return data[offset:end - 1].decode(), end
    except UnicodeDecodeError as exc:
        raise DecodeError(f"string is not UTF-8: {exc}") from None
