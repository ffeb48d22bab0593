"""The MCAP bag writer: a rosbag2 bag directory of chunked, compressed MCAP files.

Plain Python, no middleware: it takes serialised CDR bytes exactly as they arrived and
never decodes them. Layout is rosbag2's: `<dir>/<dir>_0.mcap` (`_1`, ... when split) and
`<dir>/metadata.yaml`. Files use the MCAP ROS 2 profile (schema `ros2msg`, encoding `cdr`,
channel metadata `offered_qos_profiles` and `topic_type_hash`), with message indexes and a
summary, so `ros2 bag`, Foxglove, `mcap` and `rosbags` open them.

Crash safety: bytes go straight to the kernel (no user-space buffer), so every chunk that
was finished before a SIGKILL is in the file. `flush()` finishes the chunk in progress,
`fdatasync`s the file and rewrites metadata.yaml atomically (temporary file, fsync,
rename, directory fsync); the recorder calls it periodically, which bounds what a crash
or a power cut can lose to one flush period.
"""

from __future__ import annotations

import errno
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from hand_bag import metadata, qos_profiles, schemas
from hand_bag.metadata import FileRecord, TopicRecord

COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
               "none": CompressionType.NONE}
LIBRARY = "hand_bag 0.1.0"


class BagWriteError(OSError):
    """The bag cannot be written (bad path, disk full, ...); says where and why."""

    def __str__(self) -> str:
        return str(self.strerror)


