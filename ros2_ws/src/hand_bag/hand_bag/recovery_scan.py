"""Reading an MCAP file that a crash left without its index, record by record.

A recorder killed mid-run (SIGKILL, a power cut) leaves its last file without a summary
or indexes. `RecoveryScan` reads such a file in file order with each record's byte offset
known, so it gives every message before the end or the damage, then a `BagCorruptError`
naming the file and the offset. Both the reader (files without an index) and `hand bag
reindex` (rewriting them) build on it, so it sits below both.
"""

from __future__ import annotations

import io
import struct
from pathlib import Path
from typing import Any, BinaryIO, Iterator

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk

MAGIC = b"\x89MCAP0\r\n"


class BagCorruptError(ValueError):
    """A bag file ends early or holds a damaged record."""

    def __init__(self, path: Path, offset: int, reason: str) -> None:
        self.path = Path(path)
        self.offset = offset
        self.reason = reason
        super().__init__(f"{path}: {reason} at byte offset {offset}; the messages before "
                         "it were read")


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
