"""Namespaces: -r __ns:=/left_hand gives a second hand beside the default /hand one; the
sim steps on the steady clock, so use_sim_time:=true still publishes. Each test runs the
sims on our DDS backend and, where a ROS 2 Jazzy is available, on real rclpy."""

import sys

import numpy as np
import pytest

import hand_runtime as rt
from hand_runtime.testing import NodeProcess, require_ros2, spin_until

JS = rt.msg_type("sensor_msgs/msg/JointState")


@pytest.fixture(params=["dds", "rclpy"])
def sim_env(request):
    """The sims' environment: our DDS backend, or real rclpy (ROS 2 Jazzy sourced)."""
    if request.param == "dds":
        return {}
    return {**require_ros2(), "HAND_RMW": "rclpy"}


def _sim(env: dict, *ros_args: str) -> NodeProcess:
    return NodeProcess([sys.executable, "-m", "hand_sim.sim_node", "--ros-args",
                        "-p", "tf_rate:=0.0", "-p", "publish_rate:=50.0", *ros_args], env=env)


def test_two_sims_side_by_side_in_their_namespaces(rt_node, sim_env):
    states = {"/hand": [], "/left_hand": []}
    for ns, got in states.items():
        rt_node.create_subscription(JS, f"{ns}/joint_states", got.append, 10)
    left_pause = rt_node.create_client(rt.srv_type("std_srvs/srv/SetBool"), "/left_hand/sim/pause")
    with _sim(sim_env) as right, _sim(sim_env, "-r", "__ns:=/left_hand") as left:
        assert spin_until(rt_node, lambda: all(states.values()), 60), right.output + left.output
        names = {(n, ns) for n, ns in rt_node.get_node_names_and_namespaces()}
        assert {("hand_sim", "/hand"), ("hand_sim", "/left_hand")} <= names
        topics = dict(rt_node.get_topic_names_and_types())
        assert "/left_hand/tendon_forces" in topics and "/hand/tendon_forces" in topics
        assert "/left_hand/index/tip_wrench" in topics
        # pausing the left hand stops only its joint states
        assert left_pause.wait_for_service(timeout_sec=10)
        future = left_pause.call_async(rt.srv_type("std_srvs/srv/SetBool").Request(data=True))
        rt.spin_until_future_complete(rt_node, future, timeout_sec=5)
        assert future.done() and future.result().success
        spin_until(rt_node, lambda: False, 0.3)
        for got in states.values():
            got.clear()
        spin_until(rt_node, lambda: False, 1.0)
        assert len(states["/hand"]) > 10 and not states["/left_hand"]
    assert right.proc.returncode == 0 and left.proc.returncode == 0


def test_two_sims_share_a_domain_without_colliding(rt_node, sim_env):
    # one /clock (every use_sim_time node would see time jump between two timelines), tf
    # frames apart (the second hand's are prefixed, as robot_state_publisher's
    # frame_prefix), /diagnostics statuses apart (the namespace in name and hardware_id)
    clocks, tf, wrench, diags = [], [], [], []
    rt_node.create_subscription(rt.msg_type("rosgraph_msgs/msg/Clock"), "/clock",
                                clocks.append, 1000)
    rt_node.create_subscription(rt.msg_type("tf2_msgs/msg/TFMessage"), "/tf", tf.append, 100)
    rt_node.create_subscription(rt.msg_type("geometry_msgs/msg/WrenchStamped"),
                                "/left_hand/index/tip_wrench", wrench.append, 10)
    rt_node.create_subscription(rt.msg_type("diagnostic_msgs/msg/DiagnosticArray"),
                                "/diagnostics", diags.append, 100)
    tf_on = ("-p", "tf_rate:=10.0", "-p", "diagnostics_period:=0.5")
    with _sim(sim_env, *tf_on) as right, _sim(sim_env, *tf_on, "-r", "__ns:=/left_hand") as left:
        def settled():
            owners = {}
            for d in diags[-8:]:
                for st in d.status:
                    values = {kv.key: kv.value for kv in st.values}
                    owners[st.name] = values.get("publishes_clock")
            return len(owners) == 2 and sorted(owners.values()) == ["false", "true"]
        assert spin_until(rt_node, settled, 60), right.output + left.output
        spin_until(rt_node, lambda: False, 0.3)  # what was in flight
        clocks.clear()
        tf.clear()
        spin_until(rt_node, lambda: False, 1.5)
    stamps = [c.clock.sec + 1e-9 * c.clock.nanosec for c in clocks]
    assert len(stamps) > 100 and np.all(np.diff(stamps) >= 0), "two /clock timelines"
    assert "stops publishing it" in left.output  # /hand/hand_sim sorts first: it keeps it
    pairs = {(t.header.frame_id, t.child_frame_id) for m in tf for t in m.transforms}
    assert ("world", "forearm") in pairs and ("world", "left_hand/forearm") in pairs
    assert ("left_hand/index_middle", "left_hand/index_distal") in pairs
    assert wrench and wrench[-1].header.frame_id == "left_hand/index_tip"
    seen = {(st.name, st.hardware_id) for d in diags for st in d.status}
    assert {("/hand/hand_sim: physics", "mujoco/hand"),
            ("/left_hand/hand_sim: physics", "mujoco/left_hand")} <= seen


def test_sim_with_use_sim_time_publishes_its_clock_and_state(rt_node, sim_env):
    clocks, states = [], []
    rt_node.create_subscription(rt.msg_type("rosgraph_msgs/msg/Clock"), "/clock",
                                clocks.append, 10)
    rt_node.create_subscription(JS, "/hand/joint_states", states.append, 10)
    with _sim(sim_env, "-p", "use_sim_time:=true") as sim:
        assert spin_until(rt_node, lambda: len(states) > 20 and len(clocks) > 20, 60), \
            sim.output
    stamps = [s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec for s in states]
    assert np.all(np.diff(stamps) > 0)  # sim time moves forward
