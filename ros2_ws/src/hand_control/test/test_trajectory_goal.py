"""FollowJointTrajectory goal logic without middleware: which goals are refused with which
error code, how tolerances resolve, and when a goal succeeds or fails, judged on
measured states the test makes up (so the expected outcome is known in closed form)."""

import numpy as np
import pytest
from control_msgs.action import FollowJointTrajectory

from hand_control import trajectory_goal as tg
from hand_control.trajectory import TrajectoryFollower, TrajectoryPoint

NAMES = ["a", "b", "c"]
LO, HI = np.array([0.0, -1.0, -2.0]), np.array([1.5, 1.0, 2.0])
DEFAULTS = tg.DefaultTolerances(path_position=0.0, goal_position=0.05, goal_velocity=0.05,
                                goal_time=0.5)


def follower():
    f = TrajectoryFollower(NAMES, LO, HI, 100.0, 1e4, 0.3)
    f.hold(np.zeros(3), 0.0)
    return f


def goal_state(names=("a",), points=(TrajectoryPoint(1.0, [1.0]),), **tolerances):
    """A goal started at t = 0 on the follower, as the node starts one."""
    f = follower()
    checked = tg.check_goal(f, 0.0, None, list(names), list(points), DEFAULTS, **tolerances)
    end = f.set(0.0, None, list(names), list(points))
    return f, tg.GoalState(list(names), checked.joints, end, checked.tolerances)


def judge(f, state, t, actual, actual_velocity=None):
    ref = f.sample(t)
    qd = np.zeros(3) if actual_velocity is None else np.asarray(actual_velocity, float)
    return state.update(t, ref.position, ref.velocity, ref.acceleration,
                        np.asarray(actual, float), qd)


def test_error_codes_are_those_of_control_msgs():
    result = FollowJointTrajectory.Result
    assert len(tg.CODE_NAMES) == 6
    for code, name in tg.CODE_NAMES.items():
        assert getattr(result, name) == code == getattr(tg, name)


@pytest.mark.parametrize("names,points,code", [
    (["zz"], [TrajectoryPoint(1.0, [0.0])], tg.INVALID_JOINTS),
    (["a", "a"], [TrajectoryPoint(1.0, [0.0, 0.0])], tg.INVALID_JOINTS),
    ([], [TrajectoryPoint(1.0, [])], tg.INVALID_JOINTS),
    (["a"], [], tg.INVALID_GOAL),
    (["a"], [TrajectoryPoint(1.0, [np.nan])], tg.INVALID_GOAL),
    (["a", "b"], [TrajectoryPoint(1.0, [0.0])], tg.INVALID_GOAL),
    (["a"], [TrajectoryPoint(1.0, [0.1]), TrajectoryPoint(0.5, [0.2])], tg.INVALID_GOAL),
])
def test_bad_goals_are_refused_with_their_error_code(names, points, code):
    with pytest.raises(tg.GoalRejected) as exc:
        tg.check_goal(follower(), 0.0, None, names, points, DEFAULTS)
    assert exc.value.error_code == code and str(exc.value)


def test_a_stamped_trajectory_that_ended_before_it_came_is_an_old_header():
    with pytest.raises(tg.GoalRejected) as exc:
        tg.check_goal(follower(), 10.0, 5.0, ["a"], [TrajectoryPoint(1.0, [0.5])], DEFAULTS)
    assert exc.value.error_code == tg.OLD_HEADER_TIMESTAMP
    # one that is still running when it arrives is fine
    tg.check_goal(follower(), 10.0, 9.5, ["a"], [TrajectoryPoint(1.0, [0.5])], DEFAULTS)


def test_positions_beyond_the_limits_are_clamped_as_on_the_topic():
    checked = tg.check_goal(follower(), 0.0, None, ["a", "b"],
                            [TrajectoryPoint(1.0, [9.0, 0.5])], DEFAULTS)
    assert checked.clamped == ("a",)


def test_tolerances_resolve_as_joint_trajectory_controller():
    tol = tg.resolve_tolerances(
        ["a", "b", "c"], NAMES, DEFAULTS,
        path=[tg.JointTolerance("a", 0.1), tg.JointTolerance("c", -1.0)],
        goal=[tg.JointTolerance("b", 0.0, 0.2), tg.JointTolerance("c", -1.0, -1.0)],
        goal_time=0.0)
    np.testing.assert_allclose(tol.path[:, 0], [0.1, 0.0, 0.0])  # given, default 0, erased
    np.testing.assert_allclose(tol.goal[:, 0], [0.05, 0.05, 0.0])  # default, default, erased
    np.testing.assert_allclose(tol.goal[:, 1], [0.05, 0.2, 0.0])
    assert tol.goal_time == DEFAULTS.goal_time  # 0 in the goal: the default
    assert tg.resolve_tolerances(["a"], NAMES, DEFAULTS, (), (), 2.0).goal_time == 2.0


