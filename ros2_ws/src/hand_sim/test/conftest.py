"""Shared by the sim_node tests: a way to start the node and a probe node to watch it.

Waits are on what the sim reports (its sim time, its state), never on wall time alone:
on a loaded 2-core machine a wall-time sleep says nothing about how far the sim got."""

import sys
import time

import pytest
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState as JS
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger
from tf2_msgs.msg import TFMessage

from hand_description import load_hand
from hand_runtime.estop import LATCHED
from hand_runtime.testing import NodeProcess, call_service, spin_until

HAND = load_hand("pupin")
TIMEOUT = 60.0  # wall seconds any wait may take on a loaded machine before it fails


def sim_process(*params: str) -> NodeProcess:
    args = [a for p in params for a in ("-p", p)]
    return NodeProcess([sys.executable, "-m", "hand_sim.sim_node", "--ros-args", *args])


def stamp_ns(msg) -> int:
    """A sim topic's stamp, ns (Clock: its time; TFMessage: its first transform's)."""
    if isinstance(msg, Clock):
        t = msg.clock
    elif isinstance(msg, TFMessage):
        t = msg.transforms[0].header.stamp
    else:
        t = msg.header.stamp
    return t.sec * 1_000_000_000 + t.nanosec


class Probe:
    """The test's own node: latest message and history per topic, publishers for commands,
    clients for the sim's services."""

    def __init__(self, node):
        self.node = node
        self.latest = {}
        self.history = {}
        self.clock_samples = []  # (wall, sim) per /clock heard, s
        self._before_reset = {}  # per topic: stamps at or after this are from before a reset
        self.topics = {
            "/hand/joint_states": JS,
            "/hand/tendon_forces": JS,
            "/hand/actuator_states": JS,
            "/clock": Clock,
            "/tf": TFMessage,
            **{f"/hand/{f}/tip_wrench": WrenchStamped for f in HAND.finger_names},
        }
        for topic, msg_type in self.topics.items():
            # 4 s of state messages queue up while the test process is not run (a loaded
            # machine starves it for a while): none is lost meanwhile. /clock keeps only
            # its newest 50 ms: it is the probe's view of the sim's "now", which a backlog
            # would make late
            depth = {"/clock": 50, "/tf": 200}.get(topic, 1000)
            node.create_subscription(msg_type, topic, self._store(topic), depth)
        self.commands = node.create_publisher(JS, "/hand/actuator_commands", 10)
        self.estop = node.create_publisher(Bool, "/hand/estop", LATCHED)
        self.reset_client = node.create_client(Trigger, "/hand/sim/reset")
        self.pause_client = node.create_client(SetBool, "/hand/sim/pause")

    def _store(self, topic):
        def callback(msg):
            guard = self._before_reset.get(topic)
            if guard is not None:
                if stamp_ns(msg) >= guard:
                    return  # published before the reset, heard after it
                del self._before_reset[topic]  # the sim's new timeline from here on
            self.latest[topic] = msg
            self.history.setdefault(topic, []).append(msg)
            if topic == "/clock":
                self.clock_samples.append((time.monotonic(), stamp_ns(msg) * 1e-9))
        return callback

    # -- waiting -------------------------------------------------------------------------
    def wait(self, seconds):
        """Spin for `seconds` of wall time (only where nothing may happen meanwhile)."""
        spin_until(self.node, lambda: False, seconds)

    def wait_for(self, predicate, timeout=TIMEOUT):
        """Spin until predicate() holds; whether it did."""
        return spin_until(self.node, predicate, timeout)

    def sim_time(self):
        """Sim time of the latest /clock heard, s (0 before any)."""
        clock = self.latest.get("/clock")
        return stamp_ns(clock) * 1e-9 if clock else 0.0

    def wait_sim(self, seconds, timeout=TIMEOUT):
        """Spin until the sim has run `seconds` of sim time from now; whether it did."""
        start = self.sim_time()
        return self.wait_for(lambda: self.sim_time() >= start + seconds, timeout)

    def least_delayed(self, since_wall, factor=1.0):
        """(wall, sim) of the /clock sample heard since `since_wall` with least delivery
        delay (least wall - sim / factor): a sample is only ever heard late, never early."""
        samples = [s for s in self.clock_samples if s[0] >= since_wall]
        return min(samples, key=lambda s: s[0] - s[1] / factor) if samples else None

    # -- services ------------------------------------------------------------------------
    def call(self, client, request, timeout=TIMEOUT):
        """The service's response (None if none came in time), spinning meanwhile."""
        return call_service(self.node, client, request, timeout)

    def reset(self):
        """Reset the sim; from then on history and latest hold only what it published after
        the reset (sim time starts over, so older stamps tell the messages in flight). The
        sim runs 0.5 s first, so that its first stamps after the reset are older than any
        before it, and every topic with a publisher is heard first: one matched later than
        the others has no stamp to tell its messages in flight by."""
        def ready():
            return self.sim_time() >= 0.5 and all(
                topic in self.latest for topic in self.topics
                if self.node.count_publishers(topic))
        if not self.wait_for(ready):
            return False
        guards = {topic: stamp_ns(msg) for topic, msg in self.latest.items()}
        response = self.call(self.reset_client, Trigger.Request())
        if response is None or not response.success:
            return False
        self._before_reset = guards
        self.history.clear()
        self.latest.clear()
        self.clock_samples.clear()
        return True

    def set_paused(self, paused):
        return self.call(self.pause_client, SetBool.Request(data=paused))

    # -- state ---------------------------------------------------------------------------
    def joints(self):
        msg = self.latest["/hand/joint_states"]
        return dict(zip(msg.name, msg.position))

    def servos(self):
        msg = self.latest["/hand/actuator_states"]
        return dict(zip(msg.name, msg.position))

    def command(self, names, values, stamp_sec=0):
        msg = JS(name=list(names), position=[float(v) for v in values])
        msg.header.stamp.sec = stamp_sec
        self.commands.publish(msg)


@pytest.fixture(scope="session")
def start_sim():
    return sim_process


@pytest.fixture(scope="session")
def make_probe():
    return Probe
