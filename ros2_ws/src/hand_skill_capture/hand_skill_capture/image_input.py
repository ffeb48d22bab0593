"""Camera messages in, checked arrays out (no middleware: plain attribute access).

The capture never guesses from bad input: a wrong encoding, a size that does not match
the other images or the camera info, a truncated buffer or an all-zero depth image is an
`InputError` with a message saying what was wrong; the node logs it and publishes nothing.
Also the approximate time synchroniser of the three camera topics.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

RGB_ENCODINGS = ("rgb8", "bgr8")
DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")


class InputError(ValueError):
    """A camera message the capture refuses."""


def stamp_seconds(msg: Any) -> float:
    return float(msg.header.stamp.sec) + 1e-9 * float(msg.header.stamp.nanosec)


def _bytes_view(data: Any) -> np.ndarray:
    """The image bytes as a flat uint8 array, without a copy where the field exports a
    buffer (rclpy's uint8[] is an array.array; bytes, memoryview, contiguous arrays too)."""
    try:
        return np.frombuffer(data, dtype=np.uint8)
    except (TypeError, ValueError, BufferError):  # a list of ints, a strided array
        return np.asarray(data, dtype=np.uint8).reshape(-1)


def _buffer(msg: Any, itemsize: int, channels: int) -> np.ndarray:
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise InputError(f"{msg.encoding} image of size {w}x{h}")
    if step < w * itemsize * channels:
        raise InputError(f"{msg.encoding} image step {step} < width {w} x {itemsize * channels} bytes")
    data = _bytes_view(msg.data)
    if data.size < step * h:
        raise InputError(f"{msg.encoding} image {w}x{h}: {data.size} bytes, expected {step * h}")
    rows = data[:step * h].reshape(h, step)[:, :w * itemsize * channels]
    return np.ascontiguousarray(rows)


def decode_rgb(msg: Any) -> np.ndarray:
    """sensor_msgs/Image rgb8 or bgr8 -> (H, W, 3) uint8 RGB."""
    if msg.encoding not in RGB_ENCODINGS:
        raise InputError(f"colour image encoding '{msg.encoding}', expected one of "
                         f"{', '.join(RGB_ENCODINGS)}")
    img = _buffer(msg, 1, 3).reshape(int(msg.height), int(msg.width), 3)
    return img[..., ::-1].copy() if msg.encoding == "bgr8" else img


def decode_depth(msg: Any) -> np.ndarray:
    """sensor_msgs/Image 16UC1/mono16 (mm) or 32FC1 (m) -> (H, W) float m, 0 = no depth."""
    if msg.encoding not in DEPTH_ENCODINGS:
        raise InputError(f"depth image encoding '{msg.encoding}', expected one of "
                         f"{', '.join(DEPTH_ENCODINGS)} (the Kinect's registered depth is 16UC1, mm)")
    h, w = int(msg.height), int(msg.width)
    big = bool(getattr(msg, "is_bigendian", 0))
    if msg.encoding == "32FC1":
        raw = _buffer(msg, 4, 1).view(">f4" if big else "<f4").reshape(h, w)
        depth = np.where(np.isfinite(raw) & (raw > 0), raw, 0.0).astype(float)
    else:
        raw = _buffer(msg, 2, 1).view(">u2" if big else "<u2").reshape(h, w)
        depth = raw.astype(float) / 1000.0
    if not np.any(depth > 0):
        raise InputError("depth image has no valid pixel (all zero): is the depth stream "
                         "running and registered?")
    return depth


def camera_matrix(info: Any) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """sensor_msgs/CameraInfo -> (K 3x3, distortion (5,), (width, height))."""
    k = np.asarray(info.k, dtype=float).reshape(3, 3)
    if not (np.isfinite(k).all() and k[0, 0] > 0 and k[1, 1] > 0):
        raise InputError(f"camera_info has no valid intrinsics (K = {k.ravel().tolist()})")
    d = np.asarray(info.d, dtype=float).ravel()
    dist = np.zeros(5)
    if info.distortion_model in ("plumb_bob", "rational_polynomial") and d.size:
        dist[:min(5, d.size)] = d[:5]
    return k, dist, (int(info.width), int(info.height))


def check_sizes(rgb: np.ndarray, depth: np.ndarray, size: tuple[int, int] | None) -> None:
    if rgb.shape[:2] != depth.shape:
        raise InputError(f"colour {rgb.shape[1]}x{rgb.shape[0]} and depth "
                         f"{depth.shape[1]}x{depth.shape[0]} differ: is the depth registered?")
    if size is not None and size != (rgb.shape[1], rgb.shape[0]) and size != (0, 0):
        raise InputError(f"images are {rgb.shape[1]}x{rgb.shape[0]} but the camera info says "
                         f"{size[0]}x{size[1]}")


class ApproximateSync:
    """Pairs colour and depth messages whose stamps differ by at most `slop` seconds
    (message_filters' ApproximateTime in spirit, for two streams; camera info is static
    and taken as the latest). Keeps `queue` messages per stream."""

    def __init__(self, slop: float = 0.02, queue: int = 5) -> None:
        self.slop = slop
        self.rgb: deque = deque(maxlen=queue)
        self.depth: deque = deque(maxlen=queue)

    def add_rgb(self, msg: Any) -> tuple[Any, Any] | None:
        self.rgb.append(msg)
        return self._match()

    def add_depth(self, msg: Any) -> tuple[Any, Any] | None:
        self.depth.append(msg)
        return self._match()

    def _match(self) -> tuple[Any, Any] | None:
        """The newest colour frame that has a depth frame within the slop (the closest
        one); it and everything older are dropped, so a slow consumer skips stale frames
        instead of falling behind."""
        for r in sorted(self.rgb, key=stamp_seconds, reverse=True):
            tr = stamp_seconds(r)
            near = [(abs(tr - stamp_seconds(d)), i) for i, d in enumerate(self.depth)
                    if abs(tr - stamp_seconds(d)) <= self.slop]
            if not near:
                continue
            d = self.depth[min(near)[1]]
            td = stamp_seconds(d)
            self.rgb = deque((m for m in self.rgb if stamp_seconds(m) > tr), maxlen=self.rgb.maxlen)
            self.depth = deque((m for m in self.depth if stamp_seconds(m) > td),
                               maxlen=self.depth.maxlen)
            return r, d
        return None
