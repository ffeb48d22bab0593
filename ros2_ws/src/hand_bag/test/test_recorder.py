"""The recorder on the running sim (separate processes, real DDS on loopback), read back
by two libraries that are not ours; and killed with SIGKILL."""

import signal
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

import hand_runtime as rt
from bag_helpers import node_process, wait_for_output
from hand_bag.bag_reader import BagReader
from hand_runtime import messages
from hand_runtime.testing import NodeProcess, spin_until

WATCHED = {"/hand/joint_states": "sensor_msgs/msg/JointState",
           "/hand/tendon_forces": "sensor_msgs/msg/JointState",
           "/hand/index/tip_wrench": "geometry_msgs/msg/WrenchStamped",
           "/tf": "tf2_msgs/msg/TFMessage"}


@pytest.fixture(scope="module")
def sim():
    with NodeProcess([sys.executable, "-m", "hand_sim.sim_node"]) as proc:
        yield proc


class RawProbe:
    """The test's own subscriber: every serialised message the sim published."""

    def __init__(self, node):
        self.node = node
        self.seen = {t: [] for t in WATCHED}
        for topic, type_name in WATCHED.items():
            node.create_subscription(rt.msg_type(type_name), topic,
                                     lambda data, t=topic: self.seen[t].append(bytes(data)),
                                     rt.QoSProfile(depth=1000), raw=True)

    def spin(self, seconds):
        spin_until(self.node, lambda: False, seconds)


def _contiguous_run(needle, haystack):
    """needle appears in haystack as one unbroken run (no message lost, none reordered)."""
    if not needle:
        return False
    try:
        start = haystack.index(needle[0])
    except ValueError:
        return False
    return haystack[start:start + len(needle)] == needle


def test_recording_of_the_sim_reads_back_with_mcap_and_rosbags(sim, rt_node, tmp_path):
    probe = RawProbe(rt_node)
    assert spin_until(rt_node, lambda: all(probe.seen.values()), 30), sim.output[-2000:]
    bag = tmp_path / "sim_run"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--flush-period", "0.5",
                      "--progress-period", "1") as rec:
        assert wait_for_output(rec, "recording /tf", 30), rec.output
        probe.spin(0.5)
        # A topic that appears after the recorder started is found and recorded too.
        late = rt_node.create_publisher(rt.msg_type("std_msgs/msg/String"), "/late/topic", 10)
        assert spin_until(rt_node, lambda: late.get_subscription_count() > 0, 20), rec.output
        late_sent = [f"late {i}" for i in range(20)]
        for text in late_sent:
            late.publish(rt.msg_type("std_msgs/msg/String")(data=text))
            probe.spin(0.05)
        probe.spin(2.0)
        assert rec.stop() == 0, rec.output
    probe.spin(0.5)
    assert "msg/s" in rec.output and "MB/s" in rec.output  # progress lines

    # Reader 1: the mcap library with mcap-ros2-support decoding.
    (path,) = bag.glob("*.mcap")
    recorded = {}
    with open(path, "rb") as f:
        for _s, channel, message, decoded in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            recorded.setdefault(channel.topic, []).append((message, decoded))
    for topic in WATCHED:
        data = [m.data for m, _ in recorded[topic]]
        assert len(data) > 100, topic
        assert _contiguous_run(data, probe.seen[topic]), f"{topic}: lost or changed messages"
    # (DDS pads the payload to 4 bytes, so compare what it says, not the bytes we sent.)
    assert [d.data for _, d in recorded["/late/topic"]] == late_sent
    js_msg, js = recorded["/hand/joint_states"][-1]
    ours = messages.deserialize(js_msg.data, "sensor_msgs/msg/JointState")
    assert list(js.name) == list(ours.name) and len(js.name) == 23
    np.testing.assert_array_equal(js.position, ours.position)
    assert all(m.publish_time <= m.log_time + 1_000_000 for m, _ in recorded["/tf"])

    # Reader 2: rosbags' AnyReader on the bag directory (metadata.yaml).
    with AnyReader([bag]) as reader:
        by_topic = {}
        for connection, t, raw in reader.messages():
            by_topic.setdefault(connection.topic, []).append((t, bytes(raw)))
        tw = [c for c in reader.connections if c.topic == "/hand/index/tip_wrench"][0]
        last = reader.deserialize(by_topic[tw.topic][-1][1], tw.msgtype)
    for topic, items in recorded.items():
        assert by_topic[topic] == [(m.log_time, m.data) for m, _ in items]
    assert last.header.frame_id == "index_tip"


def test_use_sim_time_logs_on_the_sims_clock(sim, rt_node, tmp_path):
    # As ros2 bag record --use-sim-time: log time is the recorder's /clock time, which the
    # sim's own header stamps give independently; publish time stays the writer's wall time.
    # A sim reset sends it back: the recorder and then the player say so.
    reset = rt_node.create_client(rt.srv_type("std_srvs/srv/Trigger"), "/hand/sim/reset")
    assert reset.wait_for_service(10)
    bag = tmp_path / "sim_time"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--use-sim-time",
                      "/hand/joint_states", "/clock") as rec:
        assert wait_for_output(rec, "recording /hand/joint_states", 30), rec.output
        time.sleep(1.0)
        assert reset.call(rt.srv_type("std_srvs/srv/Trigger").Request(), 10).success
        time.sleep(1.0)
        assert rec.stop(timeout=30) == 0, rec.output
    assert "/clock went back" in rec.output, rec.output
    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        got = [(c.topic, m, d) for _s, c, m, d in make_reader(  # in recorded order
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=False)]
    states = [(m, d) for topic, m, d in got if topic == "/hand/joint_states"]
    assert len(states) > 100, rec.output
    wall = time.time_ns()
    lags = []
    for m, d in states:
        stamp = d.header.stamp.sec * 10**9 + d.header.stamp.nanosec
        assert stamp > 0
        lags.append((m.log_time - stamp) * 1e-9)
        assert abs(m.publish_time - wall) < 60e9  # the sim's wall-clock write time
    # a loaded machine delays the recorder, but never by the ~1.7e9 s of a wall-clock log
    assert max(abs(lag) for lag in lags) < 0.5, (min(lags), max(lags))
    backs = [b.log_time - a.log_time for (a, _), (b, _) in zip(states, states[1:])]
    assert min(backs) < -0.5e9  # the reset, on the log timeline
    with AnyReader([bag]) as reader:  # a second reader agrees on the timeline
        assert abs(reader.start_time - min(m.log_time for m, _ in states)) < 1e9
    with node_process("hand_bag.player_node", str(bag), "--rate", "0") as play:
        assert play.proc.wait(timeout=60) == 0, play.output
    assert "bag time goes back" in play.output, play.output


