"""Bag files checked with libraries that are not ours (mcap + mcap-ros2-support, rosbags)
and with bags that real rosbag2 wrote; no DDS here."""

import heapq
import os
import shutil
import struct
import subprocess
import sys

import pytest
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from std_msgs.msg import String
from test_msgs.msg import Empty

from bag_helpers import JAZZY_BAGS, JS, RELIABLE, ROSBAG2_BAGS, decoded, joint_state, write_bag
from hand_bag import metadata, qos_profiles, schemas
from hand_bag.bag_reader import BagFormatError, BagReader
from hand_bag.bag_writer import BagWriteError, BagWriter
from hand_bag.log_timeline import BACK_STEP_NS, LogTimeline

ALL_ROSBAG2_BAGS = sorted([*ROSBAG2_BAGS.iterdir(), *JAZZY_BAGS.iterdir()])
MCAP_ROSBAG2_BAGS = [b for b in ALL_ROSBAG2_BAGS
                     if b.is_dir() and b.name != "sqlite3_storage"]


def _their_order(files):
    """Every message of the files as the mcap library's plain record stream gives them
    (file order, no index), then sorted by log time (stable: file order breaks ties)."""
    theirs = []
    for file in files:
        channels = {}
        for record in StreamReader(str(file)).records:
            if hasattr(record, "topic") and hasattr(record, "message_encoding"):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                theirs.append((channels[record.channel_id], record.log_time, record.data))
    return sorted(theirs, key=lambda m: m[1])


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_two_readers_see_every_message(tmp_path, compression):
    """mcap-ros2-support decodes our bag from our schemas; rosbags reads it via metadata.yaml."""
    bag = tmp_path / "b"
    written = write_bag(bag, compression=compression, chunk_size=4096)
    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert reader.get_header().profile == "ros2"
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert len(summary.chunk_indexes) > 5
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
        assert {ci.compression for ci in summary.chunk_indexes} == \
            {"" if compression == "none" else compression}
        hashes = {c.topic: c.metadata["topic_type_hash"] for c in summary.channels.values()}
        got = {}
        for _schema, channel, message, msg in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append((message.log_time, message.data, msg))
    assert hashes["/hand/joint_states"] == \
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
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
    assert seen == written


def test_schemas_are_the_ones_rosbag2_wrote():
    """Our schema text equals what Jazzy's rosbag2 wrote, where the interface files match."""
    with open(JAZZY_BAGS / "topics_and_services" / "topics_and_services_0.mcap", "rb") as f:
        theirs = {s.name: (s.encoding, s.data.decode())
                  for s in make_reader(f).get_summary().schemas.values()}
    for name in ("std_msgs/msg/String", "test_msgs/msg/Empty", "std_srvs/srv/Trigger_Event"):
        assert schemas.message_definition(name) == theirs[name], name
    # The layout rule: the type's own text first, each dependency once after its header.
    encoding, text = schemas.message_definition(JS)
    assert encoding == "ros2msg" and text.startswith("# This is a message that holds data")
    for dep in ("std_msgs/Header", "builtin_interfaces/Time"):
        assert text.count(f"\n{'=' * 80}\nMSG: {dep}\n") == 1
    assert schemas.message_definition("test_msgs/msg/WStrings")[0] == "ros2idl"
    with pytest.raises(schemas.DefinitionNotFound):
        schemas.message_definition("no_such_pkg/msg/Nothing")


def test_metadata_is_rosbag2s(tmp_path):
    """metadata.yaml is rosbag2 Jazzy's version 9 with counts, durations and QoS."""
    bag = tmp_path / "run"
    write_bag(bag, n=10)
    info = metadata.read(bag)
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["run_0.mcap"]
    assert info["message_count"] == 20
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert topics["/hand/joint_states"]["message_count"] == 10
    assert topics["/hand/joint_states"]["topic_metadata"]["type_description_hash"] == \
        schemas.type_hash(JS) != ""
    assert qos_profiles.parse(topics["/hand/joint_states"]["topic_metadata"]
                              ["offered_qos_profiles"]) == [RELIABLE]
    assert info["duration"]["nanoseconds"] == 9 * 4_000_000


def test_metadata_is_replaced_whole_or_not_at_all(tmp_path, monkeypatch):
    """A crash before metadata.yaml's rename leaves the old file whole and parseable."""
    bag = tmp_path / "b"
    writer = BagWriter(bag)
    writer.add_topic("/hand/joint_states", JS, [RELIABLE])
    writer.write("/hand/joint_states", joint_state(0), 1_000)
    writer.flush()
    before = (bag / "metadata.yaml").read_bytes()
    writer.write("/hand/joint_states", joint_state(1), 2_000)

    def crash(*_args):
        raise OSError(5, "power cut")
    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(BagWriteError):
        writer.flush()
    assert (bag / "metadata.yaml").read_bytes() == before
    assert metadata.read(bag)["message_count"] == 1
    monkeypatch.undo()


