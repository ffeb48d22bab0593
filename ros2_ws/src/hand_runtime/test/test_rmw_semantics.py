"""rmw_cyclonedds and rclpy semantics on the DDS backend: the reply-reader wait, timers when
use_sim_time is switched, discovery ranges, static peers and the user's CYCLONEDDS_URI."""

import os
import subprocess
import sys
import threading
import time

import pytest

import hand_runtime as rt
from hand_runtime import messages, names
from hand_runtime.dds import config
from hand_runtime.dds.services import pack, unpack
from hand_runtime.qos import qos_profile_services_default
from hand_runtime.testing import NodeProcess, spin_until


def test_server_waits_for_the_callers_late_reply_reader(rt_node):
    """A client whose reply reader appears after its request was sent still gets the reply
    (rmw_cyclonedds waits up to 100 ms for it); without the wait the reply is lost."""
    srv = rt.srv_type("std_srvs/srv/Trigger")
    rt_node.create_service(srv, "/rmw/late", lambda q, r: (setattr(r, "message", "ok"), r)[1])
    request_topic, reply_topic = names.dds_service_topics("/rmw/late")
    extra = "clientid=0102;"
    writer = rt_node._writer(request_topic, "std_srvs/srv/Trigger_Request",
                             qos_profile_services_default, header=True, extra=extra)
    assert spin_until(rt_node, lambda: writer.matched_count() == 1, 5)
    readers = []

    def late_reader():
        time.sleep(0.03)
        readers.append(rt_node._reader(reply_topic, "std_srvs/srv/Trigger_Response",
                                       qos_profile_services_default, header=True, extra=extra))

    thread = threading.Thread(target=late_reader)
    thread.start()
    writer.write(pack(7, 1, srv.Request()))
    rt.spin_once(rt_node, timeout_sec=1.0)
    thread.join()
    got = []
    assert spin_until(rt_node, lambda: bool(got.extend(readers[0].take()) or got), 2)
    assert unpack(got[0][0], "std_srvs/srv/Trigger_Response")[2].message == "ok"


def test_timers_follow_use_sim_time_switched_at_run_time(rt_node):
    clock_pub = rt_node.create_publisher(rt.msg_type("rosgraph_msgs/msg/Clock"), "/clock", 10)
    Clock = rt.msg_type("rosgraph_msgs/msg/Clock")
    fired = []
    rt_node.create_timer(0.1, lambda: fired.append(1))
    spin_until(rt_node, lambda: len(fired) >= 3, 3)  # wall time: it runs
    assert len(fired) >= 3
    assert rt_node.set_parameters([rt.Parameter("use_sim_time", value=True)])[0].successful
    fired.clear()
    for step in range(1, 101):  # 1 s of sim time, 10 ms steps
        clock_pub.publish(Clock(clock=rt.Time(nanoseconds=50 * 10**9 + step * 10**7).to_msg()))
        rt.spin_once(rt_node, timeout_sec=0.01)
    spin_until(rt_node, lambda: False, 0.1)
    assert 7 <= len(fired) <= 11, len(fired)
    assert rt_node.set_parameters([rt.Parameter("use_sim_time", value=False)])[0].successful
    fired.clear()
    spin_until(rt_node, lambda: len(fired) >= 3, 3)  # back on wall time: it runs again
    assert len(fired) >= 3


def test_steady_clock_timers_ignore_sim_time():
    rt.init(args=[])
    node = rt.Node("steady", parameter_overrides=[rt.Parameter("use_sim_time", value=True)])
    fired = []
    node.create_timer(0.05, lambda: fired.append(1), clock=rt.steady_clock())
    spin_until(node, lambda: len(fired) >= 3, 3)  # no /clock at all
    node.destroy_node()
    rt.shutdown()
    assert len(fired) >= 3


# -- discovery configuration (rmw_cyclonedds' check_create_domain) --------------------------
@pytest.mark.parametrize("scope, expect, refuse", [
    ("LOCALHOST", ['<NetworkInterface name="lo" multicast="false"/>',
                   "<AllowMulticast>false</AllowMulticast>", "<MaxAutoParticipantIndex>32<",
                   '<Peer address="127.0.0.1"/>'], ["none"]),
    ("OFF", ["<AllowMulticast>false</AllowMulticast>", "<ParticipantIndex>none<",
             "<Tag>ros_discovery_off_"], ["<Peers>"]),
    ("SUBNET", ["<ParticipantIndex>auto<", "<MaxAutoParticipantIndex>32<"],
     ["AllowMulticast", "<Peers>", "NetworkInterface"]),
])
def test_discovery_fragment_per_range(scope, expect, refuse):
    xml = config.discovery_fragment(scope, [])
    for text in expect:
        assert text in xml
    for text in refuse:
        assert text not in xml
    assert config.discovery_fragment("SYSTEM_DEFAULT", ["10.0.0.9"]) == ""


