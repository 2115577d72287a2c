"""Output folders and files: one writer at a time, files replaced whole, names made safe.

Every command that writes holds an exclusive lock on its output folder for
as long as it writes (:func:`locked_folder`, ``fcntl.flock`` on the folder
itself: no lock file, released by the kernel when the process dies, so a
killed run never leaves a stale lock). A single-file output (``export``,
``import-plan``, ``sysid fit``, ``layout``) is checked and renamed into place
under that lock (:func:`locked_file`) and must be missing or a regular file.
Every file is written as a new file of ours (created exclusively, never
through a symlink, mode 0666 less the umask) in the same folder and renamed
into place (:func:`write_bytes`, :func:`staged`), so a reader sees the old
file or the new one, never half of one. A name derived from user input (a
mission, a waypoint) goes through :func:`slug`: ASCII letters, digits,
``.-_`` only, never a path separator, never ``.``/``..``, unique in its folder.
"""

from __future__ import annotations

import errno
import fcntl
import os
import re
import secrets
import shutil
import stat
import tempfile
import unicodedata
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from ...missions.errors import OutputError, OutputLockedError

NAME_MAX = 255
_NEW_FILE = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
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


def ensure_folder(folder: Path, option: str = "--out") -> Path:
    """Create ``folder`` (and its parents); an existing file or a refusal is an
    :class:`OutputError` (naming ``option``, the command-line option that gave it)."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{folder}: is a file, not a folder (choose another {option})")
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

    The lock is ``flock`` on the folder itself, opened as a directory: no lock
    file is created, so none is left behind and none can be planted (a symlink
    named like a lock file would otherwise be opened and truncated). A second
    writer gets :class:`OutputLockedError` at once (no waiting): two runs into
    one folder would otherwise interleave their files. ``what`` names the
    holder in the error a waiting writer would see, were it to wait.
    """
    folder = ensure_folder(folder)
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError as exc:
        raise OutputError(f"{folder}: cannot open the output folder: {_why(exc)}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise OutputError(f"{folder}: cannot lock the output folder: {_why(exc)}") from None
            raise OutputLockedError(
                f"{folder}: another ctgplan process is writing here (the folder is locked); "
                "wait for it or choose another --out") from None
        yield folder
    finally:
        os.close(fd)          # closing the descriptor releases the lock


def check_output_file(out: Path, overwrite: bool) -> None:
    """``out`` is a path a single-file output may take: missing, or (with ``overwrite``) a regular file.

    A symbolic link, a folder, a FIFO or a device is refused whatever
    ``overwrite`` says: replacing it would break what the user has there.
    Call it with the folder locked (:func:`locked_file`) so the answer holds
    until the file is written.
    """
    st = _lstat(out)
    if st is None:
        return
    if stat.S_ISLNK(st.st_mode):
        raise OutputError(f"{out}: is a symbolic link; name the file itself or another --out")
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(f"{out}: is not a regular file ({_kind(st.st_mode)}); choose another --out")
    if not overwrite:
        raise OutputError(f"{out}: already exists; use --overwrite to replace it")


@contextmanager
def locked_file(out: Path, overwrite: bool, what: str) -> Iterator[Path]:
    """Lock ``out``'s folder, check ``out`` may be written, and hold the lock while the block runs.

    The check and the final rename happen under one lock, so two commands
    writing the same file cannot both pass the check.
    """
    out = Path(out)
    if out.name in ("", ".", "..") or str(out) == "-":
        raise OutputError(f"{out}: not a file name; choose another --out")
    folder = out.parent if str(out.parent) else Path(".")
    if len(os.fsencode(out.name)) > NAME_MAX:
        raise OutputError(f"{out}: the file name is longer than {NAME_MAX} bytes")
    with locked_folder(folder, what):
        check_output_file(out, overwrite)
        yield out


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a device"),
                       (stat.S_ISBLK, "a device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a file"


def new_file(folder: Path) -> tuple[int, Path]:
    """A new, empty file of ours in ``folder``: a random short hidden name, created exclusively.

    ``O_EXCL | O_NOFOLLOW`` means nothing already there (a planted symlink,
    a FIFO) is ever opened; mode 0666 less the umask, as any tool's output.
    """
    for _ in range(100):
        path = Path(folder) / f".ctgplan-{secrets.token_hex(8)}.part"
        try:
            return os.open(path, _NEW_FILE, 0o666), path
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputError(f"{folder}: cannot create a file: {_why(exc)}") from None
    raise OutputError(f"{folder}: cannot create a file: every temporary name is taken")


def open_new(path: Path):
    """``path`` opened for writing as a new file of ours (binary); whatever was there is removed first.

    Removing a symlink removes the link, never what it points to; a folder,
    FIFO or device at ``path`` is an :class:`OutputError`.
    """
    path = Path(path)
    try:
        st = os.lstat(path)
        if not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
            raise OutputError(f"{path}: is not a regular file ({_kind(st.st_mode)})")
        path.unlink()
    except FileNotFoundError:
        pass
    except OSError as exc:
        raise OutputError(f"{path}: cannot replace: {_why(exc)}") from None
    try:
        return os.fdopen(os.open(path, _NEW_FILE, 0o666), "wb")
    except OSError as exc:
        raise OutputError(f"{path}: cannot create: {_why(exc)}") from None


def write_bytes(path: Path, data: bytes | str) -> Path:
    """Write ``data`` to ``path`` whole: a new file of ours in the same folder, then a rename.

    The rename replaces a regular file or a symlink at ``path`` (the link,
    not its target); a folder, FIFO or device there is an :class:`OutputError`.
    """
    path = Path(path)
    blob = data.encode("utf-8") if isinstance(data, str) else data
    _replaceable(path)
    fd, tmp = new_file(path.parent if str(path.parent) else Path("."))
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write: {_why(exc)}") from None
    return path


def _lstat(path: Path) -> os.stat_result | None:
    """The entry at ``path`` itself (a link not followed); None when there is none."""
    try:
        return os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise OutputError(f"{path}: cannot check the output: {_why(exc)}") from None


def _replaceable(path: Path) -> None:
    st = _lstat(path)
    if st is None:
        return
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
        raise OutputError(f"{path}: is not a regular file ({_kind(st.st_mode)}); not replaced")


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