def test_selection_by_regex_and_exclude(sim, tmp_path):
    bag = tmp_path / "wrenches"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "-e", "tip_wrench$",
                      "-x", "thumb|little") as rec:
        assert wait_for_output(rec, "recording /hand/ring/tip_wrench", 30), rec.output
        time.sleep(1.0)
        assert rec.stop(timeout=30) == 0, rec.output
    reader = BagReader(bag)
    assert reader.complete, rec.output
    topics = set(reader.topics)
    assert topics == {"/hand/index/tip_wrench", "/hand/middle/tip_wrench",
                      "/hand/ring/tip_wrench"}


def test_a_stop_as_ros2_launch_sends_it_finishes_the_file_in_its_budget(sim, tmp_path):
    # `ros2 launch` stopped with one SIGINT sends its children SIGTERM (no SIGINT when
    # interactive), then SIGKILL 5 s later: the bag must be complete well before that,
    # with the discovery thread running (every topic is wanted, so it never ends).
    bag = tmp_path / "launched"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "-x", "^/camera/") as rec:
        assert wait_for_output(rec, "recording /tf", 30), rec.output
        time.sleep(1.5)
        t0 = time.monotonic()
        rec.proc.send_signal(signal.SIGTERM)
        time.sleep(0.05)
        rec.proc.send_signal(signal.SIGTERM)  # a second one must not cut the close short
        assert rec.proc.wait(timeout=30) == 0, rec.output
        took = time.monotonic() - t0
    assert took < 5.0, f"stopping took {took:.1f} s: ros2 launch would SIGKILL it"
    reader = BagReader(bag)
    assert reader.complete, rec.output
    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:  # a second reader: the summary and footer are there
        assert make_reader(f).get_summary() is not None


def test_sigkill_leaves_every_finished_chunk_readable(sim, tmp_path):
    bag = tmp_path / "killed"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--flush-period", "0.3",
                      "--chunk-size", "65536", "--progress-period", "0") as rec:
        assert wait_for_output(rec, "recording /tf", 30), rec.output
        time.sleep(3.0)
        killed_at = time.time_ns()
        rec.proc.kill()
        rec.proc.wait()
    (path,) = bag.glob("*.mcap")
    reader = BagReader(bag)
    got = list(reader.messages())
    (err,) = reader.errors
    assert "footer" in str(err) or "truncated" in str(err)
    # The mcap library reads the same messages before it too stops.
    theirs = []
    with pytest.raises(Exception):
        for record in StreamReader(str(path)).records:
            if isinstance(record, Message):
                theirs.append(record.data)
    assert [m.data for m in got] == theirs
    assert len(got) > 1000
    assert {"/hand/joint_states", "/clock", "/tf"} <= {m.topic for m in got}
    # At most about one flush period (plus scheduling on a loaded machine) was lost.
    assert killed_at - max(m.log_time for m in got) < 1.5e9

    # `hand bag reindex` makes it whole: rosbags reads the directory, every message kept.
    from hand_bringup.cli import main as hand
    assert hand(["bag", "reindex", str(bag)]) == 0
    assert BagReader(bag).complete
    with AnyReader([bag]) as any_reader:
        assert sorted((t, bytes(raw)) for _c, t, raw in any_reader.messages()) == \
            sorted((m.log_time, m.data) for m in got)


def test_unwritable_output_fails_at_start(tmp_path):
    (tmp_path / "a_file").write_text("x")
    with node_process("hand_bag.recorder_node", "-o", str(tmp_path / "a_file" / "bag")) as rec:
        rec.proc.wait(timeout=30)
    assert rec.proc.returncode == 2
    assert "cannot create bag directory" in rec.output and "Not a directory" in rec.output


def _limit_file_size():
    import resource
    import signal
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # past the limit, writes fail (EFBIG)
    resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))


def test_disk_full_while_recording_is_named_and_the_bag_stays_readable(sim, tmp_path):
    import subprocess
    bag = tmp_path / "full"
    proc = subprocess.run(
        [sys.executable, "-m", "hand_bag.recorder_node", "-o", str(bag),
         "--chunk-size", "16384", "--progress-period", "0"],
        preexec_fn=_limit_file_size, capture_output=True, text=True, timeout=90)
    # One clear error line that names the cause and the offset, no traceback; exit code 1
    # (it failed while running: 2 is for bad arguments at start).
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "the file size limit was reached" in proc.stderr
    assert "failed at byte offset" in proc.stderr and "recording stopped" in proc.stderr
    assert "Traceback" not in proc.stderr and "node failed" not in proc.stderr, proc.stderr
    reader = BagReader(bag)
    got = list(reader.messages())
    assert len(got) > 500 and reader.errors
    assert (bag / "metadata.yaml").is_file()
