"""Shared by the closed-loop tests: hand_sim and controller_node in their own processes,
and a probe node (the test's) that sends joint targets and records joint states."""

from __future__ import annotations

import sys
from types import SimpleNamespace

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState as JS
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory as TRAJ
from trajectory_msgs.msg import JointTrajectoryPoint as POINT

from hand_description import load_hand
from hand_runtime.estop import LATCHED
from hand_runtime.testing import NodeProcess, call_service, spin_until

HAND = load_hand("pupin")
J = HAND.joint_names
FLEX = [i for i, n in enumerate(J) if n.endswith(("_mcp", "_pip", "_dip"))]


def floats(values) -> list[float]:
    """Python floats for a float64[] field (rclpy with ROS_PYTHON_CHECK_FIELDS=1 takes no
    numpy arrays)."""
    return np.asarray(values, dtype=float).tolist()


def sim_process(*params: str) -> NodeProcess:
    args = [a for p in ("scene:=empty", *params) for a in ("-p", p)]
    return NodeProcess([sys.executable, "-m", "hand_sim.sim_node", "--ros-args", *args])


def controller_process(*params: str) -> NodeProcess:
    args = [a for p in ("use_sim_time:=true", *params) for a in ("-p", p)]
    return NodeProcess([sys.executable, "-m", "hand_control.controller_node", "--ros-args",
                        *args])


def minimum_jerk(t: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Position and velocity of the 0 -> 1 minimum-jerk profile (the test's own oracle)."""
    s = np.clip(np.asarray(t, float) / duration, 0.0, 1.0)
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    return pos, vel


class Probe:
    def __init__(self, node):
        self.node = node
        self.states: list[tuple[float, np.ndarray]] = []
        self.commands: list[float] = []
        self.diagnostics: list = []
        node.create_subscription(JS, "/hand/joint_states", self._on_state, 100)
        node.create_subscription(JS, "/hand/actuator_commands", self._on_command, 100)
        node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 50)
        self.targets = node.create_publisher(TRAJ, "/hand/joint_targets", 10)
        self.estop = node.create_publisher(Bool, "/hand/estop", LATCHED)
        self.reset_client = node.create_client(Trigger, "/hand/sim/reset")

    def _on_state(self, msg):
        order = [list(msg.name).index(n) for n in J]
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self.states.append((stamp, np.asarray(msg.position)[order]))

    def _on_command(self, msg):
        self.commands.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

    def wait(self, seconds: float) -> None:
        spin_until(self.node, lambda: False, seconds)

    def wait_sim(self, seconds: float, timeout: float = 60.0) -> None:
        """Spin until `seconds` of sim time have passed (the sim may be slower than real)."""
        start = self.sim_time()
        assert spin_until(self.node, lambda: self.sim_time() >= start + seconds, timeout)

    def sim_time(self) -> float:
        return self.states[-1][0] if self.states else 0.0

    def q(self) -> np.ndarray:
        return self.states[-1][1]

    def reset(self) -> None:
        assert self.reset_client.wait_for_service(timeout_sec=20)
        before = self.sim_time()
        response = call_service(self.node, self.reset_client, Trigger.Request(), 10)
        assert response is not None and response.success
        # states from before the reset may still be in flight: wait for the clock to go back
        # (right after the sim started there is too little time to tell, nor to matter)
        assert before < 0.05 or spin_until(self.node, lambda: self.sim_time() < before, 20)
        self.states.clear()
        assert spin_until(self.node, lambda: len(self.states) > 5, 20)

    def send(self, names, times, positions, velocities=None, efforts=None, start=None):
        msg = TRAJ(joint_names=list(names))
        if start is not None:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(round(start * 1e9)),
                                                                    1_000_000_000)
        for k, t in enumerate(times):
            point = POINT(positions=floats(positions[k]))
            if velocities is not None:
                point.velocities = floats(velocities[k])
            if efforts is not None:
                point.effort = floats(efforts[k])
            point.time_from_start.sec, point.time_from_start.nanosec = divmod(
                int(round(t * 1e9)), 1_000_000_000)
            msg.points.append(point)
        self.targets.publish(msg)

    def history(self, since: float) -> tuple[np.ndarray, np.ndarray]:
        rows = [(t, q) for t, q in self.states if t >= since]
        return np.array([t for t, _ in rows]), np.array([q for _, q in rows])


def closing_goal() -> np.ndarray:
    """Every finger curled to mcp 1.2, pip 0.9, dip 0.3 rad: a posture the tendons can
    hold against the return springs (see the README on the reachable set)."""
    goal = np.zeros(len(J))
    for f in HAND.finger_names:
        goal[[J.index(f"{f}_{j}") for j in ("mcp", "pip", "dip")]] = (1.2, 0.9, 0.3)
    return goal


def track_closing(probe: Probe, duration: float, knots: int = 25) -> float:
    """Send a minimum-jerk closing of all fingers over `duration` s, starting 0.2 s of sim
    time from now; RMS error of the flexion joints against the test's own profile."""
    goal = closing_goal()
    start = probe.sim_time() + 0.2
    t = np.linspace(0.0, duration, knots)
    s, sd = minimum_jerk(t, duration)
    probe.send(J, t, goal[None] * s[:, None], goal[None] * sd[:, None], start=start)
    probe.wait_sim(duration + 0.5)
    stamps, qs = probe.history(start)
    inside = stamps <= start + duration
    want, _ = minimum_jerk(stamps[inside] - start, duration)
    err = goal[None, FLEX] * want[:, None] - qs[inside][:, FLEX]
    assert len(err) > 0.8 * duration * 250, "too few joint states recorded"
    return float(np.sqrt(np.mean(err ** 2)))


def assert_sole_publisher(node, topic: str) -> None:
    """Exactly one writer on `topic`: a second one means another test session drew the
    same ROS_DOMAIN_ID and its nodes would feed this test's oracle or controller."""
    import os

    writers = node.get_publishers_info_by_topic(topic)
    assert len(writers) == 1, (f"{len(writers)} publishers of {topic} on ROS_DOMAIN_ID "
                               f"{os.environ.get('ROS_DOMAIN_ID')}: "
                               f"{[(w.node_namespace, w.node_name) for w in writers]}")


@pytest.fixture(scope="session")
def loop():
    """The helpers above, for test modules (pytest's importlib mode imports no siblings)."""
    return SimpleNamespace(HAND=HAND, J=J, FLEX=FLEX, Probe=Probe, sim_process=sim_process,
                           assert_sole_publisher=assert_sole_publisher,
                           controller_process=controller_process, closing_goal=closing_goal,
                           track_closing=track_closing, minimum_jerk=minimum_jerk)
