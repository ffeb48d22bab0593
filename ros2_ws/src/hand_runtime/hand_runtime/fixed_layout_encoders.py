"""Fast encoders for the stack's hottest messages, whose layout is fixed per publisher.

Sim and bridge publish the same names and frames hundreds of times a second: encoding
those once and only the numbers each time makes a 23-joint JointState ~8x cheaper than
the general serializer. rclpy decodes them to the same message (tested against its own
serializer); rclpy publishers
take the bytes as they are.
"""

from __future__ import annotations

import struct
from typing import Sequence

import numpy as np

_U32 = struct.Struct("<I")


def _cdr_string(text: str) -> bytes:
    raw = text.encode() + b"\0"
    return _U32.pack(len(raw)) + raw


def _pad(length: int, alignment: int) -> bytes:
    """Padding after `length` payload bytes (CDR alignment counts from after the header)."""
    return b"\0" * (-length % alignment)


class JointStateEncoder:
    """Encodes JointStates with fixed names and frame_id: header + names are cached."""

    def __init__(self, names: Sequence[str], frame_id: str = "") -> None:
        self.names = list(names)
        body = bytearray(_U32.pack(0) * 2)  # stamp placeholder: sec, nanosec
        body += _cdr_string(frame_id)
        body += _pad(len(body), 4) + _U32.pack(len(self.names))
        for name in self.names:
            body += _pad(len(body), 4) + _cdr_string(name)
        self._head = bytes(body[8:])  # everything after the stamp
        self._stamp = struct.Struct("<iI")

    def encode(self, sec: int, nanosec: int, position: np.ndarray, velocity: np.ndarray,
               effort: np.ndarray) -> bytes:
        parts = [b"\x00\x01\x00\x00", self._stamp.pack(sec, nanosec), self._head]
        length = 8 + len(self._head)
        for values in (position, velocity, effort):
            data = np.ascontiguousarray(values, dtype="<f8").tobytes()
            count = len(data) // 8
            prefix = _pad(length, 4) + _U32.pack(count)
            length += len(prefix)
            if count:
                prefix += _pad(length, 8)
                length += -length % 8
            parts += (prefix, data)
            length += len(data)
        return b"".join(parts)


class WrenchStampedEncoder:
    """geometry_msgs/WrenchStamped with a fixed frame_id."""

    def __init__(self, frame_id: str) -> None:
        head = _cdr_string(frame_id)
        self._head = head + _pad(8 + len(head), 8)  # the doubles align to 8
        self._stamp = struct.Struct("<iI")
        self._wrench = struct.Struct("<6d")

    def encode(self, sec: int, nanosec: int, wrench: Sequence[float]) -> bytes:
        return (b"\x00\x01\x00\x00" + self._stamp.pack(sec, nanosec) + self._head
                + self._wrench.pack(*wrench))


_CLOCK = struct.Struct("<4siI")


def encode_clock(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/Clock."""
    return _CLOCK.pack(b"\x00\x01\x00\x00", sec, nanosec)


class TFMessageEncoder:
    """tf2_msgs/TFMessage with a fixed list of (parent, child) frames: one struct.pack."""

    def __init__(self, frames: Sequence[tuple[str, str]]) -> None:
        fmt, self._constants, length = ["<I"], [len(frames)], 4
        for parent, child in frames:
            fmt.append("iI")  # stamp (4-aligned after the count or the previous doubles)
            length += 8
            for name in (parent, child):
                raw = name.encode() + b"\0"
                pad = -length % 4
                fmt.append(f"{pad}xI{len(raw)}s")
                length += pad + 4 + len(raw)
            pad = -length % 8
            fmt.append(f"{pad}x7d")
            length += pad + 56
        self._struct = struct.Struct("".join(fmt))
        self._names = [[(p + "\0").encode(), (c + "\0").encode()] for p, c in frames]
        self.count = len(frames)

    def encode(self, sec: int, nanosec: int, poses: np.ndarray) -> bytes:
        """poses: (count, 7) translation x, y, z then rotation x, y, z, w (ROS order)."""
        values: list = [self.count]
        for (parent, child), pose in zip(self._names, poses.tolist()):
            values += [sec, nanosec, len(parent), parent, len(child), child, *pose]
        return b"\x00\x01\x00\x00" + self._struct.pack(*values)
