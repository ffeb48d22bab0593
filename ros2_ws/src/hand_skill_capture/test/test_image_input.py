"""Camera message checks and the colour/depth synchroniser (plain objects and generated
messages, no DDS)."""

from types import SimpleNamespace

import numpy as np
import pytest

from hand_skill_capture.image_input import (
    ApproximateSync, InputError, camera_matrix, check_sizes, decode_depth, decode_rgb)


def msg(encoding, array, sec=0.0, bigendian=0):
    a = np.ascontiguousarray(array)
    stamp = SimpleNamespace(sec=int(sec), nanosec=int(round((sec % 1) * 1e9)))
    return SimpleNamespace(encoding=encoding, height=a.shape[0], width=a.shape[1],
                           step=a.strides[0], is_bigendian=bigendian,
                           data=a.view(np.uint8).reshape(-1), header=SimpleNamespace(stamp=stamp))


def test_rgb_and_bgr():
    img = np.random.default_rng(0).integers(0, 255, (4, 5, 3), dtype=np.uint8)
    np.testing.assert_array_equal(decode_rgb(msg("rgb8", img)), img)
    np.testing.assert_array_equal(decode_rgb(msg("bgr8", img[..., ::-1])), img)
    with pytest.raises(InputError, match="encoding 'mono8'"):
        decode_rgb(msg("mono8", img[..., 0]))


def test_depth_units_and_padding():
    mm = np.array([[750, 0], [1000, 65535]], dtype="<u2")
    np.testing.assert_allclose(decode_depth(msg("16UC1", mm)), [[0.75, 0], [1.0, 65.535]])
    big = msg("16UC1", mm.astype(">u2"), bigendian=1)
    np.testing.assert_allclose(decode_depth(big), [[0.75, 0], [1.0, 65.535]])
    m = np.array([[0.75, np.nan], [-1.0, 1.2]], dtype="<f4")
    np.testing.assert_allclose(decode_depth(msg("32FC1", m)), [[0.75, 0], [0, 1.2]], rtol=1e-6)
    padded = msg("16UC1", np.pad(mm, ((0, 0), (0, 3))))  # step wider than the row
    padded.width = 2
    np.testing.assert_allclose(decode_depth(padded), [[0.75, 0], [1.0, 65.535]])


def test_refusals():
    with pytest.raises(InputError, match="all zero"):
        decode_depth(msg("16UC1", np.zeros((3, 3), "<u2")))
    short = msg("16UC1", np.ones((3, 3), "<u2"))
    short.data = short.data[:5]
    with pytest.raises(InputError, match="bytes, expected"):
        decode_depth(short)
    with pytest.raises(InputError, match="differ"):
        check_sizes(np.zeros((4, 4, 3)), np.zeros((4, 5)), None)
    with pytest.raises(InputError, match="camera info says"):
        check_sizes(np.zeros((4, 4, 3)), np.zeros((4, 4)), (8, 8))
    info = SimpleNamespace(k=[0.0] * 9, d=[], distortion_model="plumb_bob", width=4, height=4)
    with pytest.raises(InputError, match="no valid intrinsics"):
        camera_matrix(info)


def test_sync_pairs_close_stamps_and_skips_stale_frames():
    s = ApproximateSync(slop=0.01)
    z = np.ones((1, 1), "<u2")
    assert s.add_rgb(msg("rgb8", np.zeros((1, 1, 3), np.uint8), 1.000)) is None
    assert s.add_rgb(msg("rgb8", np.zeros((1, 1, 3), np.uint8), 1.033)) is None
    assert s.add_depth(msg("16UC1", z, 1.020)) is None  # 13 ms from both: no pair
    pair = s.add_depth(msg("16UC1", z, 1.035))
    assert pair is not None and pair[0].header.stamp.nanosec == 33_000_000
    assert len(s.rgb) == 0 and len(s.depth) == 0  # the stale 1.000 frame is gone


def real_image(encoding: str, array: np.ndarray, step_pad: int = 0):
    """A generated sensor_msgs/Image as a subscriber gets it: serialized, deserialized."""
    import array as pyarray

    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import Image
    rows = np.ascontiguousarray(array).view(np.uint8).reshape(array.shape[0], -1)
    rows = np.pad(rows, ((0, 0), (0, step_pad)))
    m = Image(encoding=encoding, height=array.shape[0], width=array.shape[1],
              step=rows.shape[1], is_bigendian=int(array.dtype.byteorder == ">"))
    m.data = pyarray.array("B", rows.tobytes())
    return deserialize_message(serialize_message(m), Image)


def test_generated_image_messages_decode_as_views_of_their_buffer():
    """Received rclpy Images decode as views of their buffer, bgr8, big-endian, padded alike."""
    rng = np.random.default_rng(1)
    img = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    msg = real_image("rgb8", img)
    rgb = decode_rgb(msg)
    np.testing.assert_array_equal(rgb, img)
    assert np.shares_memory(rgb, np.frombuffer(msg.data, np.uint8))  # a view, no copy
    np.testing.assert_array_equal(decode_rgb(real_image("bgr8", img[..., ::-1])), img)
    np.testing.assert_array_equal(decode_rgb(real_image("rgb8", img, step_pad=4)), img)
    mm = rng.integers(1, 4000, (48, 64)).astype("<u2")
    for depth in (mm, mm.astype(">u2")):
        np.testing.assert_allclose(decode_depth(real_image("16UC1", depth, step_pad=2)),
                                   mm / 1000.0)
