"""Fast CDR encoders for the camera topics: sensor_msgs/Image and constant stamped messages.

A 640x480 rgb8 Image is 0.9 MB; going through the general codec per frame builds a
Python message and copies the pixels several times. Here everything but the stamp and
the pixels is encoded once (by `hand_runtime.messages`, so the bytes are the general
codec's, checked in test_camera_encoders.py) and each frame costs one join. Works for
both backends: publishers on either take serialized bytes.
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np

from hand_runtime import messages

_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_CDR_HEADER = b"\x00\x01\x00\x00"


def _template(msg: Any) -> bytes:
    """msg serialized; its header.stamp (the first field) is bytes 4..12."""
    data = messages.serialize(msg)
    if data[:4] != _CDR_HEADER:
        raise ValueError("expected little-endian CDR")
    return data


class ImageEncoder:
    """sensor_msgs/Image with fixed frame_id, size and encoding ('rgb8', '16UC1', ...)."""

    _CHANNELS = {"rgb8": (3, np.uint8), "bgr8": (3, np.uint8), "mono8": (1, np.uint8),
                 "16UC1": (1, np.uint16), "mono16": (1, np.uint16), "32FC1": (1, np.float32)}

    def __init__(self, frame_id: str, width: int, height: int, encoding: str) -> None:
        if encoding not in self._CHANNELS:
            raise ValueError(f"encoding must be one of {', '.join(self._CHANNELS)}")
        channels, dtype = self._CHANNELS[encoding]
        self.shape = (height, width, channels) if channels > 1 else (height, width)
        self.dtype = np.dtype(dtype).newbyteorder("<")
        step = width * channels * self.dtype.itemsize
        image = messages.msg_type("sensor_msgs/msg/Image")
        header = messages.msg_type("std_msgs/msg/Header")
        empty = _template(image(header=header(frame_id=frame_id), height=height, width=width,
                                encoding=encoding, is_bigendian=0, step=step,
                                data=np.zeros(0, dtype=np.uint8)))
        # The empty message ends with the data length 0: keep what lies between the stamp
        # and that length; the pixels follow the length without padding (uint8[]).
        self._middle = empty[12:-4]
        self._length = _U32.pack(step * height)

    def encode(self, sec: int, nanosec: int, pixels: np.ndarray) -> bytes:
        if pixels.shape != self.shape:
            raise ValueError(f"image must have shape {self.shape}, got {pixels.shape}")
        data = np.ascontiguousarray(pixels, dtype=self.dtype)
        return b"".join((_CDR_HEADER, _STAMP.pack(sec, nanosec), self._middle, self._length,
                         memoryview(data).cast("B")))


class StampedEncoder:
    """Any message whose only changing field is header.stamp (e.g. CameraInfo)."""

    def __init__(self, msg: Any) -> None:
        if not hasattr(msg, "header"):
            raise ValueError("message has no header")
        self._rest = _template(msg)[12:]

    def encode(self, sec: int, nanosec: int) -> bytes:
        return _CDR_HEADER + _STAMP.pack(sec, nanosec) + self._rest