def test_split_by_size_and_by_duration(tmp_path):
    """Split files close at their limits and read back merged, log times never going back."""
    written = write_bag(tmp_path / "size", n=400, chunk_size=2048, max_bag_size=20_000,
                        compression="none")
    files = BagReader(tmp_path / "size").files
    assert len(files) >= 3
    # A file is closed at the first message past the limit: its data section (all but the
    # summary, whose start the footer gives) is over it by less than a chunk and its index.
    for f in files[:-1]:
        tail = f.read_bytes()[-28:]  # footer record (29 bytes less its opcode) + magic
        summary_start = struct.unpack("<Q", tail[:8])[0]
        assert 20_000 <= f.stat().st_size and summary_start < 20_000 + 2 * 2048 + 500, f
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
    times = [m[1] for m in merged]
    assert times == sorted(times)


def test_log_timeline_never_goes_back():
    """Stepped-back receive times give monotonic log times: jitter clamped, resets shifted."""
    timeline = LogTimeline()
    got = [timeline.stamp(t) for t in (100, 200, 150, 300)]  # 50 ns of jitter back
    assert [s.log_ns for s in got] == [100, 200, 200, 300]
    assert not any(s.shifted_ns for s in got)
    back = timeline.stamp(300 - 5 * BACK_STEP_NS)  # a sim reset: 0.5 s back
    assert back.shifted_ns == 5 * BACK_STEP_NS and back.log_ns == 300
    assert timeline.stamp(300 - 5 * BACK_STEP_NS + 40).log_ns == 340  # the interval kept


def test_truncated_file_gives_the_messages_before_and_names_the_offset(tmp_path):
    """A cut file reads up to the cut, as mcap's stream reader does, naming the offset."""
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
    assert not reader.complete
    got = list(reader.messages())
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
    """A chunk failing its CRC ends the messages there and is named by its offset."""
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
    assert reader.complete  # the summary is intact: the indexed reader reads it
    got = list(reader.messages())
    assert len(got) == sum(1 for m in got if m.log_time <= chunks[1].message_end_time) > 0
    (err,) = reader.errors
    assert err.offset == chunks[2].chunk_start_offset and "damaged" in str(err)


def test_not_an_mcap_file(tmp_path):
    """A file that is not MCAP is named as such, at offset 0."""
    path = tmp_path / "x.mcap"
    path.write_bytes(b"hello world, not a bag")
    reader = BagReader(path)
    assert list(reader.messages()) == []
    assert "bad magic" in str(reader.errors[0]) and "offset 0" in str(reader.errors[0])


def test_unwritable_or_taken_paths_fail_at_start(tmp_path):
    """A path that cannot be a new bag fails when the writer is made, saying why."""
    (tmp_path / "plain_file").write_text("x")
    with pytest.raises(BagWriteError, match="cannot create bag directory"):
        BagWriter(tmp_path / "plain_file" / "bag")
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
    """A full disk is one clear error naming the offset; every chunk before it reads."""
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
    assert [decoded(m.data, JS) for m in got] == \
        [decoded(joint_state(i), JS) for i in range(len(got))]
    assert reader.errors  # and the damage at the end is reported, not hidden


@pytest.mark.parametrize("bag", MCAP_ROSBAG2_BAGS, ids=lambda b: b.name)
def test_every_rosbag2_bag_reads_in_log_time_order(bag):
    """Every bag rosbag2 wrote gives each message once, in log-time order."""
    reader = BagReader(bag)
    assert reader.complete and not reader.errors
    ours = [(m.topic, m.log_time, m.data) for m in reader.messages()]
    assert not reader.errors
    assert ours == _their_order(reader.files) and ours
    assert sum(t.message_count for t in reader.topics.values()) == len(ours)


def test_a_bag_whose_file_order_is_not_time_order_reads_in_time_order():
    """rosbag2 wrote these messages out of log-time order: they come out in time order."""
    bag = JAZZY_BAGS / "out_of_order"
    with open(bag / "out_of_order_0.mcap", "rb") as f:
        file_order = [m.log_time for _s, _c, m in make_reader(f).iter_messages(
            log_time_order=False)]
    assert file_order != sorted(file_order)
    got = [m for m in BagReader(bag).messages()]
    assert [m.log_time for m in got] == sorted(file_order)
    assert [m.data for m in got] == [serialize_message(String(data=f"o{i}"))
                                     for i in range(10)]


