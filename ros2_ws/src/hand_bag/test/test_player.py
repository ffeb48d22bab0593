"""The player in its own process: play -> record -> compare, bags it did not write, rate,
offset, remap, /clock, pause/resume, loop, damaged files."""

import shutil
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer

import hand_runtime as rt
from bag_helpers import JS, RELIABLE, ROSBAG2_BAGS, WRENCH, joint_state, node_process, \
    wait_for_output, wrench
from hand_bag import schemas
from hand_bag.bag_reader import BagReader
from hand_bag.bag_writer import BagWriter
from hand_runtime import messages
from hand_runtime.testing import spin_until

T0 = 1_700_000_000_000_000_000
LATCHED = {"history": "keep_last", "depth": 1, "reliability": "reliable",
           "durability": "transient_local"}


def sim_like_bag(directory, seconds=2.0):
    """JointState and WrenchStamped at 250 Hz (2 ms apart), a String at 50 Hz, a latched Bool:
    the timing of the sim's topics."""
    w = BagWriter(directory)
    w.add_topic("/hand/joint_states", JS, [RELIABLE])
    w.add_topic("/hand/index/tip_wrench", WRENCH, [RELIABLE])
    w.add_topic("/notes", "std_msgs/msg/String", [RELIABLE])
    w.add_topic("/hand/estop", "std_msgs/msg/Bool", [LATCHED])
    string = rt.msg_type("std_msgs/msg/String")
    events = [(T0, "/hand/estop", messages.serialize(rt.msg_type("std_msgs/msg/Bool")(
        data=False)))]
    for i in range(int(seconds * 250)):
        t = T0 + 10_000_000 + i * 4_000_000
        events.append((t, "/hand/joint_states", joint_state(i)))
        events.append((t + 2_000_000, "/hand/index/tip_wrench", wrench(i)))
        if i % 5 == 0:
            events.append((t + 1_000_000, "/notes", messages.serialize(string(data=f"n{i}"))))
    events.sort()
    for t, topic, data in events:
        w.write(topic, data, t, t)
    w.close()
    return events


# A run during which the test's own bare sleeper woke up this late (ms) could not have kept
# the 5 ms budget whatever the player did: the machine stalled. Such a run is measured again
# (at most ATTEMPTS times); a run on a machine that was prompt must meet the budget.
STALLED_MS = 5.0
ATTEMPTS = 3


def test_play_then_record_gives_the_same_messages_in_order_and_time(tmp_path):
    source = tmp_path / "source"
    events = sim_like_bag(source)
    for attempt in range(1, ATTEMPTS + 1):
        problems, jitter = _play_and_record_again(source, events, tmp_path / f"again{attempt}")
        if not problems or jitter < STALLED_MS:
            break
    assert not problems, "; ".join(problems) + (
        f"; meanwhile a bare sleeper in the test process woke up to {jitter:.2f} ms late "
        f"(machine load; attempt {attempt} of {ATTEMPTS})")


