"""What a log may claim before any of it is decompressed or read into memory.

An MCAP file is records framed as (opcode u8, length u64, content). A crafted
file can claim a record of 2^62 bytes (an attachment read whole), or hold a
61 KB zstd chunk that expands to gigabytes. :func:`scan` walks the top-level
records by their framing alone, seeking past each, and checks every chunk's
declared uncompressed size and their total, the attachments' lengths and the
number of records, before a reader is let at the file; :class:`Bounded`
then holds the readers to the bytes the scan found well framed (a cut file's
tail is not read, whatever its lengths say).
"""

from __future__ import annotations

import io
import struct
from dataclasses import dataclass

MAX_CHUNK_BYTES = 256 * 1024 * 1024        # one chunk decompressed (ctgplan writes 1 MB ones)
MAX_TOTAL_BYTES = 4 * 1024 * 1024 * 1024   # every chunk decompressed
MAX_ATTACHMENT_BYTES = 256 * 1024 * 1024
MAX_RECORDS = 20_000_000
MAGIC = b"\x89MCAP0\r\n"
OP_CHUNK, OP_ATTACHMENT, OP_FOOTER = 0x06, 0x09, 0x02


class LogLimitError(ValueError):
    """The file claims more than a log may."""


@dataclass(frozen=True)
class Scan:
    end: int             # the offset up to which records are well framed
    complete: bool       # a footer and the closing magic found


def scan(f: io.BufferedIOBase, size: int) -> Scan:
    """Walk the records of the MCAP file ``f`` (``size`` bytes) by their framing."""
    f.seek(len(MAGIC))
    pos, total, count = len(MAGIC), 0, 0
    while pos + 9 <= size:
        head = f.read(9)
        if len(head) < 9:
            break
        op, length = head[0], struct.unpack("<Q", head[1:])[0]
        if length > size - pos - 9:                  # cut (or lying): stop before it
            return Scan(pos, False)
        count += 1
        if count > MAX_RECORDS:
            raise LogLimitError(f"more than {MAX_RECORDS:,} records")
        if op == OP_CHUNK:
            total += _chunk_size(f, length)
            if total > MAX_TOTAL_BYTES:
                raise LogLimitError(f"its chunks decompress to more than {MAX_TOTAL_BYTES:,} bytes")
        elif op == OP_ATTACHMENT and length > MAX_ATTACHMENT_BYTES:
            raise LogLimitError(f"an attachment of {length:,} bytes, more than {MAX_ATTACHMENT_BYTES:,}")
        pos += 9 + length
        f.seek(pos)
        if op == OP_FOOTER:
            tail = f.read(len(MAGIC))
            return Scan(pos + len(tail), tail == MAGIC)
    return Scan(min(pos, size), False)


def _chunk_size(f: io.BufferedIOBase, length: int) -> int:
    """A chunk's uncompressed size: as declared (start and end time u64, size u64, crc u32,
    compression, records), and for zstd as its data really expands, decompressed as a
    stream up to the declared size (a zstd frame may claim any size of its own)."""
    if length < 36:
        raise LogLimitError("a chunk record too short to be one")
    head = f.read(28)
    size = struct.unpack("<Q", head[16:24])[0]
    if size > MAX_CHUNK_BYTES:
        raise LogLimitError(f"a chunk that decompresses to {size:,} bytes, more than {MAX_CHUNK_BYTES:,}")
    name_len = struct.unpack("<I", f.read(4))[0]
    if name_len > 64 or 36 + name_len > length:
        raise LogLimitError("a chunk whose compression name is not one")
    compression = f.read(name_len)
    data_len = struct.unpack("<Q", f.read(8))[0]
    if data_len > length:
        raise LogLimitError("a chunk whose records overrun it")
    if compression == b"zstd":
        _expands_within(f, data_len, size)
    return size


def _expands_within(f: io.BufferedIOBase, data_len: int, size: int) -> None:
    import zstandard

    reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(f.read(data_len)),
                                                        read_across_frames=True)
    got = 0
    try:
        while got <= size:
            piece = reader.read(min(1 << 20, size + 1 - got))
            if not piece:
                return
            got += len(piece)
    except zstandard.ZstdError:
        return          # not zstd after all: the reader says so, as for any broken chunk
    raise LogLimitError(f"a chunk that expands past the {size:,} bytes it declares")


class Bounded(io.RawIOBase):
    """A read-only view of ``f`` that ends at ``end``."""

    def __init__(self, f: io.BufferedIOBase, end: int):
        super().__init__()
        self._f, self._end = f, end

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def tell(self) -> int:
        return self._f.tell()

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        if whence == io.SEEK_END:
            offset, whence = self._end + offset, io.SEEK_SET
        return self._f.seek(offset, whence)

    def readinto(self, b) -> int:
        left = max(self._end - self._f.tell(), 0)
        view = memoryview(b)[:left]
        data = self._f.read(len(view))
        view[:len(data)] = data
        return len(data)
