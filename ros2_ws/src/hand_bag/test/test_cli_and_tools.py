"""`hand bag info | plot | record | play` (hand_bag's `bag` command), and the small cores."""

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from bag_helpers import JAZZY_BAGS, JS, RELIABLE, hand, write_bag
from hand_bag.bag_plot import BagSeries, FieldPath
from hand_bag.bag_writer import BagWriter
from hand_bag.playback_clock import PlaybackClock
from hand_bag.selection import TopicSelection

T0 = 1_700_000_000_000_000_000
NAMES = ["index_mcp", "index_pip", "middle_mcp"]


def hand_bag(directory):
    w = BagWriter(directory)
    w.add_topic("/hand/joint_states", JS, [RELIABLE])
    w.add_topic("/hand/tendon_forces", JS, [RELIABLE])
    w.add_topic("/hand/joint_targets", "trajectory_msgs/msg/JointTrajectory", [RELIABLE])
    for i in range(50):
        t = T0 + i * 10_000_000
        q = [0.02 * i, 0.01 * i, 0.0]
        w.write("/hand/joint_states", serialize_message(JointState(name=NAMES, position=q)), t)
        w.write("/hand/tendon_forces", serialize_message(JointState(
            name=[n + "_tendon" for n in NAMES], effort=[100 * x for x in q])), t)
        if i % 10 == 0:
            w.write("/hand/joint_targets", serialize_message(JointTrajectory(
                joint_names=NAMES, points=[JointTrajectoryPoint(positions=[1.0, 0.5, 0.0])])), t)
    w.close()


def test_info_lists_topics_counts_and_compression(tmp_path, capsys):
    """`hand bag info` shows counts, compression, types, duration; a missing bag is exit 2."""
    write_bag(tmp_path / "b", n=50, compression="lz4")
    assert hand(["bag", "info", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert "Messages:          100" in out and "Compression:       lz4" in out
    assert "/hand/joint_states" in out and "sensor_msgs/msg/JointState  count 50" in out
    assert "Duration:          0.196000000s" in out
    assert hand(["bag", "info", str(tmp_path / "missing")]) == 2
    assert "no bag at" in capsys.readouterr().err


def test_info_reports_damage(tmp_path, capsys):
    """A truncated file: info still reports, with the damage and its offset."""
    write_bag(tmp_path / "b", n=300, chunk_size=2048)
    (path,) = (tmp_path / "b").glob("*.mcap")
    path.write_bytes(path.read_bytes()[:9000])
    assert hand(["bag", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Damage:" in out and "byte offset" in out and "Summary:           missing" in out


def test_plot_writes_a_png_with_the_panels(tmp_path, capsys):
    """`hand bag plot` draws the panels into a PNG that is not blank."""
    hand_bag(tmp_path / "b")
    out = tmp_path / "p.png"
    assert hand(["bag", "plot", str(tmp_path / "b"), "-o", str(out),
                 "--field", "/hand/joint_states.position[index_pip]",
                 "--field", "/hand/tendon_forces.effort[0]"]) == 0
    assert "joint positions" in capsys.readouterr().out
    import matplotlib.image
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 800 and image.shape[1] > 800
    assert image[..., :3].std() > 0.05  # not a blank canvas
    assert hand(["bag", "plot", str(tmp_path / "b"), "-o", str(out),
                 "--field", "/nope.position[0]"]) == 2
    assert "names no topic" in capsys.readouterr().err


def test_field_paths_read_what_the_message_says(tmp_path):
    """Field paths index by number or by joint name into the decoded messages."""
    hand_bag(tmp_path / "b")
    series = BagSeries(tmp_path / "b")
    topics = list(series.reader.topics)
    _, msgs = series.messages("/hand/joint_states")
    assert FieldPath.parse("/hand/joint_states.position[index_pip]", topics).value(msgs[10]) \
        == pytest.approx(0.1)
    assert FieldPath.parse("/hand/joint_states.position[0]", topics).value(msgs[10]) \
        == pytest.approx(0.2)
    _, goals = series.messages("/hand/joint_targets")
    assert FieldPath.parse("/hand/joint_targets.points[0].positions[1]", topics) \
        .value(goals[0]) == 0.5
    with pytest.raises(ValueError, match="cannot read field path"):
        FieldPath.parse("/hand/joint_states.position[", topics)


def test_record_and_play_have_teaching_help(capsys):
    """record and play --help teach their flags; a bad flag value is exit 2."""
    assert hand(["bag", "record", "--help"]) == 0
    out = capsys.readouterr().out
    assert "usage: hand bag record" in out and "--max-bag-size" in out and "examples:" in out
    assert hand(["bag", "play", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--rate" in out and "--loop" in out and "--clock" in out and "toggle_paused" in out
    assert hand(["bag", "play", "a", "--rate", "x"]) == 2


def test_playback_clock_rate_pause_resume():
    """Bag time maps to wall time by rate; pause freezes it, resume continues."""
    now = [0]
    clock = PlaybackClock(2.0, now_ns=lambda: now[0])
    clock.start(1_000)
    assert clock.wait_ns(1_000 + 2_000_000) == 1_000_000  # 2 ms of bag at rate 2
    now[0] = 500_000
    assert clock.bag_now() == 1_000 + 1_000_000
    clock.pause()
    now[0] = 10_000_000
    assert clock.bag_now() == 1_000 + 1_000_000 and clock.wait_ns(0) > 10**15
    clock.resume()
    assert clock.wait_ns(1_000 + 2_000_000) == 500_000
    fast = PlaybackClock(0.0)
    fast.start(0)
    assert fast.wait_ns(10**12) == 0
    with pytest.raises(ValueError):
        PlaybackClock(-1)


def test_topic_selection():
    """Names, regex and exclude select topics as ros2 bag does."""
    everything = TopicSelection()
    assert everything.wants("/any") and everything.everything
    chosen = TopicSelection.from_text("/a, /b", regex="^/hand/", exclude="wrench")
    assert chosen.wants("/a") and chosen.wants("/hand/joint_states")
    assert not chosen.wants("/c") and not chosen.wants("/hand/index/tip_wrench")
    with pytest.raises(ValueError, match="regex"):
        TopicSelection(regex="(")


def test_info_on_rosbag2_bags_names_service_events_and_foreign_formats(capsys):
    """info names rosbag2's service event topic and a topic that is not CDR."""
    assert hand(["bag", "info", str(JAZZY_BAGS / "topics_and_services")]) == 0
    out = capsys.readouterr().out
    assert "/hand/sim/reset/_service_event  std_srvs/srv/Trigger_Event" in out
    assert "/empty" in out and "test_msgs/msg/Empty" in out and "Not CDR" not in out
    assert hand(["bag", "info", str(JAZZY_BAGS / "json_format")]) == 0
    out = capsys.readouterr().out
    assert "format json" in out and "Not CDR:           /as_json (json)" in out


def test_info_on_a_sqlite3_bag_says_so_and_exits_2(capsys):
    """A sqlite3 bag is named as sqlite3 and unsupported, with exit 2, not read as MCAP."""
    assert hand(["bag", "info", str(JAZZY_BAGS / "sqlite3_storage")]) == 2
    err = capsys.readouterr().err
    assert "sqlite3" in err and "MCAP" in err and "bad magic" not in err
