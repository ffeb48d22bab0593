"""Read ROS 2 MCAP bags: ours, `ros2 bag record`'s, or any ROS 2 profile MCAP file.

Plain Python, no middleware. Messages come out as the serialised bytes stored in the file,
in log-time order: each file through the mcap library's indexed reader
(`iter_messages(log_time_order=True)`, which orders overlapping chunks and out-of-order
writes), the files of a split bag merged by log time. A file without an index (a recorder
killed before it wrote its summary) is read by `recovery_scan.RecoveryScan`, which
gives every message before the damage and a `BagCorruptError` naming the file and offset;
`hand bag reindex` makes such a file whole.
"""

from __future__ import annotations

import heapq
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Schema
from mcap.stream_reader import breakup_chunk

from hand_bag import metadata, qos_profiles
from hand_bag.recovery_scan import MAGIC, BagCorruptError, RecoveryScan

SQLITE_MAGIC = b"SQLite format 3\x00"
# What a broken file or record can raise from the mcap library and the stdlib underneath.
READ_ERRORS = (McapError, ValueError, EOFError, KeyError, IndexError, UnicodeDecodeError,
               RuntimeError, OSError, MemoryError)


class BagFormatError(ValueError):
    """A bag that hand_bag cannot read at all (another storage format)."""


@dataclass
class BagTopic:
    """A topic in a bag: its type, how that type is described, and the QoS it was
    offered with."""

    name: str
    type: str
    schema_encoding: str = ""
    schema_text: str = ""
    message_encoding: str = "cdr"
    qos: list[dict[str, Any]] = field(default_factory=list)
    type_hash: str = ""
    message_count: int = 0


@dataclass(slots=True)
class BagMessage:
    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int
    sequence: int = 0


def _sqlite_error(where: Path) -> BagFormatError:
    return BagFormatError(
        f"{where} is a rosbag2 sqlite3 bag: hand_bag reads only MCAP storage (convert it "
        "with `ros2 bag convert`, output storage_id mcap, or record with -s mcap)")


def bag_files(path: str | os.PathLike) -> list[Path]:
    """The MCAP files of a bag directory (metadata.yaml's order, else by split index) or
    a file. A bag of another storage (sqlite3) is a BagFormatError."""
    p = Path(path)
    if p.is_file():
        with open(p, "rb") as f:
            if f.read(len(SQLITE_MAGIC)) == SQLITE_MAGIC:
                raise _sqlite_error(p)
        return [p]
    if not p.is_dir():
        raise FileNotFoundError(f"no bag at {p} (expected a bag directory or an .mcap file)")
    info = metadata.read(p)
    storage = (info or {}).get("storage_identifier") or ""
    if storage == "sqlite3" or (not info and list(p.glob("*.db3"))):
        raise _sqlite_error(p)
    if storage and storage != "mcap":
        raise BagFormatError(f"{p} has storage '{storage}': hand_bag reads only MCAP bags")
    if info and info.get("relative_file_paths"):
        files = [p / f for f in info["relative_file_paths"]]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            raise FileNotFoundError(f"{p}/metadata.yaml names missing files: "
                                    f"{', '.join(missing)}")
        return files
    files = sorted(p.glob("*.mcap"), key=_split_index)
    if not files:
        raise FileNotFoundError(f"bag directory {p} holds no .mcap file")
    return files


def _split_index(path: Path) -> tuple[int, str]:
    stem = path.stem.rsplit("_", 1)
    return (int(stem[1]) if len(stem) == 2 and stem[1].isdigit() else -1, path.name)


def _read_summary(file: Path) -> Any:
    """The file's summary section, or None (no summary, or not readable)."""
    try:
        with open(file, "rb") as f:
            return make_reader(f).get_summary()
    except READ_ERRORS:
        return None


def _indexed(summary: Any) -> bool:
    """The indexed reader can serve the file: it has a summary with chunk indexes (or it
    has no messages at all)."""
    if summary is None:
        return False
    if summary.chunk_indexes:
        return True
    return summary.statistics is not None and summary.statistics.message_count == 0


