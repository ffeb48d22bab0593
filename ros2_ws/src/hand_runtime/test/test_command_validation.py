import numpy as np
import pytest

from hand_runtime.command_validation import CommandRejected, CommandValidator, StampOrder

V = CommandValidator(["a", "b", "c"], [-1, -1, 0], [1, 1, 2])


def test_named_subset_maps_to_indices():
    cmd = V.check(["c", "a"], [1.5, 0.5])
    assert cmd.indices.tolist() == [2, 0] and cmd.values.tolist() == [1.5, 0.5]
    assert cmd.clamped == ()


def test_values_outside_limits_are_clamped_and_reported():
    cmd = V.check(["a", "c"], [5.0, -3.0])
    assert cmd.values.tolist() == [1.0, 0.0] and cmd.clamped == ("a", "c")


def test_positional_when_no_names():
    assert V.check([], [0.1, 0.2, 0.3]).indices.tolist() == [0, 1, 2]


@pytest.mark.parametrize("names, values, why", [
    (["a", "zz"], [0, 0], "unknown"),
    (["a"], [0, 1], "1 names but 2 values"),
    (["a"], [np.nan], "NaN"),
    (["a"], [np.inf], "NaN or infinite"),
    ([], [0.0], "no names"),
    (["a", "a"], [0, 0], "twice"),
])
def test_bad_messages_are_refused_whole(names, values, why):
    with pytest.raises(CommandRejected, match=why):
        V.check(names, values)


def test_out_of_order_stamps_are_refused_unstamped_pass():
    order = StampOrder()
    order.check(2_000)
    order.check(2_000)  # equal is not older
    with pytest.raises(CommandRejected, match="out of order"):
        order.check(1_000)
    order.check(0)
    order.check(3_000)
    order.reset()
    order.check(1_000)


def test_commands_in_flight_across_a_clock_reset_do_not_block_the_new_timeline():
    # A simulator reset sends sim time from 18.5 s back to 0 while commands stamped at
    # 18.5 s are still in flight: refused, and the new timeline's commands pass.
    order = StampOrder()
    order.check(18_500_000_000, now_ns=18_500_000_000)
    order.reset(clock_went_back_from_ns=18_500_000_000)
    with pytest.raises(CommandRejected, match="before the clock went back"):
        order.check(18_504_000_000, now_ns=2_000_000)
    order.check(4_000_000, now_ns=4_000_000)
    order.check(8_000_000, now_ns=8_000_000)
    with pytest.raises(CommandRejected, match="out of order"):
        order.check(6_000_000, now_ns=8_000_000)  # order still holds on the new timeline


def test_wall_clock_stamps_pass_a_sim_clock_reset():
    # A controller on wall time: its stamps are not on the clock that went back.
    wall = 1_797_000_000_000_000_000
    order = StampOrder()
    order.check(wall, now_ns=18_500_000_000)
    order.reset(clock_went_back_from_ns=18_500_000_000)
    order.check(wall + 4_000_000, now_ns=0)


def test_a_second_reset_keeps_refusing_what_was_stamped_before_the_first():
    order = StampOrder()
    order.check(18_500_000_000, now_ns=18_500_000_000)
    order.reset(clock_went_back_from_ns=18_500_000_000)
    order.reset(clock_went_back_from_ns=2_000_000)  # again, before anything was accepted
    with pytest.raises(CommandRejected, match="before the clock went back"):
        order.check(18_504_000_000, now_ns=1_000_000)
    order.check(4_000_000, now_ns=4_000_000)


def test_a_reset_of_a_clock_the_stamps_are_not_on_arms_nothing():
    # A sim that yielded /clock to another: its controller's stamps follow the other clock.
    order = StampOrder()
    order.check(21_000_000_000, now_ns=21_000_000_000)
    order.reset(clock_went_back_from_ns=None)
    order.check(21_140_000_000, now_ns=6_000_000)
