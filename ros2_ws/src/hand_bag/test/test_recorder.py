"""The recorder in its own process on real rclpy (Fast DDS on loopback) recording the
running sim: read back by libraries that are not ours, log times within and across split
files and on sim time, stops, SIGKILL (a power cut's stand-in) and a full disk."""

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import QoSProfile
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from bag_helpers import decoded, node_process, wait_for_output
from hand_bag.bag_reader import BagReader
from hand_runtime.testing import NodeProcess, call_service, spin_until

WATCHED = {"/hand/joint_states": JointState, "/hand/tendon_forces": JointState,
           "/tf": TFMessage}


@pytest.fixture(scope="module")
def sim():
    with NodeProcess([sys.executable, "-m", "hand_sim.sim_node"]) as proc:
        yield proc


class RawProbe:
    """The test's own subscriber: every serialised message the sim published."""

    def __init__(self, node):
        self.node = node
        self.seen = {t: [] for t in WATCHED}
        for topic, cls in WATCHED.items():
            node.create_subscription(cls, topic,
                                     lambda data, t=topic: self.seen[t].append(bytes(data)),
                                     QoSProfile(depth=1000), raw=True)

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


def _file_order_log_times(path):
    """Log times of a file as they are stored (file order, no index)."""
    return [r.log_time for r in StreamReader(str(path)).records if isinstance(r, Message)]


def test_recording_of_the_sim_reads_back_with_mcap_and_rosbags(sim, rt_node, tmp_path):
    """The sim's topics and a late one are recorded as sent; mcap and rosbags read them."""
    probe = RawProbe(rt_node)
    assert spin_until(rt_node, lambda: all(probe.seen.values()), 30), sim.output[-2000:]
    bag = tmp_path / "sim_run"
    # The probe is spun through every wait (its reader keeps 4 s of joint states): what it
    # did not take in time would be missing from the oracle, not from the bag.
    with node_process("hand_bag.recorder_node", "-o", str(bag), "-x", "^/camera/",
                      "--flush-period", "0.5", "--progress-period", "1") as rec:
        assert spin_until(rt_node, lambda: "recording /tf" in rec.output
                          or rec.proc.poll() is not None, 30), rec.output
        assert "recording /tf" in rec.output, rec.output
        probe.spin(0.5)
        # A topic that appears after the recorder started is found and recorded too.
        late = rt_node.create_publisher(String, "/late/topic", 10)
        assert spin_until(rt_node, lambda: late.get_subscription_count() > 0, 20), rec.output
        late_sent = [f"late {i}" for i in range(20)]
        for text in late_sent:
            late.publish(String(data=text))
            probe.spin(0.05)
        probe.spin(2.0)
        rec.proc.send_signal(signal.SIGINT)
        spin_until(rt_node, lambda: rec.proc.poll() is not None, 30)
        assert rec.stop() == 0, rec.output
    probe.spin(0.5)
    assert "msg/s" in rec.output and "MB/s" in rec.output  # progress lines

    (path,) = bag.glob("*.mcap")
    recorded = {}
    with open(path, "rb") as f:
        for _s, channel, message, msg in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            recorded.setdefault(channel.topic, []).append((message, msg))
    for topic in WATCHED:
        data = [m.data for m, _ in recorded[topic]]
        assert len(data) > 100, topic
        seen = set(probe.seen[topic])
        assert _contiguous_run(data, probe.seen[topic]), (
            f"{topic}: lost or changed messages: {len(data)} recorded, "
            f"{sum(d not in seen for d in data)} of them not seen by the probe; the probe saw "
            f"{len(probe.seen[topic])}")
    assert [d.data for _, d in recorded["/late/topic"]] == late_sent
    js_msg, js = recorded["/hand/joint_states"][-1]
    ours = decoded(js_msg.data, "sensor_msgs/msg/JointState")
    assert list(js.name) == list(ours.name) and len(js.name) == 23
    np.testing.assert_array_equal(js.position, ours.position)

    with AnyReader([bag]) as reader:  # a second library, through metadata.yaml
        by_topic = {}
        for connection, t, raw in reader.messages():
            by_topic.setdefault(connection.topic, []).append((t, bytes(raw)))
    for topic, items in recorded.items():
        assert sorted(by_topic[topic]) == sorted((m.log_time, m.data) for m, _ in items)


def test_log_times_never_go_back_within_or_across_split_files(sim, tmp_path):
    """Log times as stored never go back, within a split file or across files."""
    bag = tmp_path / "split"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "-x", "^/camera/",
                      "--max-bag-duration", "1", "--progress-period", "0") as rec:
        assert wait_for_output(rec, "recording /tf", 30), rec.output
        time.sleep(3.5)
        assert rec.stop() == 0, rec.output
    files = BagReader(bag).files
    assert len(files) >= 3, rec.output
    previous_end = 0
    total = 0
    for path in files:
        times = _file_order_log_times(path)
        total += len(times)
        assert times and all(a <= b for a, b in zip(times, times[1:])), path.name
        assert times[0] >= previous_end, path.name
        previous_end = times[-1]
    assert total > 1000


