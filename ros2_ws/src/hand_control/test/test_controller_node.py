"""controller_node's safety over real rclpy, fed by the test's own joint states: bad
targets refused with rate-limited logs, clamping, estop, stale joint states, what it
reports of the measured tendons and servos."""

import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState as JS
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hand_description import load_hand
from hand_runtime.estop import LATCHED
from hand_runtime.testing import NodeProcess, spin_until

HAND = load_hand("pupin")


def stamp_seconds(header):
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


class Feed:
    def __init__(self, node):
        self.node, self.on = node, True
        self.q = np.full(HAND.n_joints, 0.2)
        self.pub = node.create_publisher(JS, "/hand/joint_states", 10)
        self.commands, self.diag = [], []
        self.command_stamps = []  # the controller's clock (wall time here) per command
        node.create_subscription(JS, "/hand/actuator_commands", self._on_command, 100)
        node.create_subscription(DiagnosticArray, "/diagnostics", self.diag.append, 10)
        self.targets = node.create_publisher(JointTrajectory, "/hand/joint_targets", 10)
        self.estop = node.create_publisher(Bool, "/hand/estop", LATCHED)
        self.tendons = node.create_publisher(JS, "/hand/tendon_forces", 10)
        self.servos = node.create_publisher(JS, "/hand/actuator_states", 10)
        node.create_timer(0.004, self._tick)

    def _tick(self):
        if self.on:
            self.pub.publish(JS(name=HAND.joint_names, position=self.q.tolist(),
                                velocity=[0.0] * HAND.n_joints))

    def wait(self, s):
        spin_until(self.node, lambda: False, s)

    def _on_command(self, msg):
        self.commands.append((time.monotonic(), np.array(msg.position)))
        self.command_stamps.append(stamp_seconds(msg.header))

    def commands_since(self, t):
        return [c for c in self.commands if c[0] >= t]

    def last_status(self):
        found = [s for a in self.diag[-3:] for s in a.status if "controller" in s.name]
        return found[-1] if found else None

    def says(self, text):
        """The controller's latest /diagnostics message contains `text`."""
        status = self.last_status()
        return status is not None and text in status.message

    def target(self, names, positions, effort=()):
        traj = JointTrajectory(joint_names=names)
        point = JointTrajectoryPoint(positions=[float(p) for p in positions],
                                     effort=[float(e) for e in effort])
        point.time_from_start.nanosec = 100_000_000
        traj.points = [point]
        self.targets.publish(traj)


@pytest.fixture(scope="module")
def controller():
    with NodeProcess([sys.executable, "-m", "hand_control.controller_node", "--ros-args",
                      "-p", "diagnostics_period:=0.2"]) as proc:
        yield proc


@pytest.fixture
def feed(controller, rt_node, loop):
    feed = Feed(rt_node)
    feed.estop.publish(Bool(data=False))
    assert spin_until(rt_node, lambda: len(feed.commands) > 20, 30), controller.output[-3000:]
    loop.assert_sole_publisher(rt_node, "/hand/joint_states")  # the feed, nobody else
    return feed


def test_bad_targets_are_refused_with_rate_limited_logs(feed, controller):
    def logged():
        return controller.output.count("ignoring joint_targets") - before

    before = controller.output.count("ignoring joint_targets")
    for _ in range(25):
        feed.target(["index_mcp"], [float("nan")])
        feed.target(["no_such_joint"], [0.1])
        feed.target(["index_mcp", "index_pip"], [0.1])
        feed.wait(0.04)
    assert spin_until(feed.node, lambda: logged() >= 1, 5), controller.output[-2000:]
    assert logged() <= 3, controller.output[-2000:]  # 75 bad messages in ~1.3 s
    assert feed.last_status().message.startswith("running")
    servo_lo, servo_hi = HAND.ctrl_range.T
    for _, cmd in feed.commands_since(time.monotonic() - 1.0):
        assert np.all(cmd >= servo_lo) and np.all(cmd <= servo_hi)


def test_targets_beyond_the_limits_are_clamped(feed, controller):
    t = time.monotonic()
    feed.target(["index_mcp", "index_pip"], [9.0, -9.0], effort=[50.0, 0.0])
    assert spin_until(feed.node, lambda: "clamped to the joint limits: index_mcp, index_pip"
                      in controller.output, 5), controller.output[-2000:]
    assert spin_until(feed.node, lambda: len(feed.commands_since(t)) > 100, 10)
    servo_lo, servo_hi = HAND.ctrl_range.T
    for _, cmd in feed.commands_since(t):
        assert np.all(cmd >= servo_lo) and np.all(cmd <= servo_hi)


