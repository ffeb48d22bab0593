"""The servo map YAML: the shipped map fits the hand; bad maps are clear errors."""

import math

import pytest

from hand_description import load_hand
from hand_servo_bridge.servo_map import (
    SERVO_RANGE, ServoMapError, default_servo_map_path, load_servo_map, parse_servo_map,
)

HAND = load_hand("pupin")


def test_default_map_is_this_packages_own_file():
    # Read from hand_servo_bridge's own share directory, never from another package's.
    path = default_servo_map_path()
    assert (path.name, path.parent.name, path.parent.parent.name) == \
        ("servo_map.yaml", "config", "hand_servo_bridge")


def test_shipped_map_covers_every_servo_with_the_mechanical_zero():
    smap = load_servo_map().ordered_as(HAND.servo_names)
    assert smap.names == HAND.servo_names
    drums = [m for m in smap.servos if m.drum_radius > 0]
    assert len(drums) == 20
    assert all(m.zero == 2.4 and m.drum_radius == HAND.drum_radius for m in drums)
    lo, hi = HAND.ctrl_range[:20].T
    # +-150 deg of servo travel covers the drum's whole range, whatever the sign
    for m, a, b in zip(drums, lo, hi):
        ends = sorted((m.to_output(-SERVO_RANGE), m.to_output(SERVO_RANGE)))
        assert ends[0] <= a and ends[1] >= b
        assert m.to_servo(m.to_output(0.7)) == pytest.approx(0.7)
    assert math.isclose(SERVO_RANGE, math.radians(150))


@pytest.mark.parametrize("entry, message", [
    ({"segment": 0, "id": 0}, "id must be 1-127"),
    ({"segment": 0, "id": 1, "sign": 2}, "sign must be"),
    ({"segment": 0}, "needs segment, id"),
    ({"segment": 0, "id": 1, "drum_radius": -1}, "drum_radius"),
])
def test_bad_entries_are_clear_errors(entry, message):
    with pytest.raises(ServoMapError, match=message):
        parse_servo_map({"servos": {"a_servo": entry}})


def test_duplicate_ids_on_a_segment_are_refused():
    with pytest.raises(ServoMapError, match="two servos with id 3"):
        parse_servo_map({"servos": {"a": {"segment": 1, "id": 3}, "b": {"segment": 1, "id": 3}}})
    parse_servo_map({"servos": {"a": {"segment": 1, "id": 3}, "b": {"segment": 2, "id": 3}}})


def test_missing_servo_and_bad_baud():
    with pytest.raises(ServoMapError, match="no entry for"):
        parse_servo_map({"servos": {"a": {"segment": 1, "id": 3}}}).ordered_as(["b"])
    with pytest.raises(ServoMapError, match="not a Futaba rate"):
        parse_servo_map({"baud": 12345, "servos": {}})
    with pytest.raises(ServoMapError, match="expected a mapping"):
        parse_servo_map([])
