"""controller_node's safety over real DDS, fed by the test's own joint states: bad
targets refused with rate-limited logs, clamping, estop, stale joint states."""

import sys
import time

import numpy as np
import pytest

import hand_runtime as rt
from hand_description import load_hand
from hand_runtime.testing import NodeProcess, spin_until

HAND = load_hand("pupin")
JS = rt.msg_type("sensor_msgs/msg/JointState")


class Feed:
    def __init__(self, node):
        self.node, self.on = node, True
        self.q = np.full(HAND.n_joints, 0.2)
        self.pub = node.create_publisher(JS, "/hand/joint_states", 10)
        self.commands, self.diag = [], []
        node.create_subscription(JS, "/hand/actuator_commands",
                                 lambda m: self.commands.append((time.monotonic(),
                                                                 np.array(m.position))), 100)
        node.create_subscription(rt.msg_type("diagnostic_msgs/msg/DiagnosticArray"),
                                 "/diagnostics", self.diag.append, 10)
        self.targets = node.create_publisher(rt.msg_type("trajectory_msgs/msg/JointTrajectory"),
                                             "/hand/joint_targets", 10)
        self.estop = node.create_publisher(rt.msg_type("std_msgs/msg/Bool"), "/hand/estop",
                                           rt.qos_profile_latched)
        node.create_timer(0.004, self._tick)

    def _tick(self):
        if self.on:
            self.pub.publish(JS(name=HAND.joint_names, position=self.q,
                                velocity=np.zeros(HAND.n_joints)))

    def wait(self, s):
        spin_until(self.node, lambda: False, s)

    def commands_since(self, t):
        return [c for c in self.commands if c[0] >= t]

    def last_status(self):
        return [s for a in self.diag[-3:] for s in a.status if "controller" in s.name][-1]

    def target(self, names, positions, effort=()):
        traj = rt.msg_type("trajectory_msgs/msg/JointTrajectory")(joint_names=names)
        point = rt.msg_type("trajectory_msgs/msg/JointTrajectoryPoint")(
            positions=np.asarray(positions, float), effort=np.asarray(effort, float))
        point.time_from_start.nanosec = 100_000_000
        traj.points = [point]
        self.targets.publish(traj)


@pytest.fixture(scope="module")
def controller():
    with NodeProcess([sys.executable, "-m", "hand_control.controller_node", "--ros-args",
                      "-p", "diagnostics_period:=0.2"]) as proc:
        yield proc


@pytest.fixture
def feed(controller, rt_node):
    feed = Feed(rt_node)
    feed.estop.publish(rt.msg_type("std_msgs/msg/Bool")(data=False))
    assert spin_until(rt_node, lambda: len(feed.commands) > 20, 30), controller.output[-3000:]
    return feed


def test_bad_targets_are_refused_with_rate_limited_logs(feed, controller):
    before = controller.output.count("ignoring joint_targets")
    for _ in range(25):
        feed.target(["index_mcp"], [float("nan")])
        feed.target(["no_such_joint"], [0.1])
        feed.target(["index_mcp", "index_pip"], [0.1])
        feed.wait(0.04)
    feed.wait(0.3)
    logged = controller.output.count("ignoring joint_targets") - before
    assert 1 <= logged <= 3, controller.output[-2000:]  # 75 bad messages in ~1.3 s
    assert feed.last_status().message.startswith("running")
    servo_lo, servo_hi = HAND.ctrl_range.T
    for _, cmd in feed.commands_since(time.monotonic() - 1.0):
        assert np.all(cmd >= servo_lo) and np.all(cmd <= servo_hi)


def test_targets_beyond_the_limits_are_clamped(feed, controller):
    feed.target(["index_mcp", "index_pip"], [9.0, -9.0], effort=[50.0, 0.0])
    feed.wait(0.6)
    assert "clamped to the joint limits: index_mcp, index_pip" in controller.output
    servo_lo, servo_hi = HAND.ctrl_range.T
    for _, cmd in feed.commands_since(time.monotonic() - 0.3):
        assert np.all(cmd >= servo_lo) and np.all(cmd <= servo_hi)


def test_estop_stops_commanding_until_released(feed, controller):
    feed.estop.publish(rt.msg_type("std_msgs/msg/Bool")(data=True))
    feed.wait(0.3)
    t = time.monotonic()
    feed.wait(0.6)
    assert feed.commands_since(t) == []
    assert "estop" in feed.last_status().message
    feed.estop.publish(rt.msg_type("std_msgs/msg/Bool")(data=False))
    t = time.monotonic()
    assert spin_until(feed.node, lambda: len(feed.commands_since(t)) > 10, 5)


def test_stale_joint_states_hold_the_last_command_and_say_so(feed, controller):
    feed.wait(0.2)
    feed.on = False
    feed.wait(0.5)
    t = time.monotonic()
    feed.wait(0.5)
    held = feed.commands_since(t)
    assert len(held) > 50  # still commanding at its rate ...
    assert all(np.array_equal(c, held[0][1]) for _, c in held)  # ... the same command
    status = feed.last_status()
    assert "stale joint states" in status.message and status.level == status.WARN
    assert "stale joint states" in controller.output
    feed.on = True
    assert spin_until(feed.node, lambda: feed.last_status().message.startswith("running"), 5)