class BagReader:
    """A ROS 2 MCAP bag (directory or file): its topics, its messages in log-time order."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.files = bag_files(self.path)
        self.metadata = metadata.read(self.path) if self.path.is_dir() else None
        self._recorded_qos = metadata.recorded_qos(self.metadata)
        self.errors: list[BagCorruptError] = []
        self.topics: dict[str, BagTopic] = {}
        self.summaries: dict[Path, Any] = {}
        for file in self.files:
            summary = _read_summary(file)
            if _indexed(summary):
                self.summaries[file] = summary
                self._add_summary_topics(summary)
        if not self.complete:
            self._check_magic()

    def _check_magic(self) -> None:
        for file in self.files:
            if file in self.summaries:
                continue
            with open(file, "rb") as f:
                magic = f.read(len(MAGIC))
            if magic != MAGIC:
                self._note(BagCorruptError(file, 0, "not an MCAP file (bad magic)"
                                           if len(magic) == len(MAGIC) else
                                           "file is empty or shorter than the MCAP magic"))

    def _add_summary_topics(self, summary: Any) -> None:
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        for channel in summary.channels.values():
            topic = self._topic(channel, summary.schemas.get(channel.schema_id))
            topic.message_count += counts.get(channel.id, 0)

    def _topic(self, channel: Channel, schema: Schema | None) -> BagTopic:
        topic = self.topics.get(channel.topic)
        if topic is None:
            qos = qos_profiles.parse(channel.metadata.get("offered_qos_profiles", "")) \
                or self._recorded_qos.get(channel.topic, [])
            topic = BagTopic(
                name=channel.topic, type=schema.name if schema else "",
                schema_encoding=schema.encoding if schema else "",
                schema_text=schema.data.decode(errors="replace") if schema else "",
                message_encoding=channel.message_encoding, qos=qos,
                type_hash=channel.metadata.get("topic_type_hash", ""))
            self.topics[channel.topic] = topic
        return topic

    @property
    def complete(self) -> bool:
        """Every file has its summary and indexes (finished cleanly)."""
        return len(self.summaries) == len(self.files)

    def messages(self, topics: set[str] | None = None,
                 start_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages of the chosen topics (all if None) at or after `start_ns` (all if None),
        in log-time order across files. Damage in a file ends that file's messages and is
        appended to `self.errors`."""
        self.errors.clear()
        if not self.complete:
            self._check_magic()
        streams = [self._file_messages(f, topics, start_ns) for f in self.files]
        if len(streams) == 1:
            yield from streams[0]
        else:
            yield from heapq.merge(*streams, key=lambda m: m.log_time)

    def _file_messages(self, file: Path, topics: set[str] | None,
                       start_ns: int | None) -> Iterator[BagMessage]:
        if file in self.summaries:
            yield from self._indexed_messages(file, topics, start_ns)
        else:
            yield from self._recovered_messages(file, topics, start_ns)

    def _indexed_messages(self, file: Path, topics: set[str] | None,
                          start_ns: int | None) -> Iterator[BagMessage]:
        with open(file, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            try:
                for _schema, channel, message in reader.iter_messages(
                        topics=None if topics is None else list(topics),
                        start_time=start_ns, log_time_order=True):
                    yield BagMessage(channel.topic, self.topics[channel.topic].type,
                                     message.data, message.log_time, message.publish_time,
                                     message.sequence)
            except READ_ERRORS as exc:
                self._note(self._locate_damage(file, exc))

    def _locate_damage(self, file: Path, exc: BaseException) -> BagCorruptError:
        """The first chunk of `file` that does not read back whole (file order), named by
        its offset; the mcap library's own error does not say where."""
        summary = self.summaries[file]
        with open(file, "rb") as f:
            for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                try:
                    f.seek(index.chunk_start_offset + 9)
                    chunk = Chunk.read(ReadDataStream(f))
                    list(breakup_chunk(chunk, validate_crc=True))
                except READ_ERRORS as chunk_exc:
                    return BagCorruptError(file, index.chunk_start_offset,
                                           f"damaged chunk: {chunk_exc or type(chunk_exc).__name__}")
        return BagCorruptError(file, 0, f"unreadable: {exc or type(exc).__name__}")

    def _recovered_messages(self, file: Path, topics: set[str] | None,
                            start_ns: int | None) -> Iterator[BagMessage]:
        """A file without its index, read record by record up to its end or its damage,
        then ordered by log time (as the mcap library orders an unindexed file)."""
        scan = RecoveryScan(file)
        found = []
        try:
            for channel, message in scan.messages():
                if topics is not None and channel.topic not in topics:
                    continue
                if start_ns is not None and message.log_time < start_ns:
                    continue
                topic = self.topics.get(channel.topic)
                if topic is None:
                    topic = self._topic(channel, scan.schemas.get(channel.schema_id))
                found.append(BagMessage(channel.topic, topic.type, message.data,
                                        message.log_time, message.publish_time,
                                        message.sequence))
        except BagCorruptError as exc:
            self._note(exc)
        found.sort(key=lambda m: m.log_time)  # stable: equal times keep file order
        yield from found

    def _note(self, exc: BagCorruptError) -> None:
        if not any((e.path, e.offset) == (exc.path, exc.offset) for e in self.errors):
            self.errors.append(exc)

    def scan_topics(self) -> None:
        """Find the topics and counts of files without an index by reading them."""
        if self.complete:
            return
        counts: dict[str, int] = {}
        for file in self.files:
            if file in self.summaries:
                continue
            scan = RecoveryScan(file)
            try:
                for channel, _message in scan.messages():
                    if channel.topic not in self.topics:
                        self._topic(channel, scan.schemas.get(channel.schema_id))
                    counts[channel.topic] = counts.get(channel.topic, 0) + 1
            except BagCorruptError as exc:
                self._note(exc)
        for name, n in counts.items():
            self.topics[name].message_count += n

    def time_range(self) -> tuple[int, int]:
        """(first, last) log time in ns. From the summaries, taking each chunk's own
        range as well as the statistics (a writer's statistics may start after the first
        message); files without a summary are read."""
        first, last = None, None
        for file in self.files:
            summary = self.summaries.get(file)
            if summary is not None:
                times = []
                stats = summary.statistics
                if stats is not None and stats.message_count:
                    times += [stats.message_start_time, stats.message_end_time]
                for index in summary.chunk_indexes:
                    if index.message_index_offsets:  # a chunk that holds messages
                        times += [index.message_start_time, index.message_end_time]
            else:
                times = [m.log_time for m in self._recovered_messages(file, None, None)]
            if times:
                first = min(times) if first is None else min(first, min(times))
                last = max(times) if last is None else max(last, max(times))
        return (first or 0), (last or 0)

    def first_log_time(self) -> int | None:
        """The log time of the bag's first message, as the time-ordered reader gives it
        (None for a bag without messages): playback's origin."""
        stream = self.messages()
        try:
            first = next(stream, None)
        finally:
            stream.close()
        return None if first is None else first.log_time
