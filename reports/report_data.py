"""A flown run, read back from its log alone, in the arrays the report draws.

The mission, the parameters and the terrain come from the log's attachments
(the terrain file is written into a temporary folder at the path the mission
names, so the mission parses exactly as it did for ``fly``); nothing is
re-simulated. A log cut short gives a view of what it holds.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import TypeAdapter

from ..missions.errors import CtgplanError
from ..missions.loader import parse_mission
from ..missions.model import Mission
from ..missions.params import Params
from ..terrain.world import World
from . import log_topics as lt
from .log_reader import RunData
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


def load_world(data: RunData) -> tuple[World | None, str]:
    """The mission's world from the log's attachments (None and why when it cannot be built)."""
    text = data.attachments.get(lt.MISSION_ATTACHMENT)
    if text is None:
        return None, "the log carries no mission file"
    try:
        with tempfile.TemporaryDirectory() as tmp:
            base = Path(tmp)
            raw = yaml.safe_load(text.decode("utf-8")) or {}
            rel = (raw.get("terrain") or {}).get("file") if isinstance(raw, dict) else None
            if rel:
                blob = data.attachments.get(lt.TERRAIN_ATTACHMENT_PREFIX + Path(rel).name)
                if blob is None:
                    return None, f"terrain file {rel} is not attached to the log"
                (base / rel).parent.mkdir(parents=True, exist_ok=True)
                (base / rel).write_bytes(blob)
            mission = parse_mission(text.decode("utf-8"), file=base / "mission.yaml", base_dir=base)
            params = data.attachments.get(lt.PARAMS_ATTACHMENT)
            if params is not None:
                mission = replace(mission, params=TypeAdapter(Params).validate_python(
                    json.loads(params)))
            return World.from_mission(mission), ""
    except (CtgplanError, ValueError, OSError, yaml.YAMLError) as exc:
        return None, f"the mission could not be rebuilt from the log: {exc}"


def run_view(data: RunData) -> RunView:
    topics = data.topics
    tr = track(topics)
    steps = topics.get(lt.STEP, [])
    timing = {m["t_s"]: m for m in topics.get(lt.TIMING, []) if m.get("topic") == lt.STEP}
    wall = np.array([sum(float(v) for k, v in timing.get(s["t_s"], {}).items()
                         if k.startswith("solves.")) for s in steps])
    meta = data.metadata.get(lt.METADATA_NAME, {})
    raw = data.attachments.get(lt.PARAMS_ATTACHMENT)
    try:
        params = json.loads(raw) if raw is not None else None
    except ValueError:
        params = None
    summary = summarize(topics, meta, truncated=data.truncated,
                        params=params if isinstance(params, dict) and "vehicle" in params else None)
    world, why = load_world(data)
    name = meta.get("mission", data.path.stem)
    return RunView(name, data, summary, tr.t, tr.x, tr.phase, tr.clear, steps, wall, world, why)