def test_estop_stops_commanding_until_released(feed, controller):
    feed.estop.publish(Bool(data=True))
    try:
        assert spin_until(feed.node, lambda: feed.says("estop"), 5)
        stopped = stamp_seconds(feed.diag[-1].header)  # the controller had the estop then
        feed.wait(0.6)
        # by the controller's own stamps: commands still queued here from before are not
        # commands after the estop
        assert [s for s in feed.command_stamps if s > stopped] == []
    finally:
        feed.estop.publish(Bool(data=False))
    t = time.monotonic()
    assert spin_until(feed.node, lambda: len(feed.commands_since(t)) > 10, 5)


def test_stale_joint_states_hold_the_last_command_and_say_so(feed, controller):
    feed.on = False
    assert spin_until(feed.node, lambda: feed.says("stale"), 5)
    stale = stamp_seconds(feed.diag[-1].header)  # the controller was holding by then

    def held():  # by the controller's stamps, not when they reach this busy process
        return [c for (_, c), s in zip(feed.commands, feed.command_stamps) if s > stale]

    assert spin_until(feed.node, lambda: len(held()) > 50, 5)  # still commanding ...
    assert all(np.array_equal(c, held()[0]) for c in held())  # ... the same command
    status = feed.last_status()
    assert "stale joint states" in status.message and status.level == status.WARN
    assert "stale joint states" in controller.output
    feed.on = True
    assert spin_until(feed.node, lambda: feed.says("running"), 5)


def test_diagnostics_report_the_measured_tendons_and_servos(feed, controller):
    """The polled tendon_forces and actuator_states reach /diagnostics: the largest measured
    tension, and how far the measured drums are from the last command."""
    tension = np.linspace(0.5, 7.5, HAND.n_tendons)
    drums = np.full(len(HAND.servo_names), 0.3)
    for _ in range(3):  # a few, as a publisher at rate would
        feed.tendons.publish(JS(name=HAND.tendon_names, effort=tension.tolist(),
                                position=[0.0] * HAND.n_tendons))
        feed.servos.publish(JS(name=HAND.servo_names, position=drums.tolist()))
        feed.wait(0.05)

    def values():
        status = feed.last_status()
        return {kv.key: kv.value for kv in status.values} if status else {}

    assert spin_until(feed.node, lambda: "max_drum_lag_rad" in values(), 5), values()
    writers = [(w.node_namespace, w.node_name) for topic in ("/hand/tendon_forces",
               "/hand/actuator_states") for w in feed.node.get_publishers_info_by_topic(topic)]
    assert float(values()["measured_max_tension_N"]) == pytest.approx(7.5), writers
    last = feed.commands[-1][1]
    assert float(values()["max_drum_lag_rad"]) == pytest.approx(
        np.max(np.abs(last - drums)), abs=0.05)


def test_the_action_is_named_under_the_node_as_joint_trajectory_controller_names_it(
        controller, rt_node):
    """~/follow_joint_trajectory: /hand/hand_control/... by default, and it follows a
    namespace or node-name remap (-r __ns:=/left_hand -r __node:=ctl)."""
    from rclpy.action import get_action_names_and_types

    def actions():
        return dict(get_action_names_and_types(rt_node))

    want = ["control_msgs/action/FollowJointTrajectory"]
    with NodeProcess([sys.executable, "-m", "hand_control.controller_node", "--ros-args",
                      "-r", "__ns:=/left_hand", "-r", "__node:=ctl"]) as other:
        names = ("/left_hand/ctl/follow_joint_trajectory",
                 "/hand/hand_control/follow_joint_trajectory")
        assert spin_until(rt_node, lambda: all(actions().get(n) == want for n in names),
                          30), (actions(), other.output[-2000:])


def test_a_limit_cannot_be_changed_at_run_time_where_it_would_be_ignored(feed, controller):
    """The controller reads its limits at start: `param set max_effort` is refused (rclpy's
    read-only reason), never "successful" while the old limit stays in force."""
    from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from hand_runtime.testing import call_service

    client = feed.node.create_client(SetParameters, "/hand/hand_control/set_parameters")
    request = SetParameters.Request(parameters=[ParameterMsg(
        name="max_effort", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                double_value=50.0))])
    response = call_service(feed.node, client, request, timeout=20)
    assert response is not None, controller.output[-3000:]
    (result,) = response.results
    assert not result.successful and "read-only" in result.reason, result.reason
