"""Read a mission file into a :class:`Mission`, reporting every problem at once.

Steps: safe YAML load (a syntax error is reported with its line) -> schema
check (pydantic, all errors collected) -> whole-file checks (duplicate names,
event references, files on disk, origin) -> conversion to the local frame.
Each problem names the file, the line, the item (``waypoints[2] (E1)``) and
the field, with the value found and what was expected.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from . import convert
from .errors import InputError, MissionError, Problem
from .inputs import printable, read_text_capped
from .schema import RawMission, all_field_names, expected
from .yamlpos import LineIndex
from .yamlsafe import MAX_BYTES, load_yaml

_NAMED_LISTS = ("waypoints", "buildings", "no_fly_zones", "events")


def load_mission(path: str | Path):
    """Parse ``path`` into a resolved, frozen :class:`~ctgplan.missions.model.Mission`.

    Raises :class:`MissionError` listing every problem of the file.
    """
    path = Path(path)
    if not path.exists() and "\0" not in str(path):
        raise MissionError(path, [Problem("", "mission file not found")])
    try:
        text = read_text_capped(path, MAX_BYTES, "mission file")
    except InputError as exc:
        raise MissionError(path, [Problem("", str(exc).removeprefix(f"{path}: "))]) from None
    return parse_mission(text, file=path, base_dir=path.parent)


def parse_mission(text: str, *, file: Path | None = None, base_dir: Path | None = None):
    """Parse mission YAML ``text``; relative paths resolve against ``base_dir``."""
    data, lines = _load_yaml(text, file)
    if not isinstance(data, Mapping):
        raise MissionError(file, [Problem("", f"expected a mapping at the top of the file, got "
                                              f"{type(data).__name__}", 1)])
    problems = _duplicate_names(data, lines)
    raw: RawMission | None = None
    try:
        raw = RawMission.model_validate(data)
    except ValidationError as exc:
        problems += [_schema_problem(err, data, lines) for err in exc.errors()]
    if raw is None and isinstance(data.get("planner"), Mapping):
        problems += convert.check_planner(data["planner"], lambda loc: _label(loc, data),
                                          lines.line_of)
    if raw is None:
        problems += convert.check_references(data, lambda loc: _label(loc, data), lines.line_of)
    if raw is not None:
        mission, more = convert.to_mission(raw, file=file, base_dir=base_dir or Path.cwd(),
                                           locate=lambda loc: _label(loc, data),
                                           line_of=lines.line_of)
        problems += more
        if not problems:
            return mission
    problems.sort(key=lambda p: (p.line or 0))
    raise MissionError(file, problems)


def _load_yaml(text: str, file: Path | None) -> tuple[Any, LineIndex]:
    data, node = load_yaml(text, file)
    return data, LineIndex(node)


def _label(loc: Iterable[str | int], data: Any) -> str:
    """``('waypoints', 2, 'type')`` -> ``waypoints[2] (E1).type``."""
    out = ""
    node = data
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
            item = node[part] if isinstance(node, list) and part < len(node) else None
            if isinstance(item, Mapping) and isinstance(item.get("name"), str):
                out += f" ({printable(item['name'], 60)})"
            node = item
        else:
            out += ("." if out else "") + str(part)
            node = node.get(part) if isinstance(node, Mapping) else None
    return out


def _schema_problem(err: Mapping[str, Any], data: Any, lines: LineIndex) -> Problem:
    loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and "[" in p))
    kind, msg = err["type"], err["msg"]
    if kind == "extra_forbidden":
        hint = difflib.get_close_matches(str(loc[-1]), all_field_names(), n=1)
        msg = "unknown key" + (f"; did you mean '{hint[0]}'?" if hint else "")
        return Problem(_label(loc, data), msg, lines.line_of(loc, key=True))
    if kind == "missing":
        return Problem(_label(loc, data), "missing required field", lines.line_of(loc[:-1]))
    value = err.get("input")
    shown = "" if isinstance(value, (Mapping, list)) or "input" not in err else \
        f" = {printable(repr(value), 80)}"
    if kind == "string_pattern_mismatch" and "x1f" in str(err.get("ctx", {}).get("pattern", "")):
        msg = "a name cannot hold control characters (newlines, tabs, escapes)"
        return Problem(_label(loc, data) + shown, msg, lines.line_of(loc))
    return Problem(_label(loc, data) + shown, expected(msg), lines.line_of(loc))



def _duplicate_names(data: Mapping[str, Any], lines: LineIndex) -> list[Problem]:
    """Waypoint names are unique; obstacle names are unique across buildings and zones."""
    problems: list[Problem] = []
    for group in (("waypoints",), ("buildings", "no_fly_zones")):
        seen: dict[str, str] = {}
        for key in group:
            items = data.get(key)
            for i, item in enumerate(items if isinstance(items, list) else []):
                name = item.get("name") if isinstance(item, Mapping) else None
                if not isinstance(name, str):
                    continue
                here = f"{key}[{i}]"
                if name in seen:
                    problems.append(Problem(f"{here} ({printable(name, 60)}).name = {printable(repr(name), 80)}",
                                            f"duplicate name: already used by {seen[name]}",
                                            lines.line_of((key, i, "name"))))
                else:
                    seen[name] = here
    return problems