@pytest.mark.parametrize("kwargs,code", [
    ({"goal": [tg.JointTolerance("a", -0.5)]}, tg.INVALID_GOAL),
    ({"path": [tg.JointTolerance("zz", 0.1)]}, tg.INVALID_JOINTS),
    ({"goal_time": -1.0}, tg.INVALID_GOAL),
])
def test_illegal_tolerances_are_refused(kwargs, code):
    with pytest.raises(tg.GoalRejected) as exc:
        tg.check_goal(follower(), 0.0, None, ["a"], [TrajectoryPoint(1.0, [0.5])], DEFAULTS,
                      **kwargs)
    assert exc.value.error_code == code


def test_a_tolerance_on_a_joint_the_goal_does_not_move_is_not_judged():
    f, state = goal_state(goal=[tg.JointTolerance("b", 1e-9)])
    assert judge(f, state, 1.0, [1.0, 0.7, 0.0]).status == "succeeded"


def test_within_goal_tolerance_at_the_last_point_succeeds():
    f, state = goal_state()
    assert judge(f, state, 0.5, [0.3, 0.0, 0.0]) is None  # moving, no path tolerance
    assert judge(f, state, 1.0, [0.97, 0.0, 0.0]).status == "succeeded"
    assert not state.active


def test_too_fast_at_the_end_is_outside_the_goal_velocity_tolerance():
    f, state = goal_state()
    assert judge(f, state, 1.0, [1.0, 0, 0], actual_velocity=[0.2, 0, 0]) is None
    assert judge(f, state, 1.1, [1.0, 0, 0], actual_velocity=[0.01, 0, 0]).status == "succeeded"


def test_outside_the_goal_tolerance_past_the_goal_time_fails():
    f, state = goal_state()
    assert judge(f, state, 1.0, [0.9, 0.0, 0.0]) is None
    assert judge(f, state, 1.0 + 0.49, [0.9, 0.0, 0.0]) is None  # still within goal_time
    out = judge(f, state, 1.0 + 0.51, [0.9, 0.0, 0.0])
    assert (out.status, out.error_code) == ("aborted", tg.GOAL_TOLERANCE_VIOLATED)
    assert "a position error +0.1000" in out.error_string


def test_no_goal_time_waits_for_the_goal_tolerance():
    f = follower()
    defaults = tg.DefaultTolerances(goal_time=0.0)
    checked = tg.check_goal(f, 0.0, None, ["a"], [TrajectoryPoint(1.0, [1.0])], defaults)
    state = tg.GoalState(["a"], checked.joints, f.set(0.0, None, ["a"],
                                                      [TrajectoryPoint(1.0, [1.0])]),
                         checked.tolerances)
    assert judge(f, state, 100.0, [0.9, 0, 0]) is None
    assert judge(f, state, 101.0, [1.0, 0, 0]).status == "succeeded"


def test_leaving_the_path_tolerance_while_moving_fails_at_once():
    f, state = goal_state(path=[tg.JointTolerance("a", 0.05)])
    assert judge(f, state, 0.5, [f.sample(0.5).position[0] - 0.04, 0, 0]) is None
    out = judge(f, state, 0.6, [f.sample(0.6).position[0] - 0.06, 0, 0])
    assert (out.status, out.error_code) == ("aborted", tg.PATH_TOLERANCE_VIOLATED)


def test_an_erased_goal_tolerance_succeeds_wherever_the_joint_is():
    f, state = goal_state(goal=[tg.JointTolerance("a", -1.0, -1.0)])
    assert judge(f, state, 1.0, [0.0, 0, 0], actual_velocity=[3.0, 0, 0]).status == "succeeded"


def test_cancel_and_abort_end_it_once():
    _, state = goal_state()
    state.request_cancel()
    assert state.active and state.cancel_requested
    out = state.cancel()
    assert (out.status, out.error_code) == ("canceled", tg.SUCCESSFUL)
    assert state.abort(tg.INVALID_GOAL, "late") is None and state.outcome is out
