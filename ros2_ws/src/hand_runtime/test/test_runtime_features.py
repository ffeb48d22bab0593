"""Runtime behaviour nodes rely on: sim time, latched QoS, signals, every message type."""

import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

import hand_runtime as rt
from hand_runtime import messages
from hand_runtime.testing import NodeProcess, spin_until

RELAY = str(Path(__file__).with_name("relay_node.py"))


def test_use_sim_time_follows_clock_and_drives_timers(rt_node):
    clock_pub = rt_node.create_publisher(rt.msg_type("rosgraph_msgs/msg/Clock"), "/clock", 10)
    sim_node = rt.Node("sim_timed", parameter_overrides=[rt.Parameter("use_sim_time", value=True)])
    fired = []
    sim_node.create_timer(0.5, lambda: fired.append(sim_node.get_clock().now().nanoseconds))
    executor = rt.SingleThreadedExecutor()
    executor.add_node(rt_node)
    executor.add_node(sim_node)
    clock = rt.msg_type("rosgraph_msgs/msg/Clock")()
    for step in range(1, 301):  # 3 s of sim time in 10 ms steps, as fast as we can
        clock.clock.sec, clock.clock.nanosec = divmod(step * 10_000_000, 1_000_000_000)
        clock_pub.publish(clock)
        executor.spin_once(0.005)
    now = sim_node.get_clock().now().nanoseconds
    assert 2.5e9 <= now <= 3.0e9  # sim time, not wall time
    assert 4 <= len(fired) <= 6  # a 0.5 s timer in 3 s of sim time
    sim_node.destroy_node()


def test_latched_topic_reaches_a_late_subscriber(rt_node):
    estop = rt_node.create_publisher(rt.msg_type("std_msgs/msg/Bool"), "/hand/estop",
                                     rt.qos_profile_latched)
    estop.publish(rt.msg_type("std_msgs/msg/Bool")(data=True))
    spin_until(rt_node, lambda: False, 0.3)
    got = []
    rt_node.create_subscription(rt.msg_type("std_msgs/msg/Bool"), "/hand/estop", got.append,
                                rt.qos_profile_latched)
    assert spin_until(rt_node, lambda: bool(got), 5)
    assert got[0].data is True


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_node_process_exits_cleanly_on_signal(sig):
    with NodeProcess([sys.executable, RELAY]) as proc:
        time.sleep(1.5)
        proc.proc.send_signal(sig)
        proc.proc.wait(timeout=20)
    assert proc.proc.returncode == 0, proc.output
    assert "Traceback" not in proc.output


ROSBAGS = get_typestore(Stores.ROS2_JAZZY)  # rosbags' own classes, untouched by ours


@pytest.mark.parametrize("type_name", sorted(ROSBAGS.fielddefs))
def test_every_typestore_type_round_trips_like_rosbags(type_name):
    """Every type of the store has a class; its defaults encode as rosbags re-encodes them."""
    ours = rt.msg_type(type_name)()
    data = messages.serialize(ours)
    theirs = ROSBAGS.deserialize_cdr(data, type_name)
    assert bytes(ROSBAGS.serialize_cdr(theirs, type_name)) == data
    assert messages.deserialize(data, type_name) == ours


def test_quaternion_default_is_identity_as_in_ros2():
    assert rt.msg_type("geometry_msgs/msg/Quaternion")().w == 1.0
    assert np.all(rt.msg_type("sensor_msgs/msg/CameraInfo")().k == 0)


def test_a_second_signal_does_not_break_the_shutdown():
    """Launchers and `timeout` signal whole process groups: two signals back to back."""
    with NodeProcess([sys.executable, RELAY]) as proc:
        time.sleep(1.5)
        proc.proc.send_signal(signal.SIGTERM)
        proc.proc.send_signal(signal.SIGINT)
        proc.proc.wait(timeout=20)
    assert proc.proc.returncode == 0 and "Traceback" not in proc.output, proc.output


def test_parameters_keep_their_type_and_read_only_holds(rt_node):
    specs = [rt.ParameterSpec("rate", 250.0, "Hz"),
             rt.ParameterSpec("model", "pupin", "preset", read_only=True)]
    values = rt.declare_parameters(rt_node, specs)
    assert values == {"rate": 250.0, "model": "pupin"}
    ok, integer, wrong_type, locked = rt_node.set_parameters([
        rt.Parameter("rate", value=100.0), rt.Parameter("rate", value=100),
        rt.Parameter("rate", value="fast"), rt.Parameter("model", value="human22")])
    assert ok.successful and rt_node.get_parameter("rate").value == 100.0
    # rclpy refuses an integer for a double parameter (InvalidParameterTypeException)
    assert not integer.successful and "double" in integer.reason
    assert not wrong_type.successful and "double" in wrong_type.reason
    assert not locked.successful and rt_node.get_parameter("model").value == "pupin"


def test_log_records_reach_rosout(rt_node):
    got = []
    latched = rt.QoSProfile(depth=100, durability=rt.DurabilityPolicy.TRANSIENT_LOCAL)
    rt_node.create_subscription(rt.msg_type("rcl_interfaces/msg/Log"), "/rosout", got.append,
                                latched)
    talker = rt.Node("chatty")
    talker.get_logger().warning("tendon slack")
    assert spin_until(rt_node, lambda: any(m.msg == "tendon slack" for m in got), 5)
    record = next(m for m in got if m.msg == "tendon slack")
    assert record.level == 30 and record.name == "chatty" and record.line > 0
    talker.destroy_node()


def test_empty_service_between_processes(rt_node, tmp_path):
    """std_srvs/Empty served in another process, called with call_async and with call."""
    server = tmp_path / "empty_server.py"
    server.write_text(
        "import hand_runtime as rt\n"
        "class S(rt.Node):\n"
        "    def __init__(self):\n"
        "        super().__init__('empty_server')\n"
        "        self.calls = 0\n"
        "        self.create_service(rt.srv_type('std_srvs/srv/Empty'), '/x/ping', self.ping)\n"
        "    def ping(self, request, response):\n"
        "        self.calls += 1\n"
        "        self.get_logger().info(f'ping {self.calls}')\n"
        "        return response\n"
        "raise SystemExit(rt.run_node(S, executable='empty_server', description='test'))\n")
    with NodeProcess([sys.executable, str(server)]) as proc:
        client = rt_node.create_client(rt.srv_type("std_srvs/srv/Empty"), "/x/ping")
        assert client.wait_for_service(timeout_sec=15), proc.output
        future = client.call_async(rt.srv_type("std_srvs/srv/Empty").Request())
        rt.spin_until_future_complete(rt_node, future, timeout_sec=10)
        assert future.done() and future.result() is not None
        assert client.call(rt.srv_type("std_srvs/srv/Empty").Request(), timeout_sec=10)
    assert "ping 2" in proc.output
