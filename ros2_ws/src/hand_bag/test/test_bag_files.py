"""Bag files checked with libraries that are not ours: mcap (+ mcap-ros2-support) and rosbags."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from bag_helpers import JS, RELIABLE, ROSBAG2_BAGS, joint_state, write_bag
from hand_bag import metadata, qos_profiles
from hand_bag.bag_reader import BagCorruptError, BagReader
from hand_bag.bag_writer import BagWriteError, BagWriter

STORE = get_typestore(Stores.ROS2_JAZZY)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_two_readers_see_every_message(tmp_path, compression):
    bag = tmp_path / "b"
    written = write_bag(bag, compression=compression, chunk_size=4096)
    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        for schema in summary.schemas.values():
            assert schema.data.decode() == STORE.generate_msgdef(schema.name, ros_version=2)[0]
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert len(summary.chunk_indexes) > 5
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        assert {ci.compression for ci in summary.chunk_indexes} == \
            {"" if compression == "none" else compression}
        got = {}
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append((message.log_time, message.data, decoded))
    for topic, items in written.items():
        assert [(t, d) for t, d, _ in got[topic]] == items
    js = [d for _, _, d in got["/hand/joint_states"]]
    assert list(js[7].position) == [7.0, -7.0, 3.5] and js[7].header.frame_id == "f7"
    assert [d.wrench.force.z for _, _, d in got["/hand/index/tip_wrench"]] == \
        [float(i) for i in range(200)]

    with AnyReader([bag]) as any_reader:  # the directory, through metadata.yaml
        seen = {}
        for connection, t, raw in any_reader.messages():
            seen.setdefault(connection.topic, []).append((t, bytes(raw)))
            if connection.topic == "/hand/joint_states" and len(seen[connection.topic]) == 8:
                msg = any_reader.deserialize(raw, connection.msgtype)
                np.testing.assert_array_equal(msg.position, [7.0, -7.0, 3.5])
    assert seen == written


def test_metadata_is_rosbag2s(tmp_path):
    bag = tmp_path / "run"
    write_bag(bag, n=10)
    info = metadata.read(bag)
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["message_count"] == 20
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert topics["/hand/joint_states"]["message_count"] == 10
    assert qos_profiles.parse(topics["/hand/joint_states"]["topic_metadata"]
                              ["offered_qos_profiles"]) == [RELIABLE]
    assert info["duration"]["nanoseconds"] == 9 * 4_000_000


def test_split_by_size_and_by_duration(tmp_path):
    written = write_bag(tmp_path / "size", n=400, chunk_size=2048, max_bag_size=20_000,
                        compression="none")
    files = BagReader(tmp_path / "size").files
    assert len(files) >= 3
    # A file is closed at the first message past the limit: over it by less than a chunk
    # and the summary.
    assert all(20_000 <= f.stat().st_size < 20_000 + 2 * 2048 + 2000 for f in files[:-1])
    with AnyReader([tmp_path / "size"]) as r:
        assert sum(1 for _ in r.messages()) == 800
    write_bag(tmp_path / "dur", n=400, max_bag_duration_s=0.5)  # 1.6 s of messages
    info = metadata.read(tmp_path / "dur")
    assert len(info["files"]) == 4
    assert all(f["duration"]["nanoseconds"] < 500_000_000 for f in info["files"])
    assert sum(f["message_count"] for f in info["files"]) == 800
    merged = [(m.topic, m.log_time, m.data) for m in BagReader(tmp_path / "dur").messages()]
    expected = sorted(((t, lt, d) for t, items in written.items() for lt, d in items),
                      key=lambda x: x[1])
    assert sorted(merged, key=lambda x: x[1]) == expected
    assert [m[1] for m in merged] == sorted(m[1] for m in merged)


def test_truncated_file_gives_the_messages_before_and_names_the_offset(tmp_path):
    bag = tmp_path / "b"
    written = write_bag(bag, n=300, chunk_size=4096)
    (path,) = bag.glob("*.mcap")
    data = path.read_bytes()
    with open(path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    cut = chunks[4].chunk_start_offset + chunks[4].chunk_length // 2  # inside chunk 5
    path.write_bytes(data[:cut])
    reader = BagReader(bag)
    got = list(reader.messages())
    # The mcap library's own sequential reader is the oracle: what it yields before it
    # hits the cut.
    from mcap.records import Message
    theirs = []
    with pytest.raises(Exception):
        for record in StreamReader(str(path)).records:
            if isinstance(record, Message):
                theirs.append(record.data)
    assert [m.data for m in got] == theirs
    assert len(theirs) > 50 and {m.topic for m in got} == set(written)
    (err,) = reader.errors
    assert err.offset == chunks[4].chunk_start_offset
    assert f"byte offset {chunks[4].chunk_start_offset}" in str(err) and "truncated" in str(err)


def test_corrupt_chunk_is_named_and_what_precedes_it_reads(tmp_path):
    bag = tmp_path / "b"
    write_bag(bag, n=300, chunk_size=4096, compression="none")
    (path,) = bag.glob("*.mcap")
    with open(path, "rb") as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    data = bytearray(path.read_bytes())
    middle = chunks[2].chunk_start_offset + chunks[2].chunk_length - 100
    data[middle:middle + 8] = b"\xff" * 8  # inside chunk 3's records: its CRC fails
    path.write_bytes(bytes(data))
    reader = BagReader(bag)
    got = list(reader.messages())
    assert len(got) == sum(1 for m in got if m.log_time <= chunks[1].message_end_time) > 0
    (err,) = reader.errors
    assert err.offset == chunks[2].chunk_start_offset and "damaged" in str(err)


def test_not_an_mcap_file(tmp_path):
    path = tmp_path / "x.mcap"
    path.write_bytes(b"hello world, not a bag")
    reader = BagReader(path)
    assert list(reader.messages()) == []
    assert "bad magic" in str(reader.errors[0]) and "offset 0" in str(reader.errors[0])


def test_unwritable_or_taken_paths_fail_at_start(tmp_path):
    (tmp_path / "plain_file").write_text("x")
    with pytest.raises(BagWriteError, match="cannot create bag directory"):
        BagWriter(tmp_path / "plain_file" / "bag")
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):
            return  # running as root: permissions are not enforced
        with pytest.raises(BagWriteError, match="cannot create bag directory|not writable"):
            BagWriter(locked / "bag")
    finally:
        locked.chmod(0o700)
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "x").write_text("x")
    with pytest.raises(BagWriteError, match="already exists"):
        BagWriter(tmp_path / "taken")
    with pytest.raises(ValueError, match="compression"):
        BagWriter(tmp_path / "c", compression="gzip")


_FULL_DISK = """
import resource, signal, sys
sys.path[:0] = {paths!r}
from bag_helpers import JS, RELIABLE, joint_state
from hand_bag.bag_writer import BagWriter, BagWriteError
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # writes past the limit fail with EFBIG
resource.setrlimit(resource.RLIMIT_FSIZE, (60_000, 60_000))
w = BagWriter(sys.argv[1], chunk_size=2048, compression="none")
w.add_topic("/js", JS, [RELIABLE])
try:
    for i in range(100_000):
        w.write("/js", joint_state(i), 1_000 + i)
