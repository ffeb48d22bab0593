"""Recovery: reading what a crash left, and `hand bag reindex` (like `ros2 bag reindex`).

A recorder killed mid-run (SIGKILL, a power cut) leaves its last file without a summary
or indexes, and a metadata.yaml from its last flush. `RecoveryScan` reads such a file
record by record with each record's byte offset known, so it gives every message before
the end or the damage, then a `BagCorruptError` naming the file and the offset. The
reader uses it only for files without an index; everything else goes through the mcap
library's indexed reader.

`reindex` rewrites each file without a summary with everything readable in it (the
damaged tail is dropped: it was unreadable anyway) plus indexes and summary, and rebuilds
metadata.yaml from the files. Files that are whole are left as they are.
"""

from __future__ import annotations

import io
import os
import struct
from pathlib import Path
from typing import Any, BinaryIO, Iterator

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

from hand_bag import metadata
from hand_bag.bag_reader import MAGIC, BagCorruptError, BagReader
from hand_bag.bag_writer import LIBRARY
from hand_bag.metadata import FileRecord, TopicRecord
_RECORD_HEADER = 9  # opcode (1) + length (8)


class RecoveryScan:
    """Records of one MCAP file in file order, each with its byte offset."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.size = self.path.stat().st_size
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.footer_seen = False

    def messages(self) -> Iterator[tuple[Channel, Message]]:
        """(channel, message) for every message, chunked or not, in file order."""
        with open(self.path, "rb") as f:
            magic = f.read(len(MAGIC))
            if magic != MAGIC:
                raise BagCorruptError(self.path, 0, "not an MCAP file (bad magic)"
                                      if len(magic) == len(MAGIC) else "file is empty or "
                                      "shorter than the MCAP magic")
            offset = len(MAGIC)
            while True:
                opcode, body, next_offset = self._record(f, offset)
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

    def _record(self, f: BinaryIO, offset: int) -> tuple[int, bytes, int]:
        header = f.read(_RECORD_HEADER)
        if not header:
            # Clean end without a footer: a recording that stopped between records.
            raise BagCorruptError(self.path, offset, "file ends without the MCAP footer "
                                  "(the recorder did not finish it)")
        if len(header) < _RECORD_HEADER:
            raise BagCorruptError(self.path, offset, "truncated record header")
        opcode, length = struct.unpack("<BQ", header)
        if length > self.size - offset - _RECORD_HEADER:
            raise BagCorruptError(self.path, offset, f"truncated record (opcode "
                                  f"0x{opcode:02x} of {length} bytes runs past the end of "
                                  f"the {self.size}-byte file)")
        body = f.read(length)
        return opcode, body, offset + _RECORD_HEADER + length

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


def _rewrite(path: Path) -> tuple[int, BagCorruptError | None]:
    """Rewrite `path` with its readable messages; (messages kept, the damage found)."""
    tmp = path.with_name(path.name + ".reindex")
    scan = RecoveryScan(path)
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    kept, damage = 0, None
    with open(tmp, "wb") as out:
        writer = Writer(out, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library=LIBRARY)
        try:
            for channel, message in scan.messages():
                if channel.id not in channels:
                    schema = scan.schemas.get(channel.schema_id)
                    if schema is not None and schema.id not in schemas:
                        schemas[schema.id] = writer.register_schema(schema.name,
                                                                    schema.encoding,
                                                                    schema.data)
                    channels[channel.id] = writer.register_channel(
                        channel.topic, channel.message_encoding,
                        schemas.get(channel.schema_id, 0), dict(channel.metadata))
                writer.add_message(channels[channel.id], message.log_time, message.data,
                                   message.publish_time, message.sequence)
                kept += 1
        except BagCorruptError as exc:
            damage = exc
        writer.finish()
        out.flush()
        os.fsync(out.fileno())
    os.replace(tmp, path)
    metadata.sync_directory(path.parent)
    return kept, damage


def reindex(directory: str | os.PathLike) -> list[str]:
    """Repair the bag directory in place; a line per file saying what was done."""
    directory = Path(directory)
    if not directory.is_dir():
        raise FileNotFoundError(f"{directory} is not a bag directory")
    report = []
    for path in BagReader(directory).files:
        if not BagReader(path).complete:
            kept, damage = _rewrite(path)
            report.append(f"{path.name}: rewritten with its {kept} readable messages"
                          + (f" ({damage.reason} at byte offset {damage.offset})"
                             if damage else ""))
        else:
            report.append(f"{path.name}: whole, left as it is")
    reader = BagReader(directory)
    topics, files = {}, []
    for path in reader.files:
        record = FileRecord(path.name)
        for m in reader._file_messages(path, None, None):
            if not record.message_count:
                record.start_ns = record.end_ns = m.log_time
            record.start_ns = min(record.start_ns, m.log_time)
            record.end_ns = max(record.end_ns, m.log_time)
            record.message_count += 1
            t = reader.topics[m.topic]
            topic = topics.setdefault(m.topic, TopicRecord(t.name, t.type, t.qos, t.type_hash,
                                                           t.message_encoding))
            topic.message_count += 1
        files.append(record)
    for t in reader.topics.values():
        topics.setdefault(t.name, TopicRecord(t.name, t.type, t.qos, t.type_hash,
                                              t.message_encoding))
    metadata.write(directory, list(topics.values()), files)
    report.append(f"metadata.yaml: {sum(f.message_count for f in files)} messages on "
                  f"{len(topics)} topics in {len(files)} file(s)")
    return report


__all__ = ["RecoveryScan", "reindex"]
