"""Reading a file a user hands us: a regular file only, at most a given size.

A FIFO, a device (``/dev/zero``, a terminal) or a folder is refused before a
byte is read, also through a symlink (its target is what counts): opened
non-blocking, so a FIFO with no writer never blocks, and checked with
``fstat`` on the descriptor read, so nothing is swapped in between. The read
stops one byte past the cap, whatever the file claims its size is.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import InputError


def printable(text: str, limit: int = 120) -> str:
    """A name from a file as it may be printed or written: control and other
    non-printing characters (newlines, terminal escapes) as ``?``, at most ``limit``
    characters."""
    clean = "".join(c if c.isprintable() else "?" for c in str(text)[:limit + 1])
    return clean if len(clean) <= limit else clean[:limit] + "..."


def read_capped(path: Path | str, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path`` (InputError naming the file: missing,
    not a regular file, unreadable, or over ``max_bytes``)."""
    path = Path(path)
    if "\0" in str(path):
        raise InputError(f"{str(path)!r}: a file name cannot hold a NUL byte")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{path}: the {what} is not a regular file")
        if st.st_size > max_bytes:
            raise InputError(f"{path}: {st.st_size:,} bytes; a {what} is at most {max_bytes:,}")
        chunks, left = [], max_bytes + 1
        while left > 0:
            b = os.read(fd, min(left, 1 << 20))
            if not b:
                break
            chunks.append(b)
            left -= len(b)
        data = b"".join(chunks)
    except OSError as exc:
        raise InputError(f"{path}: cannot read the {what}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise InputError(f"{path}: more than {max_bytes:,} bytes; a {what} is at most {max_bytes:,}")
    return data


def read_text_capped(path: Path | str, max_bytes: int, what: str = "file") -> str:
    """:func:`read_capped` decoded as UTF-8 (a byte-order mark dropped)."""
    data = read_capped(path, max_bytes, what)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: the {what} is not UTF-8 text (byte {exc.start}: "
                         f"{data[exc.start:exc.start + 1]!r})") from None
