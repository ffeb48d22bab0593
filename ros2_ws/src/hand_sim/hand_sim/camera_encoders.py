"""A fast CDR encoder for sensor_msgs/Image with a fixed frame, size and encoding.

A 640x480 rgb8 Image is 0.9 MB. Published as a generated message, the pixels are copied
into an `array.array`, then converted and serialized by the type support; here everything
but the stamp and the pixels is laid out once and each frame is one join, which rclpy's
`publisher.publish(bytes)` sends as it is (bench/camera_render.py compares both). The
bytes decode with rclpy's own deserializer to the message the generated class would
serialize (test_camera_encoders.py); unlike that serializer, padding is always zero.
"""

from __future__ import annotations

import struct

import numpy as np

_STAMP = struct.Struct("<iI")
_CDR_HEADER = b"\x00\x01\x00\x00"  # CDR, little-endian, no options


def _middle(frame_id: str, height: int, width: int, encoding: str, step: int,
            length: int) -> bytes:
    """Image's fields after the stamp up to the pixels: frame_id, height, width, encoding,
    is_bigendian (0), step, the data length. Alignment counts from after the CDR header;
    the stamp before them is 8 bytes."""
    frame, enc = frame_id.encode() + b"\0", encoding.encode() + b"\0"
    offset = 8 + 4 + len(frame)  # stamp, frame_id length and text
    pad_frame = -offset % 4  # height is a uint32
    offset += pad_frame + 4 + 4 + 4 + len(enc) + 1  # height, width, encoding, is_bigendian
    pad_flag = -offset % 4  # step is a uint32
    return struct.pack(f"<I{len(frame)}s{pad_frame}xIII{len(enc)}sB{pad_flag}xII",
                       len(frame), frame, height, width, len(enc), enc, 0, step, length)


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
        # uint8[] data: its length, then the pixels with no padding
        self._middle = _middle(frame_id, height, width, encoding, step, step * height)

    def encode(self, sec: int, nanosec: int, pixels: np.ndarray) -> bytes:
        if pixels.shape != self.shape:
            raise ValueError(f"image must have shape {self.shape}, got {pixels.shape}")
        data = np.ascontiguousarray(pixels, dtype=self.dtype)
        return b"".join((_CDR_HEADER, _STAMP.pack(sec, nanosec), self._middle,
                         memoryview(data).cast("B")))