def test_use_sim_time_logs_on_the_sims_clock_and_keeps_order_over_a_reset(sim, rt_node,
                                                                          tmp_path):
    """--use-sim-time logs on /clock; over a sim reset it warns and keeps log times forward."""
    reset = rt_node.create_client(Trigger, "/hand/sim/reset")
    bag = tmp_path / "sim_time"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "--use-sim-time",
                      "/hand/joint_states", "/clock") as rec:
        assert wait_for_output(rec, "recording /hand/joint_states", 30), rec.output
        spin_until(rt_node, lambda: False, 1.5)
        assert call_service(rt_node, reset, Trigger.Request(), 10).success
        spin_until(rt_node, lambda: False, 1.5)
        assert rec.stop(timeout=30) == 0, rec.output
    assert "/clock went back" in rec.output, rec.output
    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        got = [(c.topic, m, d) for _s, c, m, d in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=False)]
    states = [(m, d) for topic, m, d in got if topic == "/hand/joint_states"]
    assert len(states) > 100, rec.output
    times = [m.log_time for m, _ in states]
    assert all(a <= b for a, b in zip(times, times[1:]))  # in stored order, too
    stamps = [d.header.stamp.sec * 10**9 + d.header.stamp.nanosec for _, d in states]
    back = next(i for i in range(1, len(stamps)) if stamps[i] < stamps[i - 1] - 10**8)
    # Before the reset log time is sim time: a loaded machine delays the recorder, but
    # never by the ~1.7e9 s of a wall-clock log time.
    lags = [(t - s) * 1e-9 for t, s in zip(times[:back], stamps[:back])]
    assert max(abs(lag) for lag in lags) < 0.5, (min(lags), max(lags))
    # After it, the header stamps start again but log times go on, shifted.
    assert times[back] >= times[back - 1] and stamps[back] < stamps[back - 1]
    wall = time.time_ns()
    assert all(abs(m.publish_time - wall) < 120e9 for m, _ in states)  # sim's wall time


def test_a_stop_as_ros2_launch_sends_it_finishes_the_file_in_its_budget(sim, tmp_path):
    """Two SIGTERMs (ros2 launch): the bag is complete well within the 5 s budget."""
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
    with open(path, "rb") as f:
        assert make_reader(f).get_summary() is not None
    assert "Traceback" not in rec.output


def test_sigkill_leaves_the_bag_readable_up_to_the_last_flush(sim, tmp_path):
    """After SIGKILL the bag opens up to the last flush, as metadata.yaml counts; reindex heals."""
    bag = tmp_path / "killed"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "-x", "^/camera/",
                      "--flush-period", "0.3", "--chunk-size", "65536",
                      "--progress-period", "0") as rec:
        assert wait_for_output(rec, "recording /tf", 30), rec.output
        time.sleep(3.0)
        killed_at = time.time_ns()
        rec.proc.kill()
        rec.proc.wait()
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert not list(bag.glob("*.tmp"))
    (path,) = bag.glob("*.mcap")
    assert info["relative_file_paths"] == [path.name]
    reader = BagReader(bag)
    got = list(reader.messages())
    (err,) = reader.errors
    assert "footer" in str(err) or "truncated" in str(err)
    # Everything the last metadata.yaml counts was flushed before it was written.
    assert 1000 < info["message_count"] <= len(got)
    recorded = {t["topic_metadata"]["name"]: t["message_count"]
                for t in info["topics_with_message_count"]}
    for topic, n in recorded.items():
        assert sum(1 for m in got if m.topic == topic) >= n, topic
    # The mcap library reads the same messages before it too stops.
    theirs = []
    with pytest.raises(Exception):
        for record in StreamReader(str(path)).records:
            if isinstance(record, Message):
                theirs.append(record.data)
    assert sorted(m.data for m in got) == sorted(theirs)
    assert {"/hand/joint_states", "/clock", "/tf"} <= {m.topic for m in got}
    # At most about one flush period (plus scheduling on a loaded machine) was lost.
    assert killed_at - max(m.log_time for m in got) < 2.0e9

    from bag_helpers import hand
    assert hand(["bag", "reindex", str(bag)]) == 0
    assert BagReader(bag).complete
    with AnyReader([bag]) as any_reader:
        assert sorted((t, bytes(raw)) for _c, t, raw in any_reader.messages()) == \
            sorted((m.log_time, m.data) for m in got)


def test_selection_by_regex_and_exclude(sim, tmp_path):
    """-e and -x choose the topics, also among those subscribed at start."""
    bag = tmp_path / "wrenches"
    with node_process("hand_bag.recorder_node", "-o", str(bag), "-e", "tip_wrench$",
                      "-x", "thumb|little") as rec:
        assert wait_for_output(rec, "recording /hand/ring/tip_wrench", 30), rec.output
        time.sleep(1.0)
        assert rec.stop(timeout=30) == 0, rec.output
    reader = BagReader(bag)
    assert reader.complete, rec.output
    assert set(reader.topics) == {"/hand/index/tip_wrench", "/hand/middle/tip_wrench",
                                  "/hand/ring/tip_wrench"}


def _limit_file_size():
    import resource
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # past the limit, writes fail (EFBIG)
    resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))


def test_disk_full_while_recording_is_named_and_the_bag_stays_readable(sim, tmp_path):
    """A full disk mid-run: one error line, exit 1, no traceback; the rest reads back."""
    bag = tmp_path / "full"
    proc = subprocess.run(
        [sys.executable, "-m", "hand_bag.recorder_node", "-o", str(bag), "-x", "^/camera/",
         "--chunk-size", "16384", "--progress-period", "0"],
        preexec_fn=_limit_file_size, capture_output=True, text=True, timeout=90)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "the file size limit was reached" in proc.stderr
    assert "failed at byte offset" in proc.stderr and "recording stopped" in proc.stderr
    assert "Traceback" not in proc.stderr and "node failed" not in proc.stderr, proc.stderr
    reader = BagReader(bag)
    got = list(reader.messages())
    assert len(got) > 500 and reader.errors
    assert (bag / "metadata.yaml").is_file()
