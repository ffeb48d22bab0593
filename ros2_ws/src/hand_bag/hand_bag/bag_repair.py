"""Recovery: reading what a crash left, and `hand bag reindex` (like `ros2 bag reindex`).

A recorder killed mid-run (SIGKILL, a power cut) leaves its last file without a summary
or indexes, and a metadata.yaml from its last flush. `recovery_scan.RecoveryScan` reads
such a file record by record up to its end or its damage.

`reindex` rewrites each file without a summary with everything readable in it (the
damaged tail is dropped: it was unreadable anyway) plus indexes and summary, and rebuilds
metadata.yaml from the files. Files that are whole are left as they are.
"""

from __future__ import annotations

import os
from pathlib import Path

from mcap.writer import CompressionType, Writer

from hand_bag import metadata
from hand_bag.bag_reader import BagReader
from hand_bag.bag_writer import LIBRARY
from hand_bag.metadata import FileRecord, TopicRecord
from hand_bag.recovery_scan import BagCorruptError, RecoveryScan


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


__all__ = ["reindex"]
