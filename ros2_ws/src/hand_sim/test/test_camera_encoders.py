"""The fast Image encoder writes what rclpy's own serializer writes (the oracle: the RMW's
C type support): same length, rclpy decodes our bytes to the very message, pixels
included. Bytes are not compared whole: Fast CDR leaves its alignment padding unset."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image

from hand_sim.camera_encoders import ImageEncoder
from hand_sim.demonstrator_node import OPTICAL_FRAME, camera_info_msg
from hand_sim.kinect import KinectIntrinsics


@pytest.mark.parametrize("encoding,shape,dtype,frame", [
    ("rgb8", (480, 640, 3), np.uint8, OPTICAL_FRAME),
    ("16UC1", (480, 640), np.uint16, OPTICAL_FRAME),
    ("rgb8", (3, 5, 3), np.uint8, "f"),      # odd sizes: every padding length
    ("16UC1", (3, 7), np.uint16, "ab"),
    ("mono8", (2, 3), np.uint8, "abc"),
    ("32FC1", (2, 2), np.float32, ""),
])
def test_image_bytes_decode_to_the_generated_message(encoding, shape, dtype, frame):
    """Our bytes have the generated message's length and decode to it, pixels included."""
    rng = np.random.default_rng(0)
    pixels = (rng.random(shape).astype(dtype) if dtype == np.float32 else
              rng.integers(0, np.iinfo(dtype).max, size=shape, dtype=dtype))
    fast = ImageEncoder(frame, shape[1], shape[0], encoding).encode(1_700_000_123, 456_789,
                                                                     pixels)
    channels = shape[2] if len(shape) == 3 else 1
    msg = Image(height=shape[0], width=shape[1], encoding=encoding, is_bigendian=0,
                step=shape[1] * channels * np.dtype(dtype).itemsize)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_700_000_123, 456_789
    msg.header.frame_id = frame
    msg.data = pixels.astype(np.dtype(dtype).newbyteorder("<")).tobytes()
    assert len(fast) == len(serialize_message(msg))
    back = deserialize_message(fast, Image)
    assert back == msg
    decoded = np.frombuffer(back.data.tobytes(), dtype=np.dtype(dtype).newbyteorder("<"))
    np.testing.assert_array_equal(decoded.reshape(shape), pixels)


def test_camera_info_is_the_pinhole_the_images_are_rendered_with():
    """CameraInfo is the 43 deg pinhole the images are rendered with, and survives rclpy's serializer."""
    info = camera_info_msg(KinectIntrinsics(), OPTICAL_FRAME)
    back = deserialize_message(serialize_message(info), CameraInfo)
    assert back == info
    k = np.array(back.k).reshape(3, 3)
    # 43 deg vertical field of view over 480 rows: f = 240 / tan(21.5 deg) = 609.3 px
    assert k[0, 0] == pytest.approx(240 / np.tan(np.radians(21.5)))
    assert (k[0, 2], k[1, 2]) == (319.5, 239.5)
    assert back.p[0] == k[0, 0] and back.p[3] == 0.0
    assert (back.width, back.height, back.distortion_model) == (640, 480, "plumb_bob")


def test_wrong_image_shape_is_refused():
    """A frame of the wrong shape or an unknown encoding is a clear ValueError."""
    enc = ImageEncoder(OPTICAL_FRAME, 640, 480, "rgb8")
    with pytest.raises(ValueError, match="shape"):
        enc.encode(0, 0, np.zeros((480, 640), dtype=np.uint8))
    with pytest.raises(ValueError, match="encoding"):
        ImageEncoder(OPTICAL_FRAME, 640, 480, "yuv422")
