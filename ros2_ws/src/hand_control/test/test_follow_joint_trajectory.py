"""The FollowJointTrajectory action, driven by a real rclpy ActionClient against
controller_node in its own process on hand_sim (MuJoCo) in another. Outcomes are judged
on the simulator's joint states, not on what the controller believes of them."""

import time
from types import SimpleNamespace

import numpy as np
import pytest
from action_msgs.msg import GoalStatus
from control_msgs.action import FollowJointTrajectory
from control_msgs.msg import JointTolerance
from rclpy.action import ActionClient
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectoryPoint

from hand_runtime.testing import spin_until

ACTION = "/hand/hand_control/follow_joint_trajectory"
INDEX = ["index_mcp", "index_pip", "index_dip"]
REACH = (1.0, 0.6, 0.0)  # an index posture the tendons hold (see test_closed_loop)
GOAL_TOLERANCE = 0.05    # rad, the controller's default
RATE = 250.0             # Hz, the controller's default
Result = FollowJointTrajectory.Result


@pytest.fixture(scope="module")
def hand(loop):
    with loop.sim_process() as sim, loop.controller_process() as ctl:
        yield SimpleNamespace(sim=sim, ctl=ctl)


class Arm:
    """The test's side: the sim's joint states and commands (Probe) and an action client."""

    def __init__(self, node, probe, hand, joint_names):
        self.node, self.probe, self.hand, self.names = node, probe, hand, joint_names
        self.client = ActionClient(node, FollowJointTrajectory, ACTION)
        self.feedback = []

    def goal(self, names, times, positions, goal_tolerance=None, path_tolerance=None,
             goal_time=0.0):
        goal = FollowJointTrajectory.Goal()
        goal.trajectory.joint_names = list(names)
        for t, pos in zip(times, positions):
            point = JointTrajectoryPoint(positions=[float(p) for p in pos])
            point.time_from_start.sec, point.time_from_start.nanosec = divmod(
                int(round(t * 1e9)), 1_000_000_000)
            goal.trajectory.points.append(point)
        for field, tolerance in (("goal_tolerance", goal_tolerance),
                                 ("path_tolerance", path_tolerance)):
            if tolerance is not None:
                setattr(goal, field, [JointTolerance(name=n, position=float(tolerance))
                                      for n in names])
        goal.goal_time_tolerance.sec, goal.goal_time_tolerance.nanosec = divmod(
            int(round(goal_time * 1e9)), 1_000_000_000)
        return goal

    def send(self, goal):
        """The goal handle once the server answered (accepted or not)."""
        future = self.client.send_goal_async(goal, feedback_callback=self.feedback.append)
        assert spin_until(self.node, future.done, 20), self.hand.ctl.output[-2000:]
        return future.result()

    def result(self, handle, timeout=60.0):
        """(status, result, sim time when it came)."""
        future = handle.get_result_async()
        assert spin_until(self.node, future.done, timeout), self.hand.ctl.output[-3000:]
        return future.result().status, future.result().result, self.probe.sim_time()

    def joint(self, name):
        """The sim's latest position of joint `name`."""
        return self.probe.q()[self.names.index(name)]

    def accepted_eventually(self, goal, timeout):
        """Send `goal` until one is accepted (the node may not have seen a change yet)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.send(goal).accepted:
                return True
            self.probe.wait(0.1)
        return False

    def until_sim(self, predicate, timeout=30.0):
        assert spin_until(self.node, predicate, timeout), self.hand.ctl.output[-2000:]


@pytest.fixture
def arm(hand, rt_node, loop):
    probe = loop.Probe(rt_node)
    arm = Arm(rt_node, probe, hand, loop.J)
    assert spin_until(rt_node, lambda: len(probe.states) > 0, 60), hand.sim.output[-2000:]
    assert arm.client.wait_for_server(timeout_sec=30), hand.ctl.output[-2000:]
    loop.assert_sole_publisher(rt_node, "/hand/joint_states")  # one timeline in the oracle
    probe.estop.publish(Bool(data=False))
    probe.reset()  # the controller holds the reset posture (its clock went back)
    assert spin_until(rt_node, lambda: len(probe.commands) > 10, 30), hand.ctl.output[-2000:]
    return arm


def seconds(stamp):
    return stamp.sec + 1e-9 * stamp.nanosec


def feedback_times(arm, handle):
    """Header stamps of this goal's feedback: the controller's clock (sim time)."""
    return np.array([seconds(f.feedback.header.stamp) for f in arm.feedback
                     if bytes(f.goal_id.uuid) == bytes(handle.goal_id.uuid)])


def index_q(arm, since, until=np.inf):
    stamps, qs = arm.probe.history(since)
    keep = stamps <= until
    return stamps[keep], qs[keep][:, [arm.names.index(n) for n in INDEX]]


def test_a_goal_succeeds_with_the_sim_inside_goal_tolerance_and_the_loop_keeps_running(arm):
    """SUCCEEDED no earlier than the last point, the sim's index then within the goal
    tolerance of it and staying there; feedback at a steady rate with names and stamps;
    the control loop kept commanding while the goal executed (the action server does not
    block it)."""
    handle = arm.send(arm.goal(INDEX, [0.8], [REACH]))
    assert handle.accepted
    status, result, seen_at = arm.result(handle)
    assert (status, result.error_code) == (GoalStatus.STATUS_SUCCEEDED, Result.SUCCESSFUL), \
        result.error_string
    # Times on the controller's clock (sim time): the acceptance stamp and the feedback,
    # sent until the goal ended. That clock follows /clock and lags the sim's own stamps
    # under load (0.8 s seen on a loaded 2-core machine).
    start, fb_times = seconds(handle.stamp), feedback_times(arm, handle)
    done_at = fb_times[-1] + 0.05  # the success came within one feedback period
    assert fb_times[-1] >= start + 0.8 - 0.1, (start, fb_times[-1])  # not early
    # The sim when the success reached this node (its newest joint state then, on the
    # sim's own stamps: the controller decided on one no newer) and once settled, 0.5 s
    # later: a success declared early finds the index still on its way.
    at_success = max(done_at, seen_at)
    arm.until_sim(lambda: arm.probe.sim_time() >= at_success + 0.5)
    stamps, q = index_q(arm, start)
    for when in (at_success, at_success + 0.5):
        now = q[np.searchsorted(stamps, when, side="right") - 1]
        assert np.max(np.abs(now - REACH)) < GOAL_TOLERANCE, (when - at_success, now)
    # the loop ran through the goal: commands stamped while it executed, the hand moved
    during = [t for t in arm.probe.commands if start <= t <= done_at]
    assert len(during) >= 0.3 * RATE * (done_at - start), (len(during), done_at - start)
    assert np.max(np.abs(q[0] - REACH)) > GOAL_TOLERANCE, q[0]
    fb = [f.feedback for f in arm.feedback]
    assert len(fb) >= 8 and all(list(f.joint_names) == INDEX for f in fb)
    assert np.all(np.diff(fb_times) > 0) and 0.04 <= np.median(np.diff(fb_times)) <= 0.08
    last = fb[-1]
    np.testing.assert_allclose(np.subtract(last.desired.positions, last.actual.positions),
                               last.error.positions, atol=1e-12)


def test_an_unknown_joint_is_rejected_as_invalid_joints(arm):
    """A goal naming a joint the hand does not have is rejected; the log gives the code."""
    handle = arm.send(arm.goal(["index_mcp", "sixth_finger_mcp"], [0.5], [(0.5, 0.5)]))
    assert not handle.accepted
    assert spin_until(arm.node, lambda: "INVALID_JOINTS" in arm.hand.ctl.output, 5)
    assert "sixth_finger_mcp" in arm.hand.ctl.output


def test_a_tolerance_nothing_can_meet_ends_goal_tolerance_violated(arm):
    """A micro-radian goal tolerance on three joints: aborted GOAL_TOLERANCE_VIOLATED, only
    after the last point's time plus the goal time tolerance."""
    handle = arm.send(arm.goal(INDEX, [0.5], [REACH], goal_tolerance=1e-6, goal_time=0.3))
    status, result, _ = arm.result(handle)
    assert (status, result.error_code) == (GoalStatus.STATUS_ABORTED,
                                           Result.GOAL_TOLERANCE_VIOLATED)
    assert "index_" in result.error_string
    last = feedback_times(arm, handle)[-1]  # feedback went on while the goal did
    assert last >= seconds(handle.stamp) + 0.5 + 0.3 - 0.1, (seconds(handle.stamp), last)