except BagWriteError as exc:
    print("ERROR", exc, flush=True)
    w.close()
    sys.exit(3)
"""


def test_full_disk_is_a_clear_error_and_the_bag_stays_readable(tmp_path):
    here = os.path.dirname(__file__)
    code = _FULL_DISK.format(paths=[here] + sys.path)
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "full")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 3, proc.stderr
    assert "the file size limit was reached" in proc.stdout
    assert "failed at byte offset" in proc.stdout
    reader = BagReader(tmp_path / "full")
    got = list(reader.messages())
    assert len(got) > 100  # every chunk written before the failure
    assert [m.data for m in got] == [joint_state(i) for i in range(len(got))]
    assert reader.errors  # and the damage at the end is reported, not hidden


@pytest.mark.parametrize("name", ["talker", "cdr_test", "multiple_files"])
def test_reads_real_rosbag2_bags_like_rosbags_does(name):
    bag = ROSBAG2_BAGS / name
    if not bag.is_dir():
        pytest.skip("rosbag2 test bags not present")
    ours = [(m.topic, m.log_time, m.data) for m in BagReader(bag).messages()]
    files = sorted(bag.glob("*.mcap"))
    theirs = []
    for file in files:  # the mcap library's reader, file by file, in log-time order
        with open(file, "rb") as f:
            theirs += [(c.topic, m.log_time, m.data)
                       for _s, c, m in make_reader(f).iter_messages(log_time_order=True)]
    assert ours == sorted(theirs, key=lambda x: x[1]) and ours
    if name != "talker":  # (rosbags 0.11 yields no messages from talker's file)
        with AnyReader(files if name == "multiple_files" else [bag]) as r:
            via_rosbags = [(c.topic, t, bytes(raw)) for c, t, raw in r.messages()]
        assert sorted(via_rosbags) == sorted(ours)


def test_mcap_library_file_with_ros2idl_schema(tmp_path):
    """A ROS 2 profile MCAP written by the mcap library itself, with an IDL schema for a
    type no typestore knows."""
    idl = ("module demo_msgs { module msg {\n"
           "  struct Sample { double value; string label; sequence<int32> counts; };\n"
           "}; };\n")
    path = tmp_path / "idl.mcap"
    from hand_bag import schemas
    store = get_typestore(Stores.EMPTY)
    schemas.register_schema(store, "demo_msgs/msg/Sample", "ros2idl",
                            "=" * 80 + "\nIDL: demo_msgs/msg/Sample\n" + idl)
    sample = store.types["demo_msgs/msg/Sample"]
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("demo_msgs/msg/Sample", "ros2idl",
                                ("=" * 80 + "\nIDL: demo_msgs/msg/Sample\n" + idl).encode())
        cid = w.register_channel("/demo", "cdr", sid)
        payloads = [bytes(store.serialize_cdr(sample(float(i), f"n{i}",
                                                     np.arange(i, dtype=np.int32)),
                                              "demo_msgs/msg/Sample")) for i in range(5)]
        for i, p in enumerate(payloads):
            w.add_message(cid, 10 + i, p, 10 + i)
        w.finish()
    reader = BagReader(path)
    assert reader.topics["/demo"].schema_encoding == "ros2idl"
    assert [m.data for m in reader.messages()] == payloads


def test_stream_reader_agrees_on_a_finished_bag(tmp_path):
    written = write_bag(tmp_path / "b", n=50, chunk_size=1024)
    (path,) = (tmp_path / "b").glob("*.mcap")
    from mcap.records import Message
    theirs = [r.data for r in StreamReader(str(path), validate_crcs=True).records
              if isinstance(r, Message)]
    ours = [m.data for m in BagReader(path).messages()]
    assert sorted(theirs) == sorted(ours) and len(ours) == 100
    shutil.rmtree(tmp_path / "b")


def test_qos_dialects():
    old = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n"
    assert qos_profiles.parse(old) == [qos_profiles.profile("reliable", "transient_local",
                                                            "unknown", 0)]
    new = qos_profiles.dump([qos_profiles.profile("best_effort", "volatile", "keep_last", 5)])
    assert "reliability: best_effort" in new and "sec: 9223372036" in new
    assert qos_profiles.parse(new)[0]["reliability"] == "best_effort"
    play = qos_profiles.playback_profile(qos_profiles.parse(old))
    assert play["durability"] == "transient_local" and play["depth"] == 10
    mixed = [qos_profiles.profile("reliable"), qos_profiles.profile("best_effort")]
    assert qos_profiles.subscription_profile(mixed, 100)["reliability"] == "best_effort"


def test_joint_state_helper_is_real_cdr():
    decoded = STORE.deserialize_cdr(joint_state(3), JS)
    assert list(decoded.position) == [3.0, -3.0, 1.5]