def _play_and_record_again(source, events, out):
    """Play `source`, record it to `out`; check content, order and QoS (asserted), and
    timing: (what missed the 5 ms budget, the test process's own wake-up lateness, ms)."""
    topics = ["/hand/joint_states", "/hand/index/tip_wrench", "/notes", "/hand/estop"]
    with node_process("hand_bag.recorder_node", "-o", str(out), *topics,
                      "--progress-period", "0") as rec:
        assert wait_for_output(rec, "recording to", 30), rec.output
        with node_process("hand_bag.player_node", str(source),
                          "--wait-for-subscribers", "30") as player:
            jitter = _sleeper_lateness_until(lambda: player.proc.poll() is not None, 60)
            assert player.proc.returncode == 0, player.output
            assert f"played {len(events)} messages" in player.output
        time.sleep(0.5)
        assert rec.stop() == 0, rec.output
    again = list(BagReader(out).messages())
    types = {t.name: t.type for t in BagReader(source).topics.values()}
    assert len(again) == len(events)
    # The player stamps each sample as it writes it (the DDS source timestamp, which the
    # recorder stores as publish time): in that order they are the original sequence.
    again.sort(key=lambda m: m.publish_time)
    assert [(m.topic, _canonical(m.data, m.type)) for m in again] == \
        [(topic, _canonical(data, types[topic])) for _, topic, data in events]
    qos = {t.name: t.qos for t in BagReader(out).topics.values()}
    assert qos["/hand/estop"][0]["durability"] == "transient_local"  # QoS as recorded
    # Timing against the bag's schedule, message by message: how far each one is off the
    # typical (median) offset between the recording and the bag, in ms.
    orig = np.array([t for t, _, _ in events], dtype=np.int64)

    def off_schedule(stamps):
        offset = np.array(stamps, dtype=np.int64) - orig
        return np.abs(offset - np.median(offset)) / 1e6

    sent_err = off_schedule([m.publish_time for m in again])  # the player's DDS write stamp
    log_err = off_schedule([m.log_time for m in again])  # the recording's own (receive) time
    problems = []
    if not sent_err.max() < 5.0:
        problems.append(f"publish timing off by up to {sent_err.max():.2f} ms")
    if not np.percentile(log_err, 99) < 5.0:
        problems.append(f"recorded (log) timing p99 {np.percentile(log_err, 99):.2f} ms, "
                        f"max {log_err.max():.2f} ms")
    return problems, jitter


def _sleeper_lateness_until(done, timeout):
    """Wait for `done`, sleeping to 2 ms deadlines; the worst lateness seen, ms: how
    promptly this machine wakes a sleeping process right now."""
    start, worst, i = time.monotonic_ns(), 0.0, 0
    while not done() and time.monotonic_ns() - start < timeout * 1e9:
        i += 1
        deadline = start + i * 2_000_000
        time.sleep(max(deadline - time.monotonic_ns(), 0) / 1e9)
        worst = max(worst, (time.monotonic_ns() - deadline) / 1e6)
    return worst


def _canonical(data, type_name):
    """Cyclone pads a payload to a multiple of 4 bytes on the wire (the options bytes do
    not always say so): compare what the bytes mean, re-encoded one way."""
    return messages.serialize(messages.deserialize(data, type_name))


class Listener:
    def __init__(self, node, topic, type_name, qos=None):
        self.got = []
        node.create_subscription(rt.msg_type(type_name), topic,
                                 lambda data: self.got.append((time.monotonic(), bytes(data))),
                                 qos or rt.QoSProfile(depth=1000), raw=True)


def _play(node, listeners_done, *args, timeout=60):
    with node_process("hand_bag.player_node", *args) as player:
        spin_until(node, lambda: player.proc.poll() is not None and listeners_done(), timeout)
        player.proc.wait(timeout=10)
    return player


@pytest.mark.parametrize("name,topic", [("talker", "/topic"), ("cdr_test", "/test_topic"),
                                        ("cdr_test", "/array_topic")])
def test_plays_real_rosbag2_bags(rt_node, name, topic):
    bag = ROSBAG2_BAGS / name
    if not bag.is_dir():
        pytest.skip("rosbag2 test bags not present")
    reader = BagReader(bag)
    info = reader.topics[topic]
    try:
        rt.msg_type(info.type)
    except messages.MessageError:  # test_msgs: only the bag's schema describes it
        schemas.register_schema(messages.registry().store, info.type, info.schema_encoding,
                                info.schema_text)
    expected = [m.data for m in reader.messages({topic})]
    listener = Listener(rt_node, topic, info.type)
    player = _play(rt_node, lambda: len(listener.got) >= len(expected), str(bag),
                   "--topics", topic, "--wait-for-subscribers", "20", "--rate", "4")
    assert player.proc.returncode == 0, player.output
    assert [_canonical(d, info.type) for _, d in listener.got] == \
        [_canonical(d, info.type) for d in expected]


