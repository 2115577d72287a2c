"""Read a ctgplan MCAP log back: metadata, attachments and the decoded JSON topics.

The JSON topics are decoded as written, and ``/log`` (protobuf) as dicts of
``t_s``, ``level`` and ``message``. A finished log is read through its summary; a truncated one (a killed run,
``run.mcap.part``, bytes cut off the end) is read record by record up to the
last complete chunk, and :attr:`RunData.truncated` says so. A file that is
not an MCAP log written by ctgplan raises :class:`LogError` naming it.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from foxglove_schemas_protobuf.Log_pb2 import Log
from google.protobuf.message import DecodeError
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Header, Message, Metadata
from mcap.stream_reader import StreamReader

from ...missions.errors import InputError
from . import limits
from . import topics as lt


class LogError(InputError):
    """Not a readable ctgplan log."""


@dataclass
class RunData:
    path: Path
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)
    topics: dict[str, list[Any]] = field(default_factory=dict)
    truncated: bool = False
    bytes_read: int = 0
    bytes_total: int = 0

    def messages(self, topic: str) -> list[Any]:
        return self.topics.get(topic, [])

    @property
    def anchor_ns(self) -> int:
        """The UTC instant (ns since 1970) of simulated t = 0; 0 for a log without one."""
        raw = self.metadata.get(lt.TIME_METADATA, {}).get("anchor_ns", "0")
        try:
            ns = int(raw) if isinstance(raw, str) and len(raw) <= 20 else 0
        except ValueError:
            return 0
        return ns if 0 <= ns < 2**63 else 0

    @property
    def outcome(self) -> dict[str, Any] | None:
        out = self.messages(lt.OUTCOME)
        return out[-1] if out else None


def read_log(path: Path) -> RunData:
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such log file")
    data = RunData(path, bytes_total=path.stat().st_size)
    with open(path, "rb") as raw:
        head = raw.read(8)
        if head[:5] != b"\x89MCAP":
            raise LogError(f"{path}: not an MCAP file")
        try:
            found = limits.scan(raw, data.bytes_total)
        except limits.LogLimitError as exc:
            raise LogError(f"{path}: not a log ctgplan reads: {exc}") from None
        f = io.BufferedReader(limits.Bounded(raw, found.end))
        f.seek(0)
        try:
            if not found.complete:
                raise EOFError("cut")
            _read_complete(f, data)
        except (McapError, EOFError, ValueError, KeyError, AssertionError, OSError, MemoryError,
                OverflowError):
            data.topics.clear()
            data.metadata.clear()
            data.attachments.clear()
            f.seek(0)
            _read_streaming(f, data)
            data.truncated = True
    profile = data.metadata.get(lt.METADATA_NAME)
    if profile is None:
        raise LogError(f"{path}: an MCAP file, but not a log written by ctgplan (no "
                       f"'{lt.METADATA_NAME}' metadata)")
    return data


def _read_complete(f, data: RunData) -> None:
    reader = make_reader(f)
    header = reader.get_header()
    if header.profile != lt.PROFILE:
        raise LogError(f"{data.path}: MCAP profile {header.profile!r}, not a ctgplan log")
    for m in reader.iter_metadata():
        data.metadata[m.name] = dict(m.metadata)
    for a in reader.iter_attachments():
        data.attachments[a.name] = bytes(a.data)
    for _schema, channel, message in reader.iter_messages():
        _keep(data, channel, message)
    data.bytes_read = data.bytes_total


def _read_streaming(f, data: RunData) -> None:
    channels: dict[int, Channel] = {}
    reader = StreamReader(f, skip_magic=False)
    try:
        for rec in reader.records:
            if isinstance(rec, Header) and rec.profile != lt.PROFILE:
                raise LogError(f"{data.path}: MCAP profile {rec.profile!r}, not a ctgplan log")
            if isinstance(rec, Channel):
                channels[rec.id] = rec
            elif isinstance(rec, Message) and rec.channel_id in channels:
                _keep(data, channels[rec.channel_id], rec)
            elif isinstance(rec, Metadata):
                data.metadata[rec.name] = dict(rec.metadata)
            elif isinstance(rec, Attachment):
                data.attachments[rec.name] = bytes(rec.data)
            data.bytes_read = f.tell()
    except LogError:
        raise
    except Exception:       # the cut: everything before it is kept
        pass


LOG_LEVELS = {1: "debug", 2: "info", 3: "warning", 4: "error", 5: "fatal"}


def _keep(data: RunData, channel: Channel, message: Message) -> None:
    if channel.topic == lt.LOG:           # the Log panel's lines, as dicts for the report
        try:
            line = Log.FromString(message.data)
        except DecodeError:
            return
        data.topics.setdefault(lt.LOG, []).append({
            "t_s": (line.timestamp.seconds * 1_000_000_000 + line.timestamp.nanos - data.anchor_ns) * 1e-9,
            "level": LOG_LEVELS.get(int(line.level), "unknown"), "message": line.message})
        return
    if channel.message_encoding != "json" or channel.topic in lt.SKIPPED_ON_READ:
        return
    try:
        value = lt.decode(message.data)
    except ValueError:
        return
    data.topics.setdefault(channel.topic, []).append(value)

