"""A flown run, read back from its log alone, in the arrays the report draws.

The mission, the parameters and the terrain come from the log's attachments;
nothing is re-simulated. A log cut short gives a view of what it holds.

A log is untrusted input: no path is taken from it. The attached terrain is
written into a private temporary folder under a name chosen here
(``terrain`` plus a known DEM suffix), the mission's ``terrain.file`` is
pointed at it and a ``vehicle:`` parameter file is replaced by the built-in
set (the log's resolved parameters replace both anyway), so the mission
parses with no reference to any file outside that folder.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
import yaml
from pydantic import TypeAdapter

from ...missions.convert import sensor_dict, sensor_overrides
from ...missions.errors import CtgplanError
from ...missions.loader import parse_mission
from ...missions.model import Mission
from ...missions.params import PARAMETER_SETS, Params
from ...missions.yamlsafe import load_yaml
from ...terrain.world import World
from ..log import topics as lt
from ..log.reader import RunData
from .clearance import lowest_waypoint_agl_ft
from .summary import summarize, track


@dataclass
class RunView:
    name: str
    data: RunData
    summary: dict[str, Any]
    t: np.ndarray              # (N,) truth sample times
    x: np.ndarray              # (N, 9)
    phase: np.ndarray          # (N,) str
    clear: dict[str, np.ndarray]
    steps: list[dict]
    step_wall_s: np.ndarray    # (S,) build + solve wall time of each step
    world: World | None
    world_error: str = ""

    @property
    def mission(self) -> Mission | None:
        return None if self.world is None else self.world.mission


def wind_fps(v: RunView) -> tuple[np.ndarray, np.ndarray]:
    """(sample times, the truth's wind (north, east) per sample), ft/s; empty without it."""
    states = v.data.messages(lt.STATE)
    if states and "wind_north_fps" in states[0]:
        return (np.concatenate([np.asarray(m["t_s"], float) for m in states]),
                np.concatenate([np.c_[m["wind_north_fps"], m["wind_east_fps"]] for m in states]))
    return np.zeros(0), np.zeros((0, 2))


def wind_push(v: RunView) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(sample times, the truth's push per sample, step times, the push the plan carried),
    ft/s^2 north and east: drag x wind from ``/ctgplan/state``, the estimate from
    ``/ctgplan/step`` (from t + 1 step, as the plan flies it; absent: none)."""
    drag = v.mission.params.simulation.drag_per_s if v.mission is not None else 0.0
    t, w = wind_fps(v)
    est = [(s["t_s"] + 1, s["disturbance_fps2"]) for s in v.steps if "disturbance_fps2" in s]
    ts = np.array([e[0] for e in est], float)
    d = np.array([e[1] for e in est], float).reshape(-1, 2)
    return t, drag * w, ts, d


DEM_SUFFIXES = (".tif", ".tiff", ".dt0", ".dt1", ".dt2")


def load_world(data: RunData) -> tuple[World | None, str]:
    """The mission's world from the log's attachments (None and why when it cannot be built)."""
    text = data.attachments.get(lt.MISSION_ATTACHMENT)
    if text is None:
        return None, "the log carries no mission file"
    try:
        raw = load_yaml(text.decode("utf-8"))[0]
        if not isinstance(raw, dict):
            return None, "the log's mission file is not a mapping"
        with tempfile.TemporaryDirectory(prefix="ctgplan-report-") as tmp:
            base = Path(tmp)
            why = _private_files(raw, data, base)
            if why:
                return None, why
            mission = parse_mission(yaml.safe_dump(raw, sort_keys=False), file=None, base_dir=base)
            params = data.attachments.get(lt.PARAMS_ATTACHMENT)
            if params is not None:
                mission = replace(mission, params=TypeAdapter(Params).validate_python(
                    json.loads(params)))
            sensor = data.attachments.get(lt.SENSOR_ATTACHMENT)
            if sensor is not None:          # the sensor as flown, checked as a mission's block
                flown = json.loads(sensor)
                if not isinstance(flown, dict):
                    return None, "the log's sensor is not a mapping"
                mission = replace(mission, sensor=sensor_overrides(None, flown))
            return World.from_mission(mission), ""
    except (CtgplanError, ValueError, OSError, yaml.YAMLError, UnicodeDecodeError) as exc:
        return None, f"the mission could not be rebuilt from the log: {exc}"


def _private_files(raw: dict, data: RunData, base: Path) -> str:
    """Point the mission's file references into ``base``, under names chosen here."""
    if isinstance(raw.get("vehicle"), str) and raw["vehicle"] not in PARAMETER_SETS:
        raw["vehicle"] = "renegade"          # the attached params.json replaces it
    files = raw.get("obstacle_files")
    for i, entry in enumerate(files if isinstance(files, list) else []):
        blob = data.attachments.get(lt.OBSTACLES_ATTACHMENT.format(index=i))
        if not isinstance(entry, dict):
            continue
        if blob is None:
            return f"obstacle file {i} ({entry.get('file')!r}) is not attached to the log"
        safe = base / f"obstacles-{i}.geojson"
        safe.write_bytes(blob)
        entry["file"] = safe.name
    terrain = raw.get("terrain")
    if not isinstance(terrain, dict) or not terrain.get("file"):
        return ""
    rel = terrain["file"]
    name = PurePosixPath(str(rel).replace("\\", "/")).name
    blob = data.attachments.get(lt.TERRAIN_ATTACHMENT_PREFIX + name)
    if blob is None:
        return f"terrain file {name!r} is not attached to the log"
    suffix = PurePosixPath(name).suffix.lower()
    safe = base / ("terrain" + (suffix if suffix in DEM_SUFFIXES else ".dem"))
    safe.write_bytes(blob)
    terrain["file"] = safe.name
    return ""


def run_view(data: RunData) -> RunView:
    topics = data.topics
    tr = track(topics)
    steps = topics.get(lt.STEP, [])
    timing = {m["t_s"]: m for m in topics.get(lt.TIMING, []) if m.get("source") == "step"}
    wall = np.array([float(timing[s["t_s"]]["build_s"] + timing[s["t_s"]]["solve_s"])
                     if s["t_s"] in timing else 0.0 for s in steps])
    meta = data.metadata.get(lt.METADATA_NAME, {})
    raw = data.attachments.get(lt.PARAMS_ATTACHMENT)
    try:
        params = json.loads(raw) if raw is not None else None
    except ValueError:
        params = None
    world, why = load_world(data)
    summary = summarize(topics, meta, truncated=data.truncated,
                        params=params if isinstance(params, dict) and "vehicle" in params else None,
                        lowest_waypoint_agl_ft=_lowest(world),
                        sensor=sensor_dict(world.mission.sensor) if world is not None else None)
    name = meta.get("mission", data.path.stem)
    return RunView(name, data, summary, tr.t, tr.x, tr.phase, tr.clear, steps, wall, world, why)


def _lowest(world: World | None) -> float | None:
    """The lowest waypoint height of a log's world (None: no world, or not computable)."""
    if world is None:
        return None
    try:
        return lowest_waypoint_agl_ft(world)
    except (CtgplanError, ValueError, TypeError, AttributeError):
        return None
