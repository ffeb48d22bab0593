"""The fast camera encoders give exactly the general codec's bytes, and rosbags' own
deserializer (a second implementation) reads the pixels back."""

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from hand_runtime import messages
from hand_sim.camera_encoders import ImageEncoder, StampedEncoder
from hand_sim.demonstrator_node import OPTICAL_FRAME, camera_info_msg
from hand_sim.kinect import KinectIntrinsics

STORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.mark.parametrize("encoding,shape,dtype", [("rgb8", (480, 640, 3), np.uint8),
                                                  ("16UC1", (480, 640), np.uint16),
                                                  ("rgb8", (3, 5, 3), np.uint8),
                                                  ("16UC1", (3, 7), np.uint16)])
def test_image_bytes_equal_the_general_codec(encoding, shape, dtype):
    rng = np.random.default_rng(0)
    pixels = rng.integers(0, np.iinfo(dtype).max, size=shape, dtype=dtype)
    enc = ImageEncoder(OPTICAL_FRAME, shape[1], shape[0], encoding)
    fast = enc.encode(1_700_000_123, 456_789, pixels)
    image = messages.msg_type("sensor_msgs/msg/Image")
    header = messages.msg_type("std_msgs/msg/Header")
    stamp = messages.msg_type("builtin_interfaces/msg/Time")
    step = shape[1] * (3 if encoding == "rgb8" else 1) * np.dtype(dtype).itemsize
    general = messages.serialize(image(
        header=header(stamp=stamp(sec=1_700_000_123, nanosec=456_789), frame_id=OPTICAL_FRAME),
        height=shape[0], width=shape[1], encoding=encoding, is_bigendian=0, step=step,
        data=np.frombuffer(pixels.astype(np.dtype(dtype).newbyteorder("<")).tobytes(),
                           dtype=np.uint8)))
    assert fast == general
    back = STORE.deserialize_cdr(fast, "sensor_msgs/msg/Image")
    assert (back.height, back.width, back.encoding, back.step) == (shape[0], shape[1],
                                                                   encoding, step)
    assert back.header.stamp.sec == 1_700_000_123 and back.header.frame_id == OPTICAL_FRAME
    decoded = np.frombuffer(back.data.tobytes(), dtype=np.dtype(dtype).newbyteorder("<"))
    np.testing.assert_array_equal(decoded.reshape(shape), pixels)


def test_camera_info_bytes_equal_the_general_codec():
    intr = KinectIntrinsics()
    info = camera_info_msg(intr, OPTICAL_FRAME)
    fast = StampedEncoder(info).encode(12, 34)
    info.header.stamp.sec, info.header.stamp.nanosec = 12, 34
    assert fast == messages.serialize(info)
    back = STORE.deserialize_cdr(fast, "sensor_msgs/msg/CameraInfo")
    k = np.array(back.k).reshape(3, 3)
    # 43 deg vertical field of view over 480 rows: f = 240 / tan(21.5 deg) = 609.3 px
    assert k[0, 0] == pytest.approx(240 / np.tan(np.radians(21.5)))
    assert (k[0, 2], k[1, 2]) == (319.5, 239.5)
    assert back.p[0] == k[0, 0] and back.p[3] == 0.0


def test_wrong_image_shape_is_refused():
    enc = ImageEncoder(OPTICAL_FRAME, 640, 480, "rgb8")
    with pytest.raises(ValueError, match="shape"):
        enc.encode(0, 0, np.zeros((480, 640), dtype=np.uint8))
    with pytest.raises(ValueError, match="encoding"):
        ImageEncoder(OPTICAL_FRAME, 640, 480, "yuv422")
