"""Shared by the closed-loop tests: hand_sim and controller_node in their own processes,
and a probe node (the test's) that sends joint targets and records joint states."""

from __future__ import annotations

import sys
from types import SimpleNamespace

import numpy as np
import pytest

import hand_runtime as rt
from hand_description import load_hand
from hand_runtime.testing import NodeProcess, spin_until

HAND = load_hand("pupin")
J = HAND.joint_names
JS = rt.msg_type("sensor_msgs/msg/JointState")
TRAJ = rt.msg_type("trajectory_msgs/msg/JointTrajectory")
POINT = rt.msg_type("trajectory_msgs/msg/JointTrajectoryPoint")
FLEX = [i for i, n in enumerate(J) if n.endswith(("_mcp", "_pip", "_dip"))]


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
        node.create_subscription(rt.msg_type("diagnostic_msgs/msg/DiagnosticArray"),
                                 "/diagnostics", self.diagnostics.append, 50)
        self.targets = node.create_publisher(TRAJ, "/hand/joint_targets", 10)
        self.estop = node.create_publisher(rt.msg_type("std_msgs/msg/Bool"), "/hand/estop",
                                           rt.qos_profile_latched)
        self.reset_client = node.create_client(rt.srv_type("std_srvs/srv/Trigger"),
                                               "/hand/sim/reset")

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
        assert self.reset_client.wait_for_service(20)
        assert self.reset_client.call(rt.srv_type("std_srvs/srv/Trigger").Request(), 10).success
        self.wait(0.2)
        self.states.clear()
        assert spin_until(self.node, lambda: len(self.states) > 5, 20)

    def send(self, names, times, positions, velocities=None, efforts=None, start=None):
        msg = TRAJ(joint_names=list(names))
        if start is not None:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(round(start * 1e9)),
                                                                    1_000_000_000)
        for k, t in enumerate(times):
            point = POINT(positions=np.asarray(positions[k], float))
            if velocities is not None:
                point.velocities = np.asarray(velocities[k], float)
            if efforts is not None:
                point.effort = np.asarray(efforts[k], float)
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


@pytest.fixture(scope="session")
def loop():
    """The helpers above, for test modules (pytest's importlib mode imports no siblings)."""
    return SimpleNamespace(HAND=HAND, J=J, FLEX=FLEX, Probe=Probe, sim_process=sim_process,
                           controller_process=controller_process, closing_goal=closing_goal,
                           track_closing=track_closing, minimum_jerk=minimum_jerk)