def test_split_files_merge_by_log_time_whatever_their_order(tmp_path):
    """Two split files whose time ranges interleave merge into one log-time order."""
    bag = tmp_path / "b"
    bag.mkdir()
    times = {0: [10, 40, 70, 95], 1: [20, 30, 90, 99]}
    for index, stamps in times.items():
        with open(bag / f"b_{index}.mcap", "wb") as f:
            w = Writer(f)
            w.start(profile="ros2", library="test")
            cid = w.register_channel("/s", "cdr", w.register_schema(
                "std_msgs/msg/String", "ros2msg", b"string data"))
            for t in reversed(stamps):  # each file out of order too
                w.add_message(cid, t, serialize_message(String(data=str(t))), t)
            w.finish()
    got = [m.log_time for m in BagReader(bag).messages()]
    assert got == sorted(times[0] + times[1])
    assert list(heapq.merge(*times.values())) == got


def test_first_message_before_the_statistics_start_is_read(tmp_path):
    """A first message before the statistics' start is in the range and read."""
    path = tmp_path / "late_stats.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        cid = w.register_channel("/s", "cdr", w.register_schema(
            "std_msgs/msg/String", "ros2msg", b"string data"))
        for t in (0, 100, 200):
            w.add_message(cid, t, serialize_message(String(data=str(t))), t)
        w._Writer__statistics.message_start_time = 100  # as a writer that took 0 for unset
        w.finish()
    with open(path, "rb") as f:
        assert make_reader(f).get_summary().statistics.message_start_time == 100
    reader = BagReader(path)
    assert reader.time_range() == (0, 200)
    assert reader.first_log_time() == 0
    assert [m.log_time for m in reader.messages()] == [0, 100, 200]


def test_sim_time_zero_bag_starts_at_zero():
    """rosbag2's sim-time bag whose first message is at log time 0 keeps it."""
    reader = BagReader(JAZZY_BAGS / "sim_time_zero")
    assert reader.time_range()[0] == 0 and reader.first_log_time() == 0
    assert len(list(reader.messages())) == 10


def test_service_events_and_empty_messages_of_rosbag2():
    """rosbag2's service event topic (schema: the srv text) and Empty messages read."""
    reader = BagReader(JAZZY_BAGS / "topics_and_services")
    events = reader.topics["/hand/sim/reset/_service_event"]
    assert events.type == "std_srvs/srv/Trigger_Event" and events.message_count > 0
    assert "\n---\n" in events.schema_text and "SRV: std_srvs/srv/Trigger" in events.schema_text
    empty = reader.topics["/empty"]
    assert empty.type == "test_msgs/msg/Empty" and empty.schema_text == ""
    got = [decoded(m.data, empty.type) for m in reader.messages({"/empty"})]
    assert len(got) == empty.message_count > 0 and all(m == Empty() for m in got)


def test_foreign_serialization_format_is_named():
    """A topic rosbag2 stored in a format that is not CDR keeps its format name."""
    reader = BagReader(JAZZY_BAGS / "json_format")
    assert reader.topics["/as_json"].message_encoding == "json"
    assert reader.topics["/chatter"].message_encoding == "cdr"


def test_sqlite3_bag_is_named_not_read():
    """A sqlite3 bag is refused with what it is, before any MCAP parsing."""
    with pytest.raises(BagFormatError, match="sqlite3"):
        BagReader(JAZZY_BAGS / "sqlite3_storage")
    with pytest.raises(BagFormatError, match="sqlite3"):
        BagReader(JAZZY_BAGS / "sqlite3_storage" / "sqlite3_storage_0.db3")


def test_stream_reader_agrees_on_a_finished_bag(tmp_path):
    """The mcap library's CRC-checking stream reader finds the same messages."""
    write_bag(tmp_path / "b", n=50, chunk_size=1024)
    (path,) = (tmp_path / "b").glob("*.mcap")
    theirs = [r.data for r in StreamReader(str(path), validate_crcs=True).records
              if isinstance(r, Message)]
    ours = [m.data for m in BagReader(path).messages()]
    assert sorted(theirs) == sorted(ours) and len(ours) == 100
    shutil.rmtree(tmp_path / "b")


def test_qos_dialects():
    """Old enum and Jazzy QoS dialects read alike; recorder and player QoS follow rosbag2."""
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
    latched = qos_profiles.profile("reliable", "transient_local")
    assert qos_profiles.compatible(qos_profiles.profile("reliable"), latched)
    assert not qos_profiles.compatible(latched, qos_profiles.profile("reliable"))
    assert not qos_profiles.compatible(qos_profiles.profile("reliable"), mixed[1])
