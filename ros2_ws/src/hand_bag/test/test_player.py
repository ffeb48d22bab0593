"""The player in its own process on real rclpy: play -> record -> compare, every bag real
rosbag2 wrote, types that are not installed, rate, offset, remap, /clock, pause/resume,
loop, damaged files, usage errors."""

import time

import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from bag_helpers import (JAZZY_BAGS, JS, RELIABLE, ROSBAG2_BAGS, WRENCH, decoded,
                         generated_class, joint_state, node_process, wait_for_output,
                         wrench)
from hand_bag.bag_reader import BagReader
from hand_bag.bag_writer import BagWriter
from hand_runtime.testing import call_service, spin_until

T0 = 1_700_000_000_000_000_000
LATCHED = {"history": "keep_last", "depth": 1, "reliability": "reliable",
           "durability": "transient_local"}
# Topics the player's own node publishes on too: the bag's messages are among what
# arrives there, in order, not all of it.
SHARED_TOPICS = {"/rosout", "/parameter_events"}
MCAP_FIXTURES = sorted(b for b in [*ROSBAG2_BAGS.iterdir(), *JAZZY_BAGS.iterdir()]
                       if b.is_dir() and b.name != "sqlite3_storage")


def sim_like_bag(directory, seconds=2.0):
    """JointState and WrenchStamped at 250 Hz (2 ms apart), a String at 50 Hz, a latched
    Bool: the sim's topics."""
    w = BagWriter(directory)
    w.add_topic("/hand/joint_states", JS, [RELIABLE])
    w.add_topic("/hand/index/tip_wrench", WRENCH, [RELIABLE])
    w.add_topic("/notes", "std_msgs/msg/String", [RELIABLE])
    w.add_topic("/hand/estop", "std_msgs/msg/Bool", [LATCHED])
    events = [(T0, "/hand/estop", serialize_message(Bool(data=False)))]
    for i in range(int(seconds * 250)):
        t = T0 + 10_000_000 + i * 4_000_000
        events.append((t, "/hand/joint_states", joint_state(i)))
        events.append((t + 2_000_000, "/hand/index/tip_wrench", wrench(i)))
        if i % 5 == 0:
            events.append((t + 1_000_000, "/notes", serialize_message(String(data=f"n{i}"))))
    events.sort()
    for t, topic, data in events:
        w.write(topic, data, t, t)
    w.close()
    return events


def test_play_then_record_gives_the_same_messages_in_order(tmp_path):
    """Played and recorded again, every message is there, in order, with its QoS."""
    source = tmp_path / "source"
    events = sim_like_bag(source)
    out = tmp_path / "again"
    topics = ["/hand/joint_states", "/hand/index/tip_wrench", "/notes", "/hand/estop"]
    with node_process("hand_bag.recorder_node", "-o", str(out), *topics,
                      "--progress-period", "0") as rec:
        assert wait_for_output(rec, "recording to", 30), rec.output
        with node_process("hand_bag.player_node", str(source),
                          "--wait-for-subscribers", "30") as player:
            assert player.proc.wait(timeout=60) == 0, player.output
            assert f"played {len(events)} messages" in player.output
        time.sleep(0.5)
        assert rec.stop() == 0, rec.output
    again = list(BagReader(out).messages())
    types = {t.name: t.type for t in BagReader(source).topics.values()}
    assert len(again) == len(events), rec.output
    # The player stamps each sample as it writes it (the DDS source timestamp, which the
    # recorder stores as publish time): in that order they are the original sequence.
    again.sort(key=lambda m: m.publish_time)
    assert [(m.topic, decoded(m.data, m.type)) for m in again] == \
        [(topic, decoded(data, types[topic])) for _, topic, data in events]
    qos = {t.name: t.qos for t in BagReader(out).topics.values()}
    assert qos["/hand/estop"][0]["durability"] == "transient_local"  # QoS as recorded


class Listener:
    def __init__(self, node, topic, type_name, qos=None):
        self.got = []
        node.create_subscription(generated_class(type_name), topic,
                                 lambda data: self.got.append((time.monotonic(), bytes(data))),
                                 qos or QoSProfile(depth=1000), raw=True)

    def decoded(self, type_name):
        return [decoded(d, type_name) for _, d in self.got]


def _play(node, listeners_done, *args, timeout=60):
    with node_process("hand_bag.player_node", *args) as player:
        spin_until(node, lambda: player.proc.poll() is not None and listeners_done(), timeout)
        player.proc.wait(timeout=10)
        spin_until(node, listeners_done, 5)
    return player


