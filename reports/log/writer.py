"""Write a run's records to one MCAP file, safely (DESIGN.md, Logs).

The log is written to ``run.mcap.part`` with zstd chunks and flushed at least
every ``flush_every_s`` of simulated time, so a killed run leaves every
flushed chunk readable; :meth:`RunLog.finish` writes the summary section and
renames the file to ``run.mcap``. The mission file, resolved parameters,
seed and versions go in as attachments and metadata, and the terrain file
(when small enough) as an attachment, so that a report needs the log alone.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import register_schema

from ...missions.convert import sensor_dict
from ...missions.model import Mission
from ...missions.params import params_to_dict
from ...planner.records import (
    EventRecord,
    IncursionRecord,
    MapRecord,
    Outcome,
    Record,
    Samples,
    StepRecord,
    TransitionRecord,
)
from ...terrain.world import World
from ..files.outputs import open_new
from . import foxglove as fg
from . import messages as lm
from . import scene as sc
from . import topics as lt
from .schemas import schema_of

MAX_TERRAIN_ATTACHMENT_BYTES = 32 * 1024 * 1024


class RunLog:
    """An MCAP log being written; use as a context manager or call :meth:`finish`."""

    def __init__(self, path: Path, world: World, meta: dict[str, Any], flush_every_s: float = 5.0):
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + ".part")
        self._file = open_new(self.part)
        self._w = Writer(self._file, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        self._w.start(profile=lt.PROFILE, library=f"ctgplan {meta.get('ctgplan', '')}")
        self._channels: dict[str, int] = {}
        self._proto: dict[str, int] = {}
        self.world = world
        self.flush_every_s = flush_every_s
        self._last_flush_s = 0.0
        self._seq = 0
        self._scene_ids: set[str] = set()           # the scene entities drawn so far
        self._seen: set[str] = set()                # buildings a sensor has seen
        self._prisms: dict[tuple, Any] = {}         # polygon buildings' scene triangles
        self._geojson: tuple[World, Any] | None = None    # the world's GeoJSON, while it lasts
        self._truth: tuple[Any, float | None] | None = None   # the last truth sample and its AGL
        self._waypoints: dict[str, tuple[float, float, float]] = {}   # of the current world
        self._track_end: Any = None                 # the last point of the track drawn so far
        self._track_steps = 0
        self.topics: dict[str, list[Any]] = {}      # what was written to the JSON topics
        start = world.mission.start_utc or datetime.now(UTC)
        # log times are real instants: simulated t = 0 is the mission's start_utc, or the run's
        # start (the payloads carry simulated time, so the deterministic topics do not change)
        self.anchor_ns = int(round(start.timestamp() * 1e6)) * 1000
        self._write_header(world.mission, meta)
        self.finished = False

    # -- set-up --------------------------------------------------------------------------------
    def _write_header(self, mission: Mission, meta: dict[str, Any]) -> None:
        self._w.add_metadata(lt.METADATA_NAME, {k: str(v) for k, v in meta.items()})
        # when and where it ran: metadata of its own, never on the deterministic topics
        self._w.add_metadata(lt.RUN_METADATA, {
            "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "host": platform.node()})
        self._w.add_metadata(lt.TIME_METADATA, {
            "anchor_ns": str(self.anchor_ns),
            "anchor_utc": datetime.fromtimestamp(self.anchor_ns / 1e9, UTC).isoformat(),
            "from": "mission start_utc" if mission.start_utc is not None else "run start"})
        if mission.file is not None and Path(mission.file).is_file():
            self._attach(lt.MISSION_ATTACHMENT, Path(mission.file).read_bytes(), "application/yaml")
        self._attach(lt.PARAMS_ATTACHMENT, json.dumps(params_to_dict(mission.params), indent=1,
                                                       default=str).encode(), "application/json")
        if mission.sensor is not None:
            self._attach(lt.SENSOR_ATTACHMENT, json.dumps(sensor_dict(mission.sensor)).encode(),
                         "application/json")
        for i, path in enumerate(mission.obstacle_files):
            if path.is_file() and path.stat().st_size <= MAX_TERRAIN_ATTACHMENT_BYTES:
                self._attach(lt.OBSTACLES_ATTACHMENT.format(index=i), path.read_bytes(),
                             "application/geo+json")
        src = mission.terrain.path
        if src is not None and Path(src).is_file():
            data = Path(src).read_bytes()
            self._w.add_metadata("terrain", {"file": Path(src).name,
                                             "sha256": hashlib.sha256(data).hexdigest(),
                                             "bytes": str(len(data))})
            if len(data) <= MAX_TERRAIN_ATTACHMENT_BYTES:
                self._attach(lt.TERRAIN_ATTACHMENT_PREFIX + Path(src).name, data,
                             "application/octet-stream")
        self.scene(0.0)
        self.proto(lt.TERRAIN, 0.0, sc.terrain_update(self.world))

    def _attach(self, name: str, data: bytes, media_type: str) -> None:
        self._w.add_attachment(0, 0, name, media_type, data)

    def _json_channel(self, topic: str) -> int:
        if topic not in self._channels:
            sid = self._w.register_schema(topic.rsplit("/", 1)[-1], SchemaEncoding.JSONSchema,
                                          json.dumps(schema_of(topic)).encode())
            self._channels[topic] = self._w.register_channel(topic, MessageEncoding.JSON, sid)
        return self._channels[topic]

    def _proto_channel(self, topic: str, message: Any) -> int:
        if topic not in self._proto:
            sid = register_schema(self._w, type(message))
            self._proto[topic] = self._w.register_channel(topic, MessageEncoding.Protobuf, sid)
        return self._proto[topic]

    # -- messages ------------------------------------------------------------------------------
    def _put(self, channel: int, t_s: float, data: bytes) -> None:
        self._seq += 1
        at = self.anchor_ns + lt.ns(t_s)
        self._w.add_message(channel, at, data, at, self._seq)

    def json(self, topic: str, t_s: float, data: Any) -> None:
        self._put(self._json_channel(topic), t_s, lt.encode(data))
        self.topics.setdefault(topic, []).append(data)

    def proto(self, topic: str, t_s: float, message: Any) -> None:
        """A Foxglove message built in simulated time: its stamps are moved to the log's."""
        channel = self._proto_channel(topic, message)
        self._put(channel, t_s, fg.shift_stamps(message, self.anchor_ns).SerializeToString())

    def note(self, t_s: float, level: str, message: str) -> None:
        """A line on the log's /log topic (Foxglove's Log panel)."""
        self.proto(lt.LOG, t_s, fg.log_line(t_s, level, message))

    def _unseen(self) -> frozenset[str]:
        """The buildings the sensor has not seen yet (none without a sensor)."""
        s = self.world.mission.sensor
        if s is None:
            return frozenset()
        return frozenset(b.name for b in self.world.mission.buildings) - set(s.known) - self._seen

    def scene(self, t_s: float) -> None:
        m, env = self.world.mission, self.world.env
        ground = {"buildings": [float(g) for g in env.tops_ft[:len(m.buildings)]
                                - [b.height_ft for b in m.buildings]],
                  "zones": [float(self.world.terrain.height_ft(z.north_ft, z.east_ft, strict=False))
                            for z in m.no_fly_zones],
                  "waypoints": [self._wp(w) for w in m.waypoints]}
        update = fg.scene(m, ground, t_s, self._unseen(), self._prisms)
        ids = {e.id for e in update.entities}
        for gone in sorted(self._scene_ids - ids):     # a removed obstacle or waypoint: delete it
            update.deletions.append(fg.deletion(t_s, gone))
        self._scene_ids = ids
        self.proto(lt.SCENE, t_s, update)
        if self._geojson is None or self._geojson[0] is not self.world:
            self._geojson = (self.world, sc.geojson(self.world))
        self.proto(lt.GEOJSON, t_s, self._geojson[1])

    def _wp(self, w) -> tuple[float, float, float]:
        try:
            p = self.world.position_ft(w)
            return float(p[0]), float(p[1]), float(p[2])
        except Exception:       # a waypoint off the terrain is reported elsewhere; draw it at 0
            return (w.north_ft, w.east_ft, w.alt_ft)

    def write(self, r: Record, world: World | None = None) -> None:
        """One record from the closed loop (``world``: the current one, after events)."""
        if world is not None and world is not self.world:
            self.world, self._waypoints = world, {}
        t = _time_of(r)
        if isinstance(r, Samples):
            self.json(lt.STATE, t, lm.state_message(r))
            lat, lon = self.world.mission.frame.to_geodetic(r.states[:, 0], r.states[:, 1])
            for m in lm.truth_messages(r, np.atleast_1d(lat), np.atleast_1d(lon)):
                self._put(self._json_channel(lt.TRUTH), m["t_s"], lt.encode(m))
            agl = r.terrain_ft[-1] if len(r.terrain_ft) else None
            self._truth = (r.states[-1], None if agl is None else float(agl))
            pts = r.states[:, :3] if self._track_end is None else np.vstack([self._track_end, r.states[:, :3]])
            self.proto(lt.TRACK, t, sc.track_update(t, self._track_steps, pts))
            self._track_end, self._track_steps = r.states[-1, :3], self._track_steps + 1
            for fix in fg.location_fixes(self.world.mission, r.t_s, r.states):
                self.proto(lt.FIX, fix.timestamp.seconds + fix.timestamp.nanos * 1e-9, fix)
            for tf, ts in zip(fg.transforms(r.t_s, r.states), r.t_s):
                self.proto(lt.TF, float(ts), tf)
            self._maybe_flush(float(r.t_s[-1]))
            return
        if isinstance(r, StepRecord):
            truth, agl = self._truth if self._truth is not None else (None, None)
            self.json(lt.STEP, t, lm.step_message(r, truth, agl, self._waypoint_ft(r.waypoint)))
            timing: dict[str, Any] | None = lm.step_timing(r)
        else:
            topic, data, timing = lm.record_message(r)
            self.json(topic, t, data)
        if timing is not None:
            self.json(lt.TIMING, t, timing)
        self._foxglove_extras(r, t)

    def _waypoint_ft(self, name: str | None) -> tuple[float, float, float] | None:
        if name is None:
            return None
        if name not in self._waypoints:
            w = next((w for w in self.world.mission.waypoints if w.name == name), None)
            if w is None:
                return None
            self._waypoints[name] = self._wp(w)
        return self._waypoints[name]

    def _foxglove_extras(self, r: Record, t: float) -> None:
        if isinstance(r, StepRecord):
            if r.plan_states is not None:
                self.proto(lt.PLAN, t, fg.plan_poses(t, r.plan_states))
            if r.fallback:
                self.proto(lt.LOG, t, fg.log_line(t, "warning", f"fallback ({r.fallback}): {r.message}"))
        elif isinstance(r, MapRecord) and r.note.ctg is not None:
            self.proto(lt.CTG, t, sc.ctg_grid(t, r.note.ctg))
        elif isinstance(r, EventRecord):
            self._seen |= set(r.seen)
            self.proto(lt.LOG, t, fg.log_line(t, "info", f"event: {r.description}"))
            self.scene(t)
        elif isinstance(r, TransitionRecord):
            tr = r.transition
            self.proto(lt.LOG, t, fg.log_line(t, "info", f"{tr.kind} {tr.name} {tr.detail}".strip()))
        elif isinstance(r, IncursionRecord):
            i = r.incursion
            self.proto(lt.LOG, t, fg.log_line(t, "error", f"incursion: {i.kind} {i.obstacle} "
                                                            f"({i.clearance_ft:.1f} ft)"))
        elif isinstance(r, Outcome):
            self.proto(lt.LOG, t, fg.log_line(t, "info" if r.status == "completed" else "error",
                                              f"outcome: {r.status} {r.reason}".strip()))

    def _maybe_flush(self, t_s: float) -> None:
        if t_s - self._last_flush_s >= self.flush_every_s:
            self._w.flush()
            os.fsync(self._file.fileno())
            self._last_flush_s = t_s

    def finish(self) -> Path:
        """Write the summary section, close, rename ``.part`` to the final name."""
        if not self.finished:
            self._w.finish()
            self._file.close()
            os.replace(self.part, self.path)
            self.finished = True
        return self.path


def _time_of(r: Record) -> float:
    if isinstance(r, Samples):
        return float(r.t_s[0])
    if isinstance(r, IncursionRecord):
        return r.incursion.at_s
    if isinstance(r, MapRecord):
        return r.t_s
    return float(r.t_s)