def test_plays_an_mcap_library_file_with_an_idl_schema(rt_node, tmp_path):
    idl = ("module demo_msgs { module msg {\n"
           "  struct Reading { double value; string label; };\n}; };\n")
    text = "=" * 80 + "\nIDL: demo_msgs/msg/Reading\n" + idl
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.EMPTY)
    schemas.register_schema(store, "demo_msgs/msg/Reading", "ros2idl", text)
    cls = store.types["demo_msgs/msg/Reading"]
    payloads = [bytes(store.serialize_cdr(cls(float(i), f"r{i}"), "demo_msgs/msg/Reading"))
                for i in range(10)]
    path = tmp_path / "readings.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="mcap test")
        cid = w.register_channel("/readings", "cdr",
                                 w.register_schema("demo_msgs/msg/Reading", "ros2idl",
                                                   text.encode()))
        for i, p in enumerate(payloads):
            w.add_message(cid, T0 + i * 10_000_000, p, T0 + i * 10_000_000)
        w.finish()
    schemas.register_schema(messages.registry().store, "demo_msgs/msg/Reading", "ros2idl",
                            text)
    listener = Listener(rt_node, "/readings", "demo_msgs/msg/Reading")
    player = _play(rt_node, lambda: len(listener.got) >= 10, str(path),
                   "--wait-for-subscribers", "20")
    assert player.proc.returncode == 0, player.output
    assert [_canonical(d, "demo_msgs/msg/Reading") for _, d in listener.got] == \
        [_canonical(d, "demo_msgs/msg/Reading") for d in payloads]


def test_rate_offset_remap_and_clock(rt_node, tmp_path):
    bag = tmp_path / "b"
    w = BagWriter(bag)
    w.add_topic("/hand/joint_states", JS, [RELIABLE])
    w.add_topic("/other", "std_msgs/msg/String", [RELIABLE])
    for i in range(100):  # 100 Hz for 1 s
        w.write("/hand/joint_states", joint_state(i), T0 + i * 10_000_000)
        w.write("/other", messages.serialize(rt.msg_type("std_msgs/msg/String")(data="x")),
                T0 + i * 10_000_000 + 1)
    w.close()
    js = Listener(rt_node, "/replay/js", JS)
    other = Listener(rt_node, "/other", "std_msgs/msg/String")
    clock = Listener(rt_node, "/clock", "rosgraph_msgs/msg/Clock",
                     rt.QoSProfile(depth=1000, reliability=rt.ReliabilityPolicy.BEST_EFFORT))
    player = _play(rt_node, lambda: len(js.got) >= 50, str(bag), "--rate", "2",
                   "--start-offset", "0.5", "--topics", "/hand/joint_states",
                   "--remap", "/hand/joint_states:=/replay/js", "--clock", "100",
                   "--wait-for-subscribers", "20")
    assert player.proc.returncode == 0, player.output
    assert [d for _, d in js.got] == [joint_state(i) for i in range(50, 100)]
    assert other.got == []  # filtered out
    span = js.got[-1][0] - js.got[0][0]
    assert 0.2 < span < 0.35, span  # 49 periods of 10 ms at rate 2: 0.245 s
    stamps = [messages.deserialize(d, "rosgraph_msgs/msg/Clock").clock for _, d in clock.got]
    ns = [s.sec * 1_000_000_000 + s.nanosec for s in stamps]
    assert len(ns) > 10 and ns == sorted(ns)
    assert T0 + 500_000_000 <= ns[0] and ns[-1] <= T0 + 1_000_000_000


