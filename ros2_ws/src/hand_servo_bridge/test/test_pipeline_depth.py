"""How many batches the bridge keeps queued at the gateway, from the line time alone (no
gateway answers: the bridge core against python-can's virtual bus with nothing on it).
The bridge against the emulated hardware is tested in hand_servo_emulator."""

import dataclasses

import can
import pytest

from hand_description import load_hand
from hand_servo_bridge.bridge import BridgeCore
from hand_servo_bridge.bus import full_update_line_time_s
from hand_servo_bridge.can_bus import CanServoBus
from hand_servo_bridge.servo_map import load_servo_map

HAND = load_hand("pupin")
SERVO_MAP = load_servo_map()


@pytest.mark.parametrize("baud, depth", [(115200, 1), (230400, 2), (460800, 4), (1000000, 4)])
def test_pipeline_depth_follows_the_line_time(baud, depth):
    """A full-hand update on the busiest (4-servo) segment is the goal long packet (8 + 4 x 3
    bytes) and 4 status reads (8-byte request, 26-byte reply, 100 us return delay): the
    bridge keeps >= 12 ms of it queued, at most the gateway's queue of 4."""
    servo_map = dataclasses.replace(SERVO_MAP, baud=baud)
    assert full_update_line_time_s(servo_map) == pytest.approx(156 * 10 / baud + 4 * 100e-6)
    bus = CanServoBus(servo_map.segments, lambda: can.Bus(interface="virtual",
                                                          channel=f"depth-{baud}"))
    try:
        assert BridgeCore(HAND, servo_map, bus).pipeline == depth
    finally:
        bus.close()