class _FileSink:
    """An MCAP output stream that hands every write to the kernel at once.

    mcap's Writer writes whole records (a finished chunk and its indexes at a time), so
    unbuffered writes cost nothing, and a killed process loses no finished chunk.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.offset = 0
        try:
            self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except OSError as exc:
            raise BagWriteError(exc.errno, f"cannot create bag file {path}: "
                                f"{exc.strerror}") from None

    def write(self, data: bytes | memoryview) -> int:
        view = memoryview(data)
        total = len(view)
        while view:
            try:
                n = os.write(self._fd, view)
            except OSError as exc:
                raise BagWriteError(exc.errno, _write_failure(self.path, self.offset, exc)) \
                    from None
            view = view[n:]
            self.offset += n
        return total

    def tell(self) -> int:
        return self.offset

    def flush(self) -> None:
        """Nothing is buffered here; the kernel has every byte written."""

    def sync(self) -> None:
        """Make what the kernel has durable: it survives a power cut."""
        try:
            os.fdatasync(self._fd)
        except OSError as exc:
            raise BagWriteError(exc.errno, _write_failure(self.path, self.offset, exc)) \
                from None

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


def _write_failure(path: Path, offset: int, exc: OSError) -> str:
    why = {errno.ENOSPC: "the disk is full", errno.EFBIG: "the file size limit was reached",
           errno.EDQUOT: "the disk quota is used up"}.get(exc.errno or 0, exc.strerror)
    return (f"writing bag file {path} failed at byte offset {offset}: {why}; "
            f"the chunks before that offset stay readable")


@dataclass
class _Topic:
    record: TopicRecord
    schema_encoding: str
    schema_text: str
    channel_id: int = 0  # in the current file
    sequence: int = 0


class BagWriter:
    """Write serialised messages into a rosbag2 MCAP bag directory."""

    def __init__(self, directory: str | os.PathLike, *, compression: str = "zstd",
                 chunk_size: int = 1 << 20, max_bag_size: int = 0,
                 max_bag_duration_s: float = 0.0) -> None:
        if compression not in COMPRESSION:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSION)}, "
                             f"got '{compression}'")
        if chunk_size <= 0 or max_bag_size < 0 or max_bag_duration_s < 0:
            raise ValueError("chunk_size must be > 0, max_bag_size and max_bag_duration >= 0")
        self.directory = Path(directory)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.max_bag_size = int(max_bag_size)
        self.max_bag_duration_ns = int(max_bag_duration_s * 1e9)
        self._topics: dict[str, _Topic] = {}
        self._files: list[FileRecord] = []
        self._writer: Writer | None = None
        self._sink: _FileSink | None = None
        self._failed: BagWriteError | None = None
        self.message_count = 0
        self.bytes_in = 0
        self._metadata_stale = False
        self._metadata_count = -1  # messages that metadata.yaml counts
        self._create_directory()
        self._open_file()
        self._write_metadata()

    # -- set-up ----------------------------------------------------------------------------
    def _create_directory(self) -> None:
        d = self.directory
        if d.exists() and (not d.is_dir() or any(d.iterdir())):
            raise BagWriteError(errno.EEXIST, f"bag output {d} already exists and is not an "
                                "empty directory; choose a new name")
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagWriteError(exc.errno, f"cannot create bag directory {d}: "
                                f"{exc.strerror}") from None
        if not os.access(d, os.W_OK):
            raise BagWriteError(errno.EACCES, f"bag directory {d} is not writable")

    def _open_file(self) -> None:
        name = f"{self.directory.name}_{len(self._files)}.mcap"
        self._sink = _FileSink(self.directory / name)
        metadata.sync_directory(self.directory)  # the new file's name survives a power cut
        self._files.append(FileRecord(name))
        self._writer = Writer(self._sink, chunk_size=self.chunk_size,
                              compression=COMPRESSION[self.compression])
        self._writer.start(profile="ros2", library=LIBRARY)
        for topic in self._topics.values():
            self._register(topic)

    def _register(self, topic: _Topic) -> None:
        rec = topic.record
        schema_id = self._writer.register_schema(rec.type, topic.schema_encoding,
                                                 topic.schema_text.encode())
        topic.channel_id = self._writer.register_channel(
            rec.name, "cdr", schema_id,
            {"offered_qos_profiles": qos_profiles.dump(rec.qos),
             "topic_type_hash": rec.type_hash})

    # -- the hot path ------------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, qos: list[dict[str, Any]] | None = None,
                  *, type_hash: str | None = None, message_definition: str | None = None,
                  schema_encoding: str = "ros2msg") -> None:
        """Declare a topic before writing its messages (its schema and channel). The schema
        and type hash default to those of the installed interface files; a type that no
        file describes gets an empty schema of encoding "unknown", as rosbag2 writes it."""
        self._check()
        if name in self._topics:
            return
        if message_definition is None:
            try:
                schema_encoding, message_definition = schemas.message_definition(type_name)
            except schemas.DefinitionNotFound:
                schema_encoding, message_definition = "unknown", ""
        if type_hash is None:
            type_hash = schemas.type_hash(type_name)
        topic = _Topic(TopicRecord(name, type_name, list(qos or []), type_hash),
                       schema_encoding, message_definition)
        self._topics[name] = topic
        self._guard(self._register, topic)
        self._metadata_stale = True  # written at the next flush, split or close

    def has_topic(self, name: str) -> bool:
        return name in self._topics

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialised message (bytes stored as they are)."""
        if self._failed is not None or self._writer is None:
            self._check()
        entry = self._topics[topic]
        file = self._files[-1]
        if file.message_count:
            if (self.max_bag_size or self.max_bag_duration_ns) \
                    and self._should_split(log_time_ns):
                self.split()
                file = self._files[-1]
                file.start_ns = file.end_ns = log_time_ns
            elif log_time_ns > file.end_ns:
                file.end_ns = log_time_ns
            elif log_time_ns < file.start_ns:
                file.start_ns = log_time_ns
        else:
            file.start_ns = file.end_ns = log_time_ns
        entry.sequence += 1
        try:
            self._writer.add_message(entry.channel_id, log_time_ns, data,
                                     log_time_ns if publish_time_ns is None
                                     else publish_time_ns, entry.sequence)
        except BagWriteError as exc:
            self._failed = exc
            raise
        file.message_count += 1
        entry.record.message_count += 1
        self.message_count += 1
        self.bytes_in += len(data)

    def _should_split(self, log_time_ns: int) -> bool:
        file = self._files[-1]
        if not file.message_count:
            return False
        if self.max_bag_size and self._sink.offset >= self.max_bag_size:
            return True
        return bool(self.max_bag_duration_ns
                    and log_time_ns - file.start_ns >= self.max_bag_duration_ns)

    # -- durability --------------------------------------------------------------------------
    def flush(self) -> None:
        """Finish the chunk in progress and sync the file to disk, then metadata.yaml:
        what was written so far survives a crash or a power cut."""
        self._check()
        self._guard(self._writer.flush)
        self._guard(self._sink.sync)
        if self._metadata_stale or self._metadata_count != self.message_count:
            self._write_metadata()

    def split(self) -> None:
        """Close the current file (with its summary) and continue in the next one."""
        self._check()
        self._guard(self._finish_file)
        self._guard(self._open_file)
        self._write_metadata()

    def _finish_file(self) -> None:
        self._writer.finish()
        self._sink.sync()
        self._sink.close()

    def close(self) -> None:
        """Finish the last file and write the final metadata.yaml."""
        if self._writer is None:
            return
        try:
            if self._failed is None:
                self._guard(self._finish_file)
        finally:
            self._writer = None
            if self._sink is not None:
                self._sink.close()
            self._write_metadata(quiet=self._failed is not None)

    def _check(self) -> None:
        if self._failed is not None:
            raise self._failed
        if self._writer is None:
            raise BagWriteError(errno.EBADF, f"bag {self.directory} is closed")

    def _guard(self, fn: Any, *args: Any) -> Any:
        """Run a write; the first failure is kept, so later calls report it again."""
        try:
            return fn(*args)
        except BagWriteError as exc:
            self._failed = exc
            raise

    def _write_metadata(self, quiet: bool = False) -> None:
        self._metadata_stale = False
        self._metadata_count = self.message_count
        try:
            metadata.write(self.directory, [t.record for t in self._topics.values()],
                           self._files)
        except OSError as exc:
            if not quiet:
                err = BagWriteError(exc.errno, f"cannot write {self.directory}/"
                                    f"{metadata.METADATA_FILE}: {exc.strerror}")
                self._failed = self._failed or err
                raise err from None

    # -- what was written ----------------------------------------------------------------
    @property
    def closed(self) -> bool:
        return self._writer is None

    @property
    def files(self) -> list[Path]:
        return [self.directory / f.path for f in self._files]

    @property
    def bytes_written(self) -> int:
        done = sum((self.directory / f.path).stat().st_size for f in self._files[:-1])
        return done + (self._sink.offset if self._sink else 0)

    def topic_counts(self) -> dict[str, int]:
        return {name: t.record.message_count for name, t in self._topics.items()}


def default_bag_name() -> str:
    """rosbag2's default output name: rosbag2_YYYY_MM_DD-HH_MM_SS."""
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
