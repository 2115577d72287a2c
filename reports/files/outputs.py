"""Output folders and files: one writer at a time, files replaced whole, names made safe.

Every command that writes (``fly``, ``report``, ``ctg-map``, ``batch``) holds
an exclusive lock on its output folder for as long as it writes
(:func:`locked_folder`, ``fcntl.flock`` on ``OUT/.ctgplan.lock``: released by
the kernel when the process dies, so a killed run never leaves a stale lock),
writes every file under a temporary name in the same folder and renames it
into place (:func:`write_bytes`, :func:`staged`), so a reader sees the old file
or the new one, never half of one. A name derived from user input (a mission,
a waypoint) goes through :func:`slug`: ASCII letters, digits, ``.-_`` only,
never a path separator, never ``.``/``..``, unique in its folder.
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import shutil
import tempfile
import unicodedata
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ...missions.errors import OutputError, OutputLockedError

LOCK_NAME = ".ctgplan.lock"
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def slug(name: str, taken: set[str] | None = None, max_len: int = 60) -> str:
    """A file-name-safe, non-empty version of ``name``; with ``taken``, unique in it (and added).

    Uniqueness ignores case (case-insensitive file systems): ``W1`` and ``w1``
    become ``W1`` and ``w1-2``.
    """
    ascii_name = unicodedata.normalize("NFKD", str(name)).encode("ascii", "ignore").decode()
    base = _UNSAFE.sub("-", ascii_name).strip("-.")[:max_len].strip("-.") or "item"
    if taken is None:
        return base
    lower = {t.lower() for t in taken}
    out, k = base, 1
    while out.lower() in lower:
        k += 1
        out = f"{base}-{k}"
    taken.add(out)
    return out


def ensure_folder(folder: Path) -> Path:
    """Create ``folder`` (and its parents); an existing file or a refusal is an :class:`OutputError`."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{folder}: is a file, not a folder (choose another --out)")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{folder}: cannot create the output folder: {_why(exc)}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{folder}: the output folder is not writable")
    return folder


@contextmanager
def locked_folder(folder: Path, what: str) -> Iterator[Path]:
    """Hold the exclusive lock of ``folder`` (created if needed) while the block runs.

    A second writer gets :class:`OutputLockedError` at once (no waiting): two
    runs into one folder would otherwise interleave their files.
    """
    folder = ensure_folder(folder)
    lock = folder / LOCK_NAME
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise OutputError(f"{lock}: cannot create the lock file: {_why(exc)}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise OutputError(f"{lock}: cannot lock: {_why(exc)}") from None
            holder = _read_holder(fd)
            raise OutputLockedError(
                f"{folder}: another ctgplan process is writing here ({LOCK_NAME} is locked"
                f"{', by ' + holder if holder else ''}); wait for it or choose another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, f"pid {os.getpid()}: {what}\n".encode())
        yield folder
    finally:
        os.close(fd)          # closing the descriptor releases the lock


def _read_holder(fd: int) -> str:
    try:
        return os.pread(fd, 200, 0).decode("utf-8", "replace").strip()
    except OSError:
        return ""


def write_bytes(path: Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` whole: a temporary file in the same folder, then a rename."""
    path = Path(path)
    blob = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write: {_why(exc)}") from None
    return path


@contextmanager
def staged(folder: Path) -> Iterator[Path]:
    """A private temporary folder inside ``folder``; its files replace ``folder``'s on success.

    On an exception nothing of the new output is left behind and the previous
    files are untouched.
    """
    tmp = Path(tempfile.mkdtemp(dir=folder, prefix=".staging-"))
    try:
        yield tmp
        for f in sorted(tmp.iterdir()):
            os.replace(f, folder / f.name)
    except OSError as exc:
        raise OutputError(f"{folder}: cannot write the output: {_why(exc)}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)
