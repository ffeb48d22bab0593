"""The raw JointState decoder against rclpy's own serializer (the oracle): every layout of
names, frame ids and empty sequences (CDR alignment), the layout cache, bad bytes."""

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from hand_control.joint_state_decoder import DecodeError, JointStateDecoder
from hand_description import load_hand
from hand_runtime.fixed_layout_encoders import JointStateEncoder


def message(names, frame_id="", sec=0, nanosec=0, velocity=True, effort=True, seed=0):
    rng = np.random.default_rng(seed)
    n = len(names)
    msg = JointState(name=list(names), position=rng.normal(size=n).tolist(),
                     velocity=rng.normal(size=n).tolist() if velocity else [],
                     effort=rng.normal(size=n).tolist() if effort else [])
    msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = frame_id, sec, nanosec
    return msg


def assert_same(decoded, msg):
    assert (decoded.sec, decoded.nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
    assert list(decoded.names) == list(msg.name)
    for field in ("position", "velocity", "effort"):
        np.testing.assert_array_equal(getattr(decoded, field), np.asarray(getattr(msg, field)))


@pytest.mark.parametrize("frame_id", ["", "a", "abc", "forearm"])
@pytest.mark.parametrize("names", [[], ["j"], ["ab", "c"], ["abc", "de", "fghij", "k"]])
@pytest.mark.parametrize("velocity,effort", [(True, True), (False, True), (True, False),
                                             (False, False)])
def test_decodes_what_rclpy_serializes(frame_id, names, velocity, effort):
    msg = message(names, frame_id, sec=-3, nanosec=999_999_999, velocity=velocity,
                  effort=effort, seed=len(names))
    assert_same(JointStateDecoder().decode(serialize_message(msg)), msg)


def test_the_layout_is_parsed_once_while_names_stay():
    hand = load_hand("pupin")
    decoder = JointStateDecoder()
    first = decoder.decode(serialize_message(message(hand.joint_names, seed=1)))
    for seed in range(2, 6):
        msg = message(hand.joint_names, sec=seed, seed=seed)
        decoded = decoder.decode(serialize_message(msg))
        assert decoded.names is first.names
        assert_same(decoded, msg)
    assert decoder.layout_changes == 1
    other = message(list(reversed(hand.joint_names)), seed=7)
    assert_same(decoder.decode(serialize_message(other)), other)
    assert decoder.layout_changes == 2


def test_the_stacks_own_encoder_round_trips():
    hand = load_hand("pupin")
    enc = JointStateEncoder(hand.servo_names)
    q = np.linspace(-1, 1, len(hand.servo_names))
    decoded = JointStateDecoder().decode(enc.encode(4, 5, q, np.zeros(0), -q))
    np.testing.assert_array_equal(decoded.position, q)
    assert len(decoded.velocity) == 0 and list(decoded.names) == hand.servo_names


def test_bad_bytes_are_a_decode_error():
    data = serialize_message(message(["a", "b"]))
    with pytest.raises(DecodeError):
        JointStateDecoder().decode(b"\x00\x00" + data[2:])  # big-endian CDR: not ours
    for cut in (3, 10, 20, len(data) - 4):
        with pytest.raises(DecodeError):
            JointStateDecoder().decode(data[:cut])