def test_static_peers_are_added_and_the_user_uri_comes_last(monkeypatch):
    monkeypatch.setenv("ROS_STATIC_PEERS", "192.168.3.4; robot.local")
    monkeypatch.setenv("CYCLONEDDS_URI", "file:///etc/user.xml")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    xml = config.cyclone_config()
    assert '<Peer address="192.168.3.4"/><Peer address="robot.local"/>' in xml
    assert "NetworkInterface" not in xml  # a static peer must be reachable
    assert xml.endswith(",file:///etc/user.xml")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")
    assert "192.168.3.4" not in config.cyclone_config()  # OFF ignores static peers
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "bogus")
    assert config.discovery_range() == "LOCALHOST"  # rcl: warn, assume localhost


_LISTENER = """
import sys, time, hand_runtime as rt
rt.init(args=[])
n = rt.Node("listener")
got = []
n.create_subscription(rt.msg_type("std_msgs/msg/String"), "/rmw/cfg", got.append, 10)
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end and not got:
    rt.spin_once(n, timeout_sec=0.05)
print("GOT" if got else "NOTHING", flush=True)
"""


def _reaches_other_process(env: dict, seconds: float = 4.0) -> bool:
    """Does a message from this process reach a listener started with `env`?"""
    rt.init(args=[])
    node = rt.Node("talker")
    pub = node.create_publisher(rt.msg_type("std_msgs/msg/String"), "/rmw/cfg", 10)
    msg = rt.msg_type("std_msgs/msg/String")(data="x")
    try:
        with NodeProcess([sys.executable, "-c", _LISTENER, str(seconds)], env=env) as proc:
            spin_until(node, lambda: (pub.publish(msg), proc.proc.poll() is not None)[1],
                       seconds + 15)
            proc.stop()
            return "GOT" in proc.output
    finally:
        node.destroy_node()
        rt.shutdown()


def test_user_cyclonedds_uri_is_applied_after_ours(tmp_path):
    """A Discovery Tag in the user's CYCLONEDDS_URI takes effect: a listener with another
    tag never hears us, one with no tag does (the URI is not ignored)."""
    lo = ('<General><Interfaces><NetworkInterface name="lo" multicast="false"/>'
          "</Interfaces></General>")
    # A user config that selects lo itself (as ROS 2 setups often do) must not clash
    # with ours (Cyclone refuses an interface selected twice); this one carries the test
    # session's tag, as this process's does (root conftest.py).
    same = tmp_path / "same.xml"
    same.write_text(f'<CycloneDDS><Domain Id="any">{lo}<Discovery><Tag>'
                    f'{os.environ.get("HAND_TEST_DDS_TAG", "")}</Tag></Discovery>'
                    "</Domain></CycloneDDS>")
    other = tmp_path / "other.xml"
    other.write_text(f'<CycloneDDS><Domain Id="any">{lo}<Discovery><Tag>hand_other</Tag>'
                     "</Discovery></Domain></CycloneDDS>")
    assert _reaches_other_process({"CYCLONEDDS_URI": f"file://{same}"})
    assert not _reaches_other_process({"CYCLONEDDS_URI": f"file://{other}"}, seconds=2.5)


def test_discovery_off_finds_no_other_process(monkeypatch):
    """Without the session's tag on either side (it would stand in for OFF's own tag, as a
    user's CYCLONEDDS_URI does in rmw_cyclonedds): LOCALHOST reaches, OFF does not."""
    lo_only = ('<CycloneDDS><Domain Id="any"><General><Interfaces><NetworkInterface '
               'name="lo" multicast="false"/></Interfaces></General></Domain></CycloneDDS>')
    monkeypatch.setenv("CYCLONEDDS_URI", lo_only)  # read by rt.init() in this process
    assert _reaches_other_process({"CYCLONEDDS_URI": lo_only})
    assert not _reaches_other_process({"CYCLONEDDS_URI": lo_only,
                                       "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}, seconds=2.5)


# -- run_node: exit 2 for bad arguments, traceback and 1 for the node's own failure ----------
_FAILING_NODE = """
import hand_runtime as rt

class Failing(rt.Node):
    PARAMETERS = [rt.ParameterSpec("rate", 10.0, "Hz")]

    def __init__(self):
        super().__init__("failing")
        rt.declare_parameters(self, self.PARAMETERS)
        self.create_timer(0.05, self.boom)

    def boom(self):
        raise ValueError("the node's own bug")

raise SystemExit(rt.run_node(Failing, executable="failing", description="fails"))
"""


def test_run_node_reports_a_node_failure_with_traceback_and_exit_1():
    done = subprocess.run([sys.executable, "-c", _FAILING_NODE], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 1, done.stderr
    assert "Traceback" in done.stderr and "the node's own bug" in done.stderr


def test_run_node_refuses_an_integer_for_a_double_with_exit_2():
    done = subprocess.run([sys.executable, "-c", _FAILING_NODE, "--ros-args", "-p", "rate:=5"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr and "double" in done.stderr


def test_logging_after_destroy_node_does_not_raise():
    rt.init(args=[])
    node = rt.Node("short_lived")
    node.destroy_node()
    assert node.get_logger().info("still fine")
    rt.shutdown()
