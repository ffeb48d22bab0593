"""Namespaces: -r __ns:=/left_hand gives a second hand beside the default /hand one; the
sim steps on the steady clock, so use_sim_time:=true still publishes. The sims run on
wheel rclpy (Fast DDS) on loopback, as `hand launch` runs them."""

import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState as JS
from std_srvs.srv import SetBool
from tf2_msgs.msg import TFMessage

from hand_runtime.testing import NodeProcess, call_service, spin_until, wait_for

TIMEOUT = 60.0


def _sim(*ros_args: str) -> NodeProcess:
    return NodeProcess([sys.executable, "-m", "hand_sim.sim_node", "--ros-args",
                        "-p", "tf_rate:=0.0", "-p", "publish_rate:=50.0", *ros_args])


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_two_sims_side_by_side_in_their_namespaces(rt_node):
    """Two sims in /hand and /left_hand keep nodes, topics and services apart; pausing one stops only it."""
    states = {"/hand": [], "/left_hand": []}
    for ns, got in states.items():
        rt_node.create_subscription(JS, f"{ns}/joint_states", got.append, 10)
    left_pause = rt_node.create_client(SetBool, "/left_hand/sim/pause")
    with _sim() as right, _sim("-r", "__ns:=/left_hand") as left:
        assert spin_until(rt_node, lambda: all(states.values()), TIMEOUT), \
            right.output + left.output
        # the graph (node names, topics) is learnt apart from the data: waited for too
        nodes = {("hand_sim", "/hand"), ("hand_sim", "/left_hand")}
        assert spin_until(rt_node, lambda: nodes <= set(
            rt_node.get_node_names_and_namespaces()), TIMEOUT), \
            rt_node.get_node_names_and_namespaces()
        topics = {"/left_hand/tendon_forces", "/hand/tendon_forces",
                  "/left_hand/index/tip_wrench"}
        assert spin_until(rt_node, lambda: topics <= {
            name for name, _ in rt_node.get_topic_names_and_types()}, TIMEOUT)
        reply = call_service(rt_node, left_pause, SetBool.Request(data=True), TIMEOUT)
        assert reply is not None and reply.success

        def right_heard(n):
            start = len(states["/hand"])
            return lambda: len(states["/hand"]) >= start + n
        # what the left hand had in flight at the pause is heard before the right hand's
        # next ten messages; after that its newest stamp must stay
        assert spin_until(rt_node, right_heard(10), TIMEOUT)
        left_newest = _stamp(states["/left_hand"][-1])
        assert spin_until(rt_node, right_heard(25), TIMEOUT)  # 0.5 s of the right's sim time
        assert _stamp(states["/left_hand"][-1]) == left_newest
    assert right.proc.returncode == 0 and left.proc.returncode == 0


def test_two_sims_share_a_domain_without_colliding(rt_node):
    """Two sims on one domain: one /clock timeline, prefixed tf frames, /diagnostics statuses apart."""
    # one /clock: every use_sim_time node would see time jump between two timelines; the second
    # hand's frames get frame_prefix, as robot_state_publisher's; the namespace is in the status
    # name and hardware_id
    clocks, tf, wrench, diags = [], [], [], []
    rt_node.create_subscription(Clock, "/clock", clocks.append, 1000)
    rt_node.create_subscription(TFMessage, "/tf", tf.append, 100)
    rt_node.create_subscription(WrenchStamped, "/left_hand/index/tip_wrench", wrench.append, 10)
    rt_node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 100)
    tf_on = ("-p", "tf_rate:=10.0", "-p", "diagnostics_period:=0.5")
    with _sim(*tf_on) as right, _sim(*tf_on, "-r", "__ns:=/left_hand") as left:
        def settled():
            owners = {}
            for d in diags[-8:]:
                for st in d.status:
                    values = {kv.key: kv.value for kv in st.values}
                    owners[st.name] = values.get("publishes_clock")
            return len(owners) == 2 and sorted(owners.values()) == ["false", "true"]
        assert spin_until(rt_node, settled, TIMEOUT), right.output + left.output
        # /hand/hand_sim sorts first: it keeps /clock, the left hand yields it
        assert wait_for(lambda: "stops publishing it" in left.output, TIMEOUT), left.output
        # a diagnostics period after the yield was reported: no old /clock in flight
        n = len(diags)
        assert spin_until(rt_node, lambda: len(diags) >= n + 2, TIMEOUT)
        clocks.clear()
        tf.clear()

        def pairs():
            return {(t.header.frame_id, t.child_frame_id) for m in tf for t in m.transforms}
        assert spin_until(rt_node, lambda: len(clocks) > 100 and {
            ("world", "forearm"), ("world", "left_hand/forearm")} <= pairs(), TIMEOUT)
    stamps = [c.clock.sec * 10**9 + c.clock.nanosec for c in clocks]
    assert np.all(np.diff(stamps) > 0), "two /clock timelines"
    assert ("left_hand/index_middle", "left_hand/index_distal") in pairs()
    assert wrench and wrench[-1].header.frame_id == "left_hand/index_tip"
    seen = {(st.name, st.hardware_id) for d in diags for st in d.status}
    assert {("/hand/hand_sim: physics", "mujoco/hand"),
            ("/left_hand/hand_sim: physics", "mujoco/left_hand")} <= seen


def test_sim_with_use_sim_time_publishes_its_clock_and_state(rt_node):
    """With use_sim_time:=true the sim still publishes /clock and states, stamped forward in sim time."""
    # it steps on the steady clock, never waiting on the /clock it publishes itself
    clocks, states = [], []
    rt_node.create_subscription(Clock, "/clock", clocks.append, 10)
    rt_node.create_subscription(JS, "/hand/joint_states", states.append, 10)
    with _sim("-p", "use_sim_time:=true") as sim:
        assert spin_until(rt_node, lambda: len(states) > 20 and len(clocks) > 20, TIMEOUT), \
            sim.output
    assert np.all(np.diff([_stamp(s) for s in states]) > 0)  # sim time moves forward