def _in_order_among(expected, got):
    """`expected` appears in `got` in order (other messages may come between)."""
    it = iter(got)
    return all(any(e == g for g in it) for e in expected)


def _playable(topic):
    return topic.message_encoding == "cdr" and generated_class(topic.type) is not None


@pytest.mark.parametrize("bag", MCAP_FIXTURES, ids=lambda b: b.name)
def test_plays_every_bag_rosbag2_wrote(rt_node, bag):
    """Every bag rosbag2 wrote plays each installed type's topic in order; the rest warn."""
    reader = BagReader(bag)
    playable = {n: t for n, t in reader.topics.items() if _playable(t)}
    expected = {n: [decoded(m.data, t.type) for m in reader.messages({n})]
                for n, t in playable.items()}
    listeners = {n: Listener(rt_node, n, t.type) for n, t in playable.items()}

    def done():
        return all(len(listeners[n].got) >= len(expected[n]) for n in playable)
    player = _play(rt_node, done, str(bag), "--wait-for-subscribers", "20", "--rate", "5")
    assert player.proc.returncode == 0, player.output
    assert "Traceback" not in player.output, player.output
    for name, topic in playable.items():
        got = listeners[name].decoded(topic.type)
        if name in SHARED_TOPICS:
            assert _in_order_among(expected[name], got), name
        else:
            assert got == expected[name], name
    for name in set(reader.topics) - set(playable):
        assert f"not playing {name}" in player.output, player.output
    assert f"played {sum(len(e) for e in expected.values())} messages" in player.output


def test_service_events_of_rosbag2_play_as_the_event_type(rt_node):
    """rosbag2's service event topic plays as std_srvs/srv/Trigger_Event, as recorded."""
    bag = JAZZY_BAGS / "topics_and_services"
    name = "/hand/sim/reset/_service_event"
    events = Listener(rt_node, name, "std_srvs/srv/Trigger_Event")
    count = BagReader(bag).topics[name].message_count
    player = _play(rt_node, lambda: len(events.got) >= count, str(bag), "--topics", name,
                   "--wait-for-subscribers", "20", "--rate", "5")
    assert player.proc.returncode == 0, player.output
    got = events.decoded("std_srvs/srv/Trigger_Event")
    assert len(got) == count > 0
    assert {e.response[0].message for e in got if e.response} == {"reset"}
    assert isinstance(got[0], Trigger.Event)


def test_a_type_that_is_not_installed_is_skipped_with_a_warning(rt_node, tmp_path):
    """A topic of a type not installed is skipped with a warning; the others play."""
    idl = ("module demo_msgs { module msg {\n"
           "  struct Reading { double value; string label; };\n}; };\n")
    path = tmp_path / "readings.mcap"
    strings = [serialize_message(String(data=f"s{i}")) for i in range(10)]
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="mcap test")
        unknown = w.register_channel("/readings", "cdr", w.register_schema(
            "demo_msgs/msg/Reading", "ros2idl", ("=" * 80 + "\nIDL: demo_msgs/msg/Reading\n"
                                                 + idl).encode()))
        known = w.register_channel("/notes", "cdr", w.register_schema(
            "std_msgs/msg/String", "ros2msg", b"string data"))
        for i, data in enumerate(strings):
            w.add_message(unknown, T0 + i * 10_000_000, b"\x00\x01\x00\x00" + bytes(12),
                          T0 + i * 10_000_000)
            w.add_message(known, T0 + i * 10_000_000 + 1, data, T0 + i * 10_000_000)
        w.finish()
    notes = Listener(rt_node, "/notes", "std_msgs/msg/String")
    player = _play(rt_node, lambda: len(notes.got) >= 10, str(path),
                   "--wait-for-subscribers", "20")
    assert player.proc.returncode == 0, player.output
    assert "not playing /readings" in player.output and "demo_msgs/msg/Reading" in player.output
    assert notes.decoded("std_msgs/msg/String") == [String(data=f"s{i}") for i in range(10)]


