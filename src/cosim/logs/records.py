"""The records of an MCAP file walked one by one, with each chunk's CRC checked.

A run that was killed leaves a file that ends inside a record (a *truncated tail*), with no
summary and no footer; a disk or copy fault can leave a chunk whose bytes no longer match its
CRC (a *damaged chunk*).  :func:`scan` walks the framing (opcode, length, body) itself, so it
knows the byte offset of each record, stops cleanly at a truncated tail and reports a damaged
chunk without losing the chunks after it.  The record bodies are parsed by mcap's own classes.
"""
from __future__ import annotations

import io
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.records import Attachment, Channel, Chunk, Message, Metadata, Opcode, Schema

MAGIC = b"\x89MCAP0\r\n"
_PARSE = {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel, Opcode.METADATA: Metadata,
          Opcode.ATTACHMENT: Attachment}


@dataclass
class ScanReport:
    """What :func:`scan` found besides the records: where the file ends and what was wrong."""

    size: int = 0  # bytes in the file
    whole_chunks: int = 0  # chunks read and verified
    damaged: list[int] = field(default_factory=list)  # byte offsets of chunks whose CRC did not match
    truncated_at: int | None = None  # offset of the record the file ends inside (None: ends cleanly)
    footer: bool = False  # the file ends with a footer and magic (it was closed)
    end: int = 8  # byte offset just after the last whole record

    def ending(self, name: str) -> str:
        """How the file ends, for a message: cut inside a record, or after one without a footer."""
        if self.truncated_at is not None:
            return f"{name} ends inside a record at byte {self.truncated_at} of {self.size}"
        if not self.footer:
            return f"{name} ends after byte {self.end} without a summary or footer"
        return f"{name} ends with its footer"


class DamagedChunk(Exception):
    """A chunk whose data does not match its CRC."""

    def __init__(self, offset: int):
        super().__init__(f"the chunk at byte {offset} is damaged ({DAMAGE})")
        self.offset = offset


MAX_CHUNK = 256 * 2**20  # [bytes] uncompressed; cosim writes 256 KiB chunks, mcap's default is 1 MiB
MAX_RATIO = 1000  # uncompressed / compressed of a chunk over 64 KiB (each message carries its own times)
DAMAGE = f"its data do not match its declared size and CRC, or it would inflate more than {MAX_RATIO}×"


def _decompress(chunk: Chunk) -> bytes:
    """A chunk's records, never more than it declares (a chunk claiming more than MAX_CHUNK, or
    inflating past its declared size, is treated as damaged by the caller)."""
    if chunk.uncompressed_size > MAX_CHUNK:
        raise ValueError("declares more than MAX_CHUNK")
    if chunk.uncompressed_size > 2**16 and chunk.uncompressed_size > MAX_RATIO * len(chunk.data):
        raise ValueError("inflates more than MAX_RATIO")  # a log bomb: cosim's own chunks stay far below
    if chunk.compression == "lz4":
        import lz4.frame

        return lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=chunk.uncompressed_size + 1)
    if chunk.compression == "zstd":
        import zstandard

        with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data)) as r:
            return r.read(chunk.uncompressed_size + 1)
    return chunk.data


def chunk_data(chunk: Chunk, offset: int) -> bytes:
    """The uncompressed records of a chunk, its CRC verified (raises :class:`DamagedChunk`)."""
    try:
        data = _decompress(chunk)
    except MemoryError:  # the machine's limit, not the file's damage
        raise
    except Exception:  # noqa: BLE001 - lz4/zstd raise their own types for corrupt frames
        raise DamagedChunk(offset) from None
    if len(data) != chunk.uncompressed_size or (chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc):
        raise DamagedChunk(offset)
    return data


def _inner(data: bytes, messages: bool = True):
    """Schema, channel and (with ``messages``) message records inside a chunk's uncompressed data."""
    pos, n = 0, len(data)
    while pos + 9 <= n:
        op, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        body = data[pos + 9:pos + 9 + length]
        pos += 9 + length
        if op == Opcode.MESSAGE and messages:
            yield Message.read(ReadDataStream(io.BytesIO(body)), length)
        elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
            yield _PARSE[op].read(ReadDataStream(io.BytesIO(body)))


def scan(path, report: ScanReport | None = None, messages: bool = True):
    """Yield the schema, channel, message, metadata and attachment records of an MCAP file in
    file order (messages unpacked from verified chunks); fill ``report`` as it goes.

    A damaged chunk is recorded in ``report.damaged`` and skipped; a file that ends inside a
    record sets ``report.truncated_at``.  With ``messages=False`` the messages are not parsed
    (names, metadata and attachments only)."""
    report = report if report is not None else ScanReport()
    path = Path(path)
    report.size = path.stat().st_size
    with open(path, "rb") as f:
        if f.read(8) != MAGIC:
            raise ValueError("not an MCAP file (no MCAP magic at the start)")
        pos = 8
        while True:
            head = f.read(9)
            if not head:
                return
            length = int.from_bytes(head[1:9], "little") if len(head) == 9 else 0
            if len(head) < 9 or pos + 9 + length > report.size:
                report.truncated_at = pos
                return
            op = head[0]
            if op == Opcode.FOOTER:
                report.footer = True
            if op == Opcode.CHUNK:
                chunk = Chunk.read(ReadDataStream(io.BytesIO(f.read(length))))
                try:
                    data = chunk_data(chunk, pos)
                except DamagedChunk:
                    report.damaged.append(pos)
                else:
                    report.whole_chunks += 1
                    yield from _inner(data, messages)
            elif op == Opcode.MESSAGE and messages:
                yield Message.read(ReadDataStream(io.BytesIO(f.read(length))), length)
            elif op in _PARSE:
                yield _PARSE[op].read(ReadDataStream(io.BytesIO(f.read(length))))
            else:
                f.seek(length, io.SEEK_CUR)
            pos += 9 + length
            report.end = pos
            if op == Opcode.FOOTER:
                return
