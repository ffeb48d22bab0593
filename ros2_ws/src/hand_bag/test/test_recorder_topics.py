"""The recorder in its own process on real rclpy (Fast DDS on loopback), without the sim:
one-shot publishers, latched topics from either kind of publisher, service events,
messages before the first /clock, and a bad output path."""

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.service_introspection import ServiceIntrospectionState
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from bag_helpers import decoded, node_process, wait_for_output
from hand_bag import schemas
from hand_bag.bag_reader import BagReader
from hand_runtime.testing import call_service, spin_until


def test_one_shot_publisher_is_recorded(rt_node, tmp_path):
    """A one-shot JointTrajectory publisher, gone before discovery looks again, is recorded."""
    bag = tmp_path / "one_shot"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--discovery-period", "60",
                      "--progress-period", "0") as rec:
        assert wait_for_output(rec, "recording to", 30), rec.output
        # The controller's stand-in: the one-shot tool waits for its subscribers (it and
        # the recorder), publishes once and leaves.
        got = []
        rt_node.create_subscription(JointTrajectory, "/hand/joint_targets", got.append, 10)
        pub = rt_node.create_publisher(JointTrajectory, "/hand/joint_targets", 10)
        spin_until(rt_node, lambda: pub.get_subscription_count() >= 2, 20)
        goal = JointTrajectory(joint_names=["index_mcp"],
                               points=[JointTrajectoryPoint(positions=[0.7])])
        pub.publish(goal)
        assert spin_until(rt_node, lambda: got, 10)
        pub.wait_for_all_acked(Duration(seconds=5))  # a one-shot tool's linger
        rt_node.destroy_publisher(pub)
        spin_until(rt_node, lambda: False, 1.0)
        assert rec.stop() == 0, rec.output
    msgs = [m for m in BagReader(bag).messages({"/hand/joint_targets"})]
    assert [decoded(m.data, m.type) for m in msgs] == [goal], rec.output


def test_service_events_are_recorded_as_rosbag2_writes_them(rt_node, tmp_path):
    """Service events are recorded with rosbag2's schema and decode as the event type."""
    bag = tmp_path / "events"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--progress-period", "0",
                      "-e", "_service_event$") as rec:
        assert wait_for_output(rec, "recording to", 30), rec.output
        srv = rt_node.create_service(Trigger, "/hand/probe/reset",
                                     lambda _req, resp: Trigger.Response(success=True,
                                                                         message="done"))
        client = rt_node.create_client(Trigger, "/hand/probe/reset")
        for end in (srv, client):
            end.configure_introspection(rt_node.get_clock(), QoSProfile(depth=10),
                                        ServiceIntrospectionState.CONTENTS)
        assert wait_for_output(rec, "recording /hand/probe/reset/_service_event", 30), \
            rec.output
        spin_until(rt_node, lambda: False, 1.0)
        for _ in range(3):
            assert call_service(rt_node, client, Trigger.Request(), 10).success
        spin_until(rt_node, lambda: False, 1.0)
        assert rec.stop() == 0, rec.output
    reader = BagReader(bag)
    topic = reader.topics["/hand/probe/reset/_service_event"]
    assert topic.type == "std_srvs/srv/Trigger_Event"
    assert (topic.schema_encoding, topic.schema_text) == \
        schemas.message_definition("std_srvs/srv/Trigger_Event")
    events = [decoded(m.data, topic.type) for m in reader.messages({topic.name})]
    assert len(events) == 12  # 3 calls: request sent, received; response sent, received
    responses = [e.response[0] for e in events if e.response]
    assert len(responses) == 6 and {r.message for r in responses} == {"done"}


def test_latched_topics_are_recorded_once_from_either_kind_of_publisher(rt_node, tmp_path):
    """Latched and volatile estop publishers are all recorded, each sample once."""
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    early = rt_node.create_publisher(Bool, "/hand/estop", latched)
    early.publish(Bool(data=True))
    bag = tmp_path / "latched"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--progress-period", "0",
                      "/hand/estop") as rec:
        assert spin_until(rt_node, lambda: early.get_subscription_count() >= 1, 30), \
            rec.output
        volatile = rt_node.create_publisher(Bool, "/hand/estop", 10)
        assert spin_until(rt_node, lambda: volatile.get_subscription_count() >= 1, 30)
        spin_until(rt_node, lambda: False, 1.0)
        early.publish(Bool(data=False))
        volatile.publish(Bool(data=True))
        spin_until(rt_node, lambda: False, 1.5)
        assert rec.stop() == 0, rec.output
    got = [decoded(m.data, m.type).data for m in BagReader(bag).messages()]
    assert got == [True, False, True], rec.output
    qos = BagReader(bag).topics["/hand/estop"].qos
    assert any(q["durability"] == "transient_local" for q in qos)


def test_unwritable_output_fails_at_start(tmp_path):
    """An output path that cannot be created: one line and exit 2."""
    (tmp_path / "a_file").write_text("x")
    with node_process("hand_bag.recorder_node", "-o", str(tmp_path / "a_file" / "bag")) as rec:
        rec.proc.wait(timeout=30)
    assert rec.proc.returncode == 2
    assert "cannot create bag directory" in rec.output and "Not a directory" in rec.output


def test_messages_before_the_first_clock_are_kept(rt_node, tmp_path):
    """With use_sim_time, a message before the first /clock is written at that clock's time."""
    bag = tmp_path / "before_clock"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--use-sim-time",
                      "--progress-period", "0", "/hand/joint_states", "/clock") as rec:
        assert wait_for_output(rec, "subscribed before any publisher", 30), rec.output
        js = rt_node.create_publisher(JointState, "/hand/joint_states", 10)
        clock = rt_node.create_publisher(Clock, "/clock", 10)
        assert spin_until(rt_node, lambda: js.get_subscription_count() >= 1
                          and clock.get_subscription_count() >= 2, 30), rec.output
        js.publish(JointState(name=["early"]))
        spin_until(rt_node, lambda: False, 0.5)
        tick = Clock()
        tick.clock.sec = 42
        clock.publish(tick)
        spin_until(rt_node, lambda: False, 0.5)
        js.publish(JointState(name=["late"]))
        spin_until(rt_node, lambda: False, 0.5)
        assert rec.stop() == 0, rec.output
    got = [(m.log_time, decoded(m.data, m.type)) for m in
           BagReader(bag).messages({"/hand/joint_states"})]
    assert [list(d.name) for _, d in got] == [["early"], ["late"]], rec.output
    assert all(t >= 42 * 10**9 for t, _ in got)