def test_first_message_before_the_statistics_start_is_played(rt_node, tmp_path):
    """A file whose statistics start after its first message: that message is played."""
    path = tmp_path / "late_stats.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        cid = w.register_channel("/notes", "cdr", w.register_schema(
            "std_msgs/msg/String", "ros2msg", b"string data"))
        for i in range(3):
            w.add_message(cid, T0 + i * 10_000_000, serialize_message(String(data=str(i))),
                          T0)
        w._Writer__statistics.message_start_time = T0 + 10_000_000  # as a faulty writer
        w.finish()
    with open(path, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_start_time > T0
    notes = Listener(rt_node, "/notes", "std_msgs/msg/String")
    player = _play(rt_node, lambda: len(notes.got) >= 3, str(path),
                   "--wait-for-subscribers", "20")
    assert player.proc.returncode == 0, player.output
    assert notes.decoded("std_msgs/msg/String") == [String(data=str(i)) for i in range(3)]


def test_rate_offset_remap_and_clock(rt_node, tmp_path):
    """--rate, --start-offset, --remap, --topics and --clock do what they say."""
    bag = tmp_path / "b"
    w = BagWriter(bag)
    w.add_topic("/hand/joint_states", JS, [RELIABLE])
    w.add_topic("/other", "std_msgs/msg/String", [RELIABLE])
    for i in range(100):  # 100 Hz for 1 s
        w.write("/hand/joint_states", joint_state(i), T0 + i * 10_000_000)
        w.write("/other", serialize_message(String(data="x")), T0 + i * 10_000_000 + 1)
    w.close()
    js = Listener(rt_node, "/replay/js", JS)
    other = Listener(rt_node, "/other", "std_msgs/msg/String")
    clock = Listener(rt_node, "/clock", "rosgraph_msgs/msg/Clock",
                     QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
    player = _play(rt_node, lambda: len(js.got) >= 50, str(bag), "--rate", "2",
                   "--start-offset", "0.5", "--topics", "/hand/joint_states",
                   "--remap", "/hand/joint_states:=/replay/js", "--clock", "100",
                   "--wait-for-subscribers", "20")
    assert player.proc.returncode == 0, player.output
    assert js.decoded(JS) == [decoded(joint_state(i), JS) for i in range(50, 100)]
    assert other.got == []  # filtered out
    span = js.got[-1][0] - js.got[0][0]
    assert 0.2 < span < 0.35, span  # 49 periods of 10 ms at rate 2: 0.245 s
    ns = [c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in clock.decoded(
        "rosgraph_msgs/msg/Clock")]
    assert len(ns) > 10 and ns == sorted(ns)
    assert T0 + 500_000_000 <= ns[0] and ns[-1] <= T0 + 1_000_000_000


def _five_joint_states(bag, *silent_topics):
    """A bag of five joint states 20 ms apart (and topics with no messages)."""
    w = BagWriter(bag)
    for topic in ("/hand/joint_states", *silent_topics):
        w.add_topic(topic, JS, [RELIABLE])
    for i in range(5):
        w.write("/hand/joint_states", joint_state(i), T0 + i * 20_000_000)
    w.close()
    return bag


def test_pause_resume_and_loop(rt_node, tmp_path):
    """--start-paused holds playback until ~/resume; --loop plays the bag again."""
    bag = _five_joint_states(tmp_path / "b")
    js = Listener(rt_node, "/hand/joint_states", JS)
    client = rt_node.create_client(Trigger, "/hand_bag_player/resume")
    with node_process("hand_bag.player_node", str(bag), "--start-paused", "--loop",
                      "--wait-for-subscribers", "20") as player:
        assert client.wait_for_service(timeout_sec=30), player.output
        spin_until(rt_node, lambda: False, 1.0)
        assert js.got == []  # paused
        assert call_service(rt_node, client, Trigger.Request(), 10).success
        assert spin_until(rt_node, lambda: len(js.got) >= 12, 20), player.output
    assert js.decoded(JS)[:10] == [decoded(joint_state(i % 5), JS) for i in range(10)]


def test_a_resume_while_waiting_for_subscribers_plays(rt_node, tmp_path):
    """~/resume called while a --start-paused player still waits for a subscriber on every
    topic (it has none on one of them) is kept: the bag plays once the wait ends (the
    resume was dropped, and nothing ever played)."""
    bag = _five_joint_states(tmp_path / "b", "/nobody/listens")
    js = Listener(rt_node, "/hand/joint_states", JS)
    client = rt_node.create_client(Trigger, "/hand_bag_player/resume")
    with node_process("hand_bag.player_node", str(bag), "--start-paused",
                      "--wait-for-subscribers", "3") as player:
        assert client.wait_for_service(timeout_sec=30), player.output
        assert call_service(rt_node, client, Trigger.Request(), 10).success
        assert spin_until(rt_node, lambda: len(js.got) >= 5, 30), player.output
    assert js.decoded(JS) == [decoded(joint_state(i), JS) for i in range(5)]


def test_damaged_bag_plays_up_to_the_damage_then_names_the_offset(rt_node, tmp_path):
    """A file cut short plays what is readable, then exits 1 naming the offset."""
    bag = tmp_path / "b"
    w = BagWriter(bag, chunk_size=2048)
    w.add_topic("/hand/joint_states", JS, [RELIABLE])
    for i in range(200):
        w.write("/hand/joint_states", joint_state(i), T0 + i * 2_000_000)
    w.close()
    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    cut = chunks[3].chunk_start_offset + 20
    path.write_bytes(path.read_bytes()[:cut])
    readable = [decoded(m.data, JS) for m in BagReader(bag).messages()]
    assert 0 < len(readable) < 200
    js = Listener(rt_node, "/hand/joint_states", JS)
    player = _play(rt_node, lambda: len(js.got) >= len(readable), str(bag),
                   "--wait-for-subscribers", "20")
    assert player.proc.returncode == 1, player.output
    assert f"byte offset {chunks[3].chunk_start_offset}" in player.output
    assert js.decoded(JS) == readable


def test_player_usage_errors(tmp_path):
    """No bag, a negative rate, a bad remap, a sqlite3 bag: one line and exit 2."""
    for args, text in (([str(tmp_path / "nope")], "no bag at"),
                       ([str(tmp_path), "--rate", "-1"], "rate"),
                       (["x", "--remap", "a"], "FROM:=TO"),
                       ([str(JAZZY_BAGS / "sqlite3_storage")], "sqlite3")):
        proc = node_process("hand_bag.player_node", *args)
        with proc:
            proc.proc.wait(timeout=30)
        assert proc.proc.returncode == 2 and text in proc.output, proc.output
        assert "Traceback" not in proc.output


RECORDED_CLOCK = 777_000_000_000


def test_clock_option_skips_a_recorded_clock(rt_node, tmp_path):
    """--clock leaves the recorded /clock out; without it the recorded /clock plays."""
    bag = tmp_path / "b"
    w = BagWriter(bag)
    clock_type = "rosgraph_msgs/msg/Clock"
    w.add_topic("/hand/joint_states", JS, [RELIABLE])
    w.add_topic("/clock", clock_type, [RELIABLE])
    for i in range(100):  # 100 Hz for 1 s
        w.write("/hand/joint_states", joint_state(i), T0 + i * 10_000_000)
        recorded = Clock()
        # recorded sim time 777 s on: apart from bag time and from any other clock
        recorded.clock.sec, recorded.clock.nanosec = divmod(RECORDED_CLOCK + i * 10_000_000,
                                                            1_000_000_000)
        w.write("/clock", serialize_message(recorded), T0 + i * 10_000_000 + 1)
    w.close()
    for clock_arg, expect_recorded in ((["--clock", "100"], False), ([], True)):
        js = Listener(rt_node, "/hand/joint_states", JS)
        clock = Listener(rt_node, "/clock", clock_type,
                         QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
        player = _play(rt_node, lambda: len(js.got) >= 100, str(bag), *clock_arg,
                       "--wait-for-subscribers", "20")
        assert player.proc.returncode == 0, player.output
        ns = [c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in clock.decoded(clock_type)]
        from_recording = [t for t in ns if RECORDED_CLOCK <= t < RECORDED_CLOCK + 10**9]
        from_bag_time = [t for t in ns if t >= T0]  # the player's own (late, under load)
        if expect_recorded:
            assert len(from_recording) > 10 and from_bag_time == []
            assert "not playing the recorded /clock" not in player.output
        else:
            assert from_recording == [], "the recorded /clock was played beside --clock"
            assert len(from_bag_time) > 10
            assert "not playing the recorded /clock" in player.output


def test_a_stop_signal_during_playback_is_a_clean_exit(rt_node, tmp_path):
    """Ctrl-C while messages are being published exits 0 with no error: a publish that
    the signal's shutdown interrupts is the stop, not a failed playback (exit 1 is for a
    damaged bag). Played as fast as possible in a loop, so a publish is nearly always in
    flight when the signal lands."""
    bag = tmp_path / "sim"
    sim_like_bag(bag, seconds=1.0)
    for attempt in range(4):
        js = Listener(rt_node, "/hand/joint_states", JS)
        with node_process("hand_bag.player_node", str(bag), "--loop", "--rate", "0",
                          "--wait-for-subscribers", "0") as player:
            assert spin_until(rt_node, lambda: len(js.got) > 50, 30), player.output
            code = player.stop(timeout=20)
        assert code == 0 and "playback failed" not in player.output, (attempt, player.output)