def test_pause_resume_and_loop(rt_node, tmp_path):
    bag = tmp_path / "b"
    w = BagWriter(bag)
    w.add_topic("/hand/joint_states", JS, [RELIABLE])
    for i in range(5):
        w.write("/hand/joint_states", joint_state(i), T0 + i * 20_000_000)
    w.close()
    js = Listener(rt_node, "/hand/joint_states", JS)
    client = rt_node.create_client(rt.srv_type("std_srvs/srv/Trigger"),
                                   "/hand_bag_player/resume")
    with node_process("hand_bag.player_node", str(bag), "--start-paused", "--loop",
                      "--wait-for-subscribers", "20") as player:
        assert client.wait_for_service(30), player.output
        spin_until(rt_node, lambda: False, 1.0)
        assert js.got == []  # paused
        assert client.call(rt.srv_type("std_srvs/srv/Trigger").Request(), 10).success
        assert spin_until(rt_node, lambda: len(js.got) >= 12, 20), player.output
    assert [d for _, d in js.got[:10]] == [joint_state(i % 5) for i in range(10)]


def test_damaged_bag_plays_up_to_the_damage_then_names_the_offset(rt_node, tmp_path):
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
    readable = [m.data for m in BagReader(bag).messages()]
    assert 0 < len(readable) < 200
    js = Listener(rt_node, "/hand/joint_states", JS)
    player = _play(rt_node, lambda: len(js.got) >= len(readable), str(bag),
                   "--wait-for-subscribers", "20")
    assert player.proc.returncode == 1, player.output
    assert f"byte offset {chunks[3].chunk_start_offset}" in player.output
    assert [d for _, d in js.got] == readable


def test_player_usage_errors(tmp_path):
    for args, text in (([str(tmp_path / "nope")], "no bag at"),
                       ([str(tmp_path), "--rate", "-1"], "rate"),
                       (["x", "--remap", "a"], "FROM:=TO")):
        proc = node_process("hand_bag.player_node", *args)
        with proc:
            proc.proc.wait(timeout=30)
        assert proc.proc.returncode == 2 and text in proc.output, proc.output


RECORDED_CLOCK = 777_000_000_000


def test_clock_option_skips_a_recorded_clock(rt_node, tmp_path):
    # A bag of a simulation holds the sim's /clock (sim time from 0); --clock publishes bag
    # time. Both at once would be two timelines on /clock: as ros2 bag play --clock, the
    # recorded one is left out (and said so); without --clock it plays as any topic.
    bag = tmp_path / "b"
    w = BagWriter(bag)
    clock_type = "rosgraph_msgs/msg/Clock"
    w.add_topic("/hand/joint_states", JS, [RELIABLE])
    w.add_topic("/clock", clock_type, [RELIABLE])
    for i in range(100):  # 100 Hz for 1 s
        w.write("/hand/joint_states", joint_state(i), T0 + i * 10_000_000)
        recorded = rt.msg_type(clock_type)()
        # recorded sim time 777 s on: apart from bag time and from any other clock
        recorded.clock.sec, recorded.clock.nanosec = divmod(RECORDED_CLOCK + i * 10_000_000,
                                                            1_000_000_000)
        w.write("/clock", messages.serialize(recorded), T0 + i * 10_000_000 + 1)
    w.close()
    for clock_arg, expect_recorded in ((["--clock", "100"], False), ([], True)):
        js = Listener(rt_node, "/hand/joint_states", JS)
        clock = Listener(rt_node, "/clock", clock_type,
                         rt.QoSProfile(depth=1000, reliability=rt.ReliabilityPolicy.BEST_EFFORT))
        player = _play(rt_node, lambda: len(js.got) >= 100, str(bag), *clock_arg,
                       "--wait-for-subscribers", "20")
        assert player.proc.returncode == 0, player.output
        ns = [s.sec * 1_000_000_000 + s.nanosec for s in
              (messages.deserialize(d, clock_type).clock for _, d in clock.got)]
        from_recording = [t for t in ns if RECORDED_CLOCK <= t < RECORDED_CLOCK + 10**9]
        from_bag_time = [t for t in ns if t >= T0]  # the player's own (late, under load)
        if expect_recorded:
            assert len(from_recording) > 10 and from_bag_time == []
            assert "not playing the recorded /clock" not in player.output
        else:
            assert from_recording == [], "the recorded /clock was played beside --clock"
            assert len(from_bag_time) > 10
            assert "not playing the recorded /clock" in player.output