def test_a_path_tolerance_left_aborts_before_the_end_and_the_hand_stops(arm):
    """1e-4 rad of path tolerance on a move: PATH_TOLERANCE_VIOLATED well before the last
    point, and the sim's index does not go on toward the goal (the controller holds)."""
    handle = arm.send(arm.goal(INDEX, [2.0], [REACH], path_tolerance=1e-4))
    status, result, done_at = arm.result(handle)
    assert (status, result.error_code) == (GoalStatus.STATUS_ABORTED,
                                           Result.PATH_TOLERANCE_VIOLATED)
    times = feedback_times(arm, handle)
    assert not len(times) or times[-1] < seconds(handle.stamp) + 1.0, times
    arm.until_sim(lambda: arm.probe.sim_time() >= done_at + 1.5)
    _, q = index_q(arm, done_at)
    assert np.all(q[:, 0] < 0.5 * REACH[0]), q[:, 0].max()  # it never went on to the goal


def test_cancel_ends_canceled_and_the_hand_holds(arm):
    """A cancel mid-motion: CANCELED, and the sim's index stays near where it was then
    instead of going on to the goal."""
    handle = arm.send(arm.goal(["index_mcp"], [3.0], [(1.4,)]))
    assert handle.accepted
    arm.until_sim(lambda: arm.joint("index_mcp") > 0.3)
    at_cancel = arm.joint("index_mcp")
    cancel = handle.cancel_goal_async()
    assert spin_until(arm.node, cancel.done, 10)
    assert len(cancel.result().goals_canceling) == 1
    status, result, done_at = arm.result(handle)
    assert status == GoalStatus.STATUS_CANCELED and result.error_code == Result.SUCCESSFUL
    arm.until_sim(lambda: arm.probe.sim_time() >= done_at + 2.0)
    # it stays by where it was (over DDS on a loaded machine it may swing for a second
    # or two before it settles, as after any stop) instead of going on to 1.4
    _, q = index_q(arm, done_at + 0.5)
    assert np.max(np.abs(q[:, 0] - at_cancel)) < 0.15, (at_cancel, q[:, 0].min(),
                                                        q[:, 0].max())


