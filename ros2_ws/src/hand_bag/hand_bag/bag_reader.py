"""Read ROS 2 MCAP bags: ours, `ros2 bag record -s mcap`'s, or any ROS 2 profile MCAP file.

Plain Python, no middleware. Messages come out as the serialised bytes stored in the file.
Records are scanned in file order with their byte offsets known, so a truncated file
(a recorder killed mid-write) or a corrupt chunk gives every message before the damage
and then a `BagCorruptError` that names the file and the offset, instead of nothing.
"""

from __future__ import annotations

import heapq
import io
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, Iterator

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk

from hand_bag import metadata, qos_profiles

MAGIC = b"\x89MCAP0\r\n"


class BagCorruptError(ValueError):
    """A bag file ends early or holds a damaged record."""

    def __init__(self, path: Path, offset: int, reason: str) -> None:
        self.path = Path(path)
        self.offset = offset
        self.reason = reason
        super().__init__(f"{path}: {reason} at byte offset {offset}; the messages before "
                         "it were read")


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


@dataclass
class BagMessage:
    topic: str
    type: str
    data: bytes
    log_time: int
    publish_time: int
    sequence: int = 0


def bag_files(path: str | os.PathLike) -> list[Path]:
    """The MCAP files of a bag directory (metadata.yaml's order, else by name) or a file."""
    p = Path(path)
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise FileNotFoundError(f"no bag at {p} (expected a bag directory or an .mcap file)")
    info = metadata.read(p)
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


class _FileScan:
    """Records of one MCAP file in order, each with its byte offset."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.size = path.stat().st_size
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.footer_seen = False

    def messages(self) -> Iterator[tuple[Channel, Message]]:
        """(channel, message) for every message, chunked or not."""
        with open(self.path, "rb") as f:
            magic = f.read(len(MAGIC))
            if magic != MAGIC:
                raise BagCorruptError(self.path, 0, "not an MCAP file (bad magic)"
                                      if len(magic) == len(MAGIC) else "file is empty or "
                                      "shorter than the MCAP magic")
            offset = len(MAGIC)
            while True:
                opcode, body, next_offset = self._record(f, offset)
                if opcode is None:
                    return
                try:
                    if opcode == Opcode.CHUNK:
                        chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
                        records = breakup_chunk(chunk, validate_crc=True)
                    else:
                        records = [self._parse(opcode, body)]
                except (McapError, ValueError, struct.error, EOFError, KeyError,
                        UnicodeDecodeError, RuntimeError) as exc:
                    raise BagCorruptError(self.path, offset, f"damaged record (opcode "
                                          f"0x{opcode:02x}): {exc or type(exc).__name__}") \
                        from None
                for record in records:
                    if isinstance(record, Schema):
                        self.schemas[record.id] = record
                    elif isinstance(record, Channel):
                        self.channels[record.id] = record
                    elif isinstance(record, Message):
                        channel = self.channels.get(record.channel_id)
                        if channel is None:
                            raise BagCorruptError(self.path, offset, "message on channel "
                                                  f"{record.channel_id}, never declared")
                        yield channel, record
                if opcode == Opcode.FOOTER:
                    self.footer_seen = True
                    return
                offset = next_offset

    def _record(self, f: BinaryIO, offset: int) -> tuple[int | None, bytes, int]:
        header = f.read(9)
        if not header:
            # Clean end without a footer: a recording that stopped between records.
            raise BagCorruptError(self.path, offset, "file ends without the MCAP footer "
                                  "(the recorder did not finish it)")
        if len(header) < 9:
            raise BagCorruptError(self.path, offset, "truncated record header")
        opcode, length = struct.unpack("<BQ", header)
        if length > self.size - offset - 9:
            raise BagCorruptError(self.path, offset, f"truncated record (opcode "
                                  f"0x{opcode:02x} of {length} bytes runs past the end of "
                                  f"the {self.size}-byte file)")
        body = f.read(length)
        return opcode, body, offset + 9 + length

    @staticmethod
    def _parse(opcode: int, body: bytes) -> Any:
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.SCHEMA:
            return Schema.read(stream)
        if opcode == Opcode.CHANNEL:
            return Channel.read(stream)
        if opcode == Opcode.MESSAGE:
            return Message.read(stream, len(body))
        return None  # indexes, statistics, metadata, attachments: not needed to play


class BagReader:
    """A ROS 2 MCAP bag (directory or file): its topics, its messages in time order."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.files = bag_files(self.path)
        self.metadata = metadata.read(self.path) if self.path.is_dir() else None
        self._recorded_qos = metadata.recorded_qos(self.metadata)
        self.errors: list[BagCorruptError] = []
        self.topics: dict[str, BagTopic] = {}
        self.summaries: dict[Path, Any] = {}
        for file in self.files:
            self._read_summary(file)

    def _read_summary(self, file: Path) -> None:
        """Topics and counts from the file's summary section, when it has one."""
        try:
            with open(file, "rb") as f:
                summary = make_reader(f).get_summary()
        except Exception:  # noqa: BLE001 - no usable summary: a scan finds the topics
            summary = None
        if summary is None:
            return
        self.summaries[file] = summary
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
        """Every file has its summary (finished cleanly)."""
        return len(self.summaries) == len(self.files)

    def messages(self, topics: set[str] | None = None,
                 start_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages of the chosen topics in log-time order across files. Damage in a file
        ends that file's messages and is appended to `self.errors`."""
        self.errors.clear()
        streams = [self._file_messages(f, topics, start_ns) for f in self.files]
        if len(streams) == 1:
            yield from streams[0]
        else:
            yield from heapq.merge(*streams, key=lambda m: m.log_time)

    def _file_messages(self, file: Path, topics: set[str] | None,
                       start_ns: int | None) -> Iterator[BagMessage]:
        scan = _FileScan(file)
        try:
            for channel, message in scan.messages():
                if topics is not None and channel.topic not in topics:
                    continue
                if start_ns is not None and message.log_time < start_ns:
                    continue
                topic = self.topics.get(channel.topic)
                if topic is None:
                    topic = self._topic(channel, scan.schemas.get(channel.schema_id))
                    topic.message_count = 0
                yield BagMessage(channel.topic, topic.type, message.data, message.log_time,
                                 message.publish_time, message.sequence)
        except BagCorruptError as exc:
            self._note(exc)

    def _note(self, exc: BagCorruptError) -> None:
        if not any((e.path, e.offset) == (exc.path, exc.offset) for e in self.errors):
            self.errors.append(exc)

    def scan_topics(self) -> None:
        """Find the topics of files without a summary by reading them (counts included)."""
        if self.complete:
            return
        counts: dict[str, int] = {}
        for file in self.files:
            if file in self.summaries:
                continue
            scan = _FileScan(file)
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
        """(first, last) log time in ns, from the summaries, else by reading."""
        first, last = None, None
        for file in self.files:
            stats = self.summaries[file].statistics if file in self.summaries else None
            if stats is not None:
                times = [stats.message_start_time, stats.message_end_time] \
                    if stats.message_count else []
            else:
                times = [m.log_time for m in self._file_messages(file, None, None)]
            if times:
                first = min(times) if first is None else min(first, min(times))
                last = max(times) if last is None else max(last, max(times))
        return (first or 0), (last or 0)
