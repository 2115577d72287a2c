"""``import-plan``: a QGroundControl plan (or QGC WPL 110 file) -> a mission file to edit and fly.

Reads the plan (untrusted: at most :data:`MAX_PLAN_BYTES`, plain JSON or
text), converts it (``missions/qgc.py``), checks that the result loads as a
mission (so what is written always parses), and writes it whole under a
temporary name with the output folder locked. Paths to the terrain and the
obstacle files are written relative to the new mission's folder.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import yaml

from ...missions.errors import InputError, MissionError
from ...missions.inputs import read_text_capped
from ...missions.loader import parse_mission
from ...missions.qgc import ImportOptions, read_plan, to_mission
from ..files.outputs import check_output_file, ensure_folder, locked_file, slug, write_bytes

MAX_PLAN_BYTES = 16_000_000


@dataclass(frozen=True)
class Imported:
    path: Path
    waypoints: int
    no_fly_zones: int
    operating_area: int
    warnings: list[str]


def import_plan(plan_file: Path, out: Path, environment: str = "urban",
                terrain: Path | None = None, obstacles: tuple[Path, ...] = (),
                overwrite: bool = False, default_height_ft: float | None = None,
                storey_height_ft: float | None = None) -> Imported:
    plan_file, out = Path(plan_file), Path(out)
    check_output_file(out, overwrite)               # refused before the plan is read
    text = _read(plan_file)
    folder = ensure_folder(out.parent if str(out.parent) else Path("."))
    for f in (terrain, *obstacles):
        if f is not None and not Path(f).is_file():
            raise InputError(f"{f}: file not found")
    opts = ImportOptions(environment=environment,
                         terrain_file=_relative(terrain, folder) if terrain else None,
                         obstacle_files=tuple(_relative(f, folder) for f in obstacles),
                         name=slug(plan_file.stem), default_height_ft=default_height_ft,
                         storey_height_ft=storey_height_ft)
    doc, warnings = to_mission(read_plan(text, plan_file.name), opts)
    body = _yaml(doc, plan_file, warnings)
    try:
        parse_mission(body, file=out, base_dir=folder)      # what we write must load
    except MissionError as exc:         # the plan's fault: named by the plan, not the YAML
        first = exc.problems[0] if exc.problems else None
        what = f"{first.where}: {first.message}" if first is not None and first.where else \
            (first.message if first is not None else str(exc))
        more = f" (and {len(exc.problems) - 1} more)" if len(exc.problems) > 1 else ""
        raise InputError(f"{plan_file}: the plan gives a mission that does not load: "
                         f"{what}{more}") from None
    with locked_file(out, overwrite, "import-plan"):   # checked again, held until the rename
        write_bytes(out, body)
    return Imported(out, len(doc["waypoints"]), len(doc.get("no_fly_zones", [])),
                    len(doc.get("operating_area", [])), warnings)


def _read(path: Path) -> str:
    return read_text_capped(path, MAX_PLAN_BYTES, "plan file")


def _relative(path: Path, folder: Path) -> str:
    return os.path.relpath(Path(path).resolve(), Path(folder).resolve())


def _yaml(doc: dict, plan_file: Path, warnings: list[str]) -> str:
    head = [f"# Imported from {slug(plan_file.name)} by ctgplan import-plan.",
            "# Edit freely: waypoint types, buildings, the planner: section. Not imported:"]
    head += [f"#   {w}" for w in warnings] or ["#   (nothing: every item was mapped)"]
    order = ["name", "description", "origin", "terrain", "vehicle", "start", "takeoff",
             "operating_area", "no_fly_zones", "obstacle_files", "waypoints", "landing", "planner"]
    ordered = {k: doc[k] for k in order if k in doc}
    return "\n".join(head) + "\n" + yaml.safe_dump(ordered, sort_keys=False, default_flow_style=None,
                                                    width=100)