def test_estop_aborts_the_goal_and_refuses_new_ones(arm):
    """Estop mid-motion: the goal is ABORTED (error string says estop); while it lasts new
    goals are rejected."""
    handle = arm.send(arm.goal(["index_mcp"], [3.0], [(1.4,)]))
    arm.until_sim(lambda: arm.joint("index_mcp") > 0.2)
    arm.probe.estop.publish(Bool(data=True))
    try:
        status, result, _ = arm.result(handle)
        assert status == GoalStatus.STATUS_ABORTED and "estop" in result.error_string
        assert not arm.send(arm.goal(["index_mcp"], [1.0], [(0.5,)])).accepted
    finally:
        arm.probe.estop.publish(Bool(data=False))
    assert arm.accepted_eventually(arm.goal(["index_mcp"], [0.5], [(0.5,)]), 10)


def test_a_new_goal_or_a_topic_message_pre_empts_the_goal(arm):
    """A second goal aborts the first and runs to success; a joint_targets message on the
    goal's joints aborts it too (the topic and the action drive the same trajectory)."""
    first = arm.send(arm.goal(["index_mcp"], [3.0], [(1.4,)]))
    second = arm.send(arm.goal(INDEX, [0.6], [REACH]))
    status, result, _ = arm.result(first)
    assert status == GoalStatus.STATUS_ABORTED and "pre-empted" in result.error_string
    status, result, _ = arm.result(second)
    assert status == GoalStatus.STATUS_SUCCEEDED
    third = arm.send(arm.goal(["index_mcp"], [3.0], [(1.4,)]))
    arm.probe.send(["index_mcp"], [0.5], [[0.5]])
    status, result, _ = arm.result(third)
    assert status == GoalStatus.STATUS_ABORTED and "joint_targets" in result.error_string
