"""Shared by the sim_node tests: a way to start the node and a probe node to watch it."""

import sys
import time

import numpy as np
import pytest

import hand_runtime as rt
from hand_description import load_hand
from hand_runtime.testing import NodeProcess, spin_until

HAND = load_hand("pupin")
JS = rt.msg_type("sensor_msgs/msg/JointState")


def sim_process(*params: str) -> NodeProcess:
    args = [a for p in params for a in ("-p", p)]
    return NodeProcess([sys.executable, "-m", "hand_sim.sim_node", "--ros-args", *args])


class Probe:
    """The test's own node: latest message per topic, publishers for commands."""

    def __init__(self, node):
        self.node = node
        self.latest = {}
        self.history = {}
        self.clock_samples = []
        for topic, type_name in [
            ("/hand/joint_states", "sensor_msgs/msg/JointState"),
            ("/hand/tendon_forces", "sensor_msgs/msg/JointState"),
            ("/hand/actuator_states", "sensor_msgs/msg/JointState"),
            ("/clock", "rosgraph_msgs/msg/Clock"),
            ("/tf", "tf2_msgs/msg/TFMessage"),
            *[(f"/hand/{f}/tip_wrench", "geometry_msgs/msg/WrenchStamped")
              for f in HAND.finger_names],
        ]:
            node.create_subscription(rt.msg_type(type_name), topic, self._store(topic), 50)
        self.commands = node.create_publisher(JS, "/hand/actuator_commands", 10)
        self.estop = node.create_publisher(rt.msg_type("std_msgs/msg/Bool"), "/hand/estop",
                                           rt.qos_profile_latched)
        self.reset = node.create_client(rt.srv_type("std_srvs/srv/Trigger"), "/hand/sim/reset")
        self.pause = node.create_client(rt.srv_type("std_srvs/srv/SetBool"), "/hand/sim/pause")

    def _store(self, topic):
        def callback(msg):
            self.latest[topic] = msg
            self.history.setdefault(topic, []).append(msg)
            if topic == "/clock":
                self.clock_samples.append(
                    (time.monotonic(), msg.clock.sec + msg.clock.nanosec * 1e-9))
        return callback

    clock_samples: list

    def clock_point(self, seconds, factor=1.0):
        """One (wall, sim) point heard over the next `seconds`: the /clock sample of least
        delivery delay (least wall - sim / factor), since a sample is only ever heard late
        (the probe not spun, the network), never early."""
        self.clock_samples = []
        self.wait(seconds)
        return min(self.clock_samples, key=lambda s: s[0] - s[1] / factor)

    def wait(self, seconds):
        spin_until(self.node, lambda: False, seconds)

    def joints(self):
        msg = self.latest["/hand/joint_states"]
        return dict(zip(msg.name, msg.position))

    def command(self, names, values):
        self.commands.publish(JS(name=list(names), position=np.asarray(values, dtype=float)))




@pytest.fixture(scope="session")
def start_sim():
    return sim_process


@pytest.fixture(scope="session")
def make_probe():
    return Probe
