"""QGroundControl plans (``.plan`` JSON) and QGC WPL 110 files -> a ctgplan mission document.

The result is a plain mapping in the mission schema (``docs/guide/mission-files.md``), which
``import-plan`` writes as YAML for the user to edit and fly, plus one warning
line per item that has no meaning here. What maps to what:

- ``plannedHomePosition`` (WPL: line 0) is the origin and the start, on the
  ground; the ground there is flat at the home altitude unless a terrain file
  is given.
- ``MAV_CMD_NAV_TAKEOFF`` (22): ``takeoff: normal``, its altitude the take-off
  height; ``MAV_CMD_NAV_LAND`` (21): a hover waypoint at its position (when it
  has one) and ``landing: normal``; ``MAV_CMD_NAV_RETURN_TO_LAUNCH`` (20): a
  hover waypoint over home and a landing.
- ``MAV_CMD_NAV_WAYPOINT`` (16) with a hold time (param 1 > 0) is a hover
  waypoint, without one a transition; ``NAV_LOITER_UNLIM`` (17) and
  ``NAV_LOITER_TIME`` (19) hover. The types follow the environment asked for
  (urban 1/6, terrain 2/7, simple 0/3); an altitude above the terrain (frame
  10) with a terrain file becomes a contour waypoint (4/5).
- Altitude frames: 0 (MSL) -> ``alt_ref: msl``; 3 (relative to home) ->
  ``agl`` over flat ground at home, else MSL = home + relative; 10 (above the
  terrain) -> ``agl``. Metres become feet.
- Geofence: exclusion circles and polygons become no-fly zones; inclusion ones
  the ``operating_area`` (outside all of them everything is blocked).
- Everything else (camera, servo, jump, speed change, survey patterns, rally
  points, other frames) is listed in ``warnings``, one line each with its
  sequence number and command; nothing is dropped silently.

Pure: text in, mapping and warnings out. The caller reads and writes files.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import InputError
from .geodesy import FT_PER_M

NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_RTL, NAV_LAND, NAV_TAKEOFF = 16, 17, 19, 20, 21, 22
FRAME_MSL, FRAME_RELATIVE, FRAME_TERRAIN = 0, 3, 10
FRAME_ALIASES = {5: FRAME_MSL, 6: FRAME_RELATIVE, 11: FRAME_TERRAIN}   # the _INT variants
COMMAND_NAMES = {16: "NAV_WAYPOINT", 17: "NAV_LOITER_UNLIM", 18: "NAV_LOITER_TURNS",
                 19: "NAV_LOITER_TIME", 20: "NAV_RETURN_TO_LAUNCH", 21: "NAV_LAND",
                 22: "NAV_TAKEOFF", 31: "NAV_LOITER_TO_ALT", 82: "NAV_SPLINE_WAYPOINT",
                 84: "NAV_VTOL_TAKEOFF", 85: "NAV_VTOL_LAND", 93: "NAV_DELAY",
                 112: "CONDITION_DELAY", 114: "CONDITION_DISTANCE", 115: "CONDITION_YAW",
                 176: "DO_SET_MODE", 177: "DO_JUMP", 178: "DO_CHANGE_SPEED", 179: "DO_SET_HOME",
                 181: "DO_SET_RELAY", 183: "DO_SET_SERVO", 189: "DO_LAND_START",
                 195: "DO_SET_ROI_LOCATION", 200: "DO_DIGICAM_CONTROL", 201: "DO_SET_ROI",
                 205: "DO_MOUNT_CONTROL", 206: "DO_SET_CAM_TRIGG_DIST", 530: "SET_CAMERA_MODE",
                 2000: "IMAGE_START_CAPTURE", 2001: "IMAGE_STOP_CAPTURE",
                 2500: "VIDEO_START_CAPTURE", 2501: "VIDEO_STOP_CAPTURE"}
TYPES = {"urban": (1, 6), "terrain": (2, 7), "simple": (0, 3)}     # (hover, transition)
CONTOUR = (4, 5)
MAX_ITEMS = 10_000
RALLY_SEQ = 10**9          # rally points are listed after every mission item


@dataclass(frozen=True)
class ImportOptions:
    environment: str = "urban"           # urban | terrain | simple
    terrain_file: str | None = None      # as the mission will name it
    obstacle_files: tuple[str, ...] = ()  # GeoJSON of buildings, as the mission will name them
    name: str = "imported"
    # heights of the obstacle files' buildings that have none (None: the loader's defaults)
    default_height_ft: float | None = None
    storey_height_ft: float | None = None


@dataclass(frozen=True)
class Item:
    seq: int
    command: int
    frame: int
    params: tuple[float | None, ...]     # param1..param7 (5 lat, 6 lon, 7 alt)


@dataclass
class Plan:
    home: tuple[float, float, float]     # lat, lon, alt m MSL
    items: list[Item]
    fences: list[dict] = field(default_factory=list)    # {inclusion, circle|polygon}
    warnings: list[tuple[int, str]] = field(default_factory=list)   # (sequence, line)
    names: dict[int, str] = field(default_factory=dict)  # sequence -> waypoint name (ctgplan's plans)
    by_ctgplan: bool = False            # written by ctgplan export: its holds mark hover points


def command_name(cmd: int) -> str:
    return f"{cmd} ({COMMAND_NAMES[cmd]})" if cmd in COMMAND_NAMES else str(cmd)


def read_plan(text: str, file: str) -> Plan:
    """A QGroundControl ``.plan`` or a QGC WPL 110 text, whichever ``text`` is."""
    if text.lstrip().startswith("QGC WPL"):
        return _read_wpl(text, file)
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:  # ValueError: 4,300+ digits
        raise InputError(f"{file}: neither a QGroundControl plan (JSON) nor a QGC WPL file: "
                         f"{str(exc)[:200]}") from None
    if not isinstance(doc, Mapping) or doc.get("fileType") != "Plan":
        raise InputError(f"{file}: not a QGroundControl plan (no \"fileType\": \"Plan\")")
    return _read_plan_json(doc, file)


def _read_plan_json(doc: Mapping[str, Any], file: str) -> Plan:
    mission = doc.get("mission")
    if not isinstance(mission, Mapping):
        raise InputError(f"{file}: the plan has no mission")
    home = _position(mission.get("plannedHomePosition"), f"{file}: mission.plannedHomePosition")
    raw_items = mission.get("items")
    if not isinstance(raw_items, list) or len(raw_items) > MAX_ITEMS:
        raise InputError(f"{file}: mission.items must be a list of at most {MAX_ITEMS} items")
    plan = Plan(home, [])
    for k, it in enumerate(raw_items):
        jump = _num(it.get("doJumpId")) if isinstance(it, Mapping) else None
        seq = int(jump) if jump is not None and int(jump) == jump else k + 1
        if not isinstance(it, Mapping) or it.get("type") != "SimpleItem":
            kind = it.get("complexItemType", it.get("type", "?")) if isinstance(it, Mapping) else "?"
            kind = kind if isinstance(kind, str) else "?"
            plan.warnings.append((seq, f"item {seq}: a {kind[:40]} item (a pattern QGroundControl expands) "
                                 "has no meaning here: skipped; expand it in QGroundControl first"))
            continue
        params = it.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise InputError(f"{file}: mission.items[{k}]: params must be a list of 7 values")
        plan.items.append(Item(seq, _int(it.get("command"), f"{file}: mission.items[{k}].command"),
                               _int(it.get("frame"), f"{file}: mission.items[{k}].frame"),
                               tuple(_num(p) for p in params)))
    plan.fences = _fences(doc.get("geoFence"), file)
    plan.names = _names(doc.get("ctgplan"))
    plan.by_ctgplan = doc.get("groundStation") == "ctgplan" and isinstance(doc.get("ctgplan"), Mapping)
    rally = doc.get("rallyPoints")
    points = rally.get("points") if isinstance(rally, Mapping) else None
    for k, _p in enumerate(points if isinstance(points, list) else []):
        plan.warnings.append((RALLY_SEQ + k, f"rally point {k + 1}: rally points have no meaning "
                                             "here: skipped"))
    return plan


NAME_RE = re.compile(r"[^\x00-\x1f\x7f-\x9f]{1,200}")      # a mission's names (schema.Name)


def _names(extra: Any) -> dict[int, str]:
    """The waypoint names a ctgplan export keeps in the plan (``ctgplan.names``: item
    sequence -> name); names a mission could not hold are left out (``WP<seq>`` then)."""
    names = extra.get("names") if isinstance(extra, Mapping) else None
    out: dict[int, str] = {}
    for k, v in (names.items() if isinstance(names, Mapping) else ()):
        if isinstance(k, str) and k.isdigit() and len(k) < 7 and isinstance(v, str) \
                and NAME_RE.fullmatch(v):
            out[int(k)] = v
    counts: dict[str, int] = {}
    for v in out.values():
        counts[v] = counts.get(v, 0) + 1
    return {k: v for k, v in out.items() if counts[v] == 1}      # names are unique in a mission


def _read_wpl(text: str, file: str) -> Plan:
    lines = [ln for ln in text.splitlines()[1:] if ln.strip()]
    if len(lines) > MAX_ITEMS:
        raise InputError(f"{file}: more than {MAX_ITEMS} lines")
    rows = []
    for n, line in enumerate(lines, start=2):
        cols = line.split("\t") if "\t" in line else line.split()
        if len(cols) != 12:
            raise InputError(f"{file}:{n}: a QGC WPL line has 12 columns, this one {len(cols)}")
        try:
            row = [float(c) for c in cols]
        except ValueError:
            raise InputError(f"{file}:{n}: a column is not a number") from None
        if not all(math.isfinite(v) and abs(v) <= 1e12 for v in row):
            raise InputError(f"{file}:{n}: a column is not a finite number of a sensible size")
        rows.append(row)
    if not rows or int(rows[0][0]) != 0:
        raise InputError(f"{file}: the first line after the header must be the home position (index 0)")
    home = _position([rows[0][8], rows[0][9], rows[0][10]], f"{file}:2: home")
    items = [Item(int(r[0]), int(r[3]), int(r[2]), tuple(r[4:11])) for r in rows[1:]]
    return Plan(home, items)


def _fences(fence: Any, file: str) -> list[dict]:
    if not isinstance(fence, Mapping):
        return []
    out = []
    circles, polygons = fence.get("circles") or [], fence.get("polygons") or []
    if not isinstance(circles, list) or not isinstance(polygons, list):
        raise InputError(f"{file}: geoFence.circles and geoFence.polygons must be lists")
    for k, c in enumerate(circles):
        circle = c.get("circle") if isinstance(c, Mapping) else None
        center = circle.get("center") if isinstance(circle, Mapping) else None
        if not isinstance(center, list):
            raise InputError(f"{file}: geoFence.circles[{k}] has no circle with a center")
        lat, lon, _ = _position([*center, 0.0], f"{file}: geoFence.circles[{k}]")
        radius = _num(circle.get("radius")) if isinstance(circle, Mapping) else None
        if radius is None or not 0 < radius <= 30_000:
            raise InputError(f"{file}: geoFence.circles[{k}].radius must be 0 < radius <= 30000 m")
        out.append({"inclusion": bool(c.get("inclusion")), "circle": (lat, lon, radius)})
    for k, p in enumerate(polygons):
        poly = p.get("polygon") if isinstance(p, Mapping) else None
        if not isinstance(poly, list) or len(poly) < 3:
            raise InputError(f"{file}: geoFence.polygons[{k}] needs at least 3 vertices")
        where = f"{file}: geoFence.polygons[{k}]"
        verts = [_position([*v, 0.0] if isinstance(v, list) else None, where)[:2] for v in poly]
        out.append({"inclusion": bool(p.get("inclusion")), "polygon": verts})
    return out


def _num(v: Any) -> float | None:
    """A finite number of a sensible size (|v| <= 1e12), else None."""
    if v is None or isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    if isinstance(v, int) and abs(v) > 10**12:
        return None
    return float(v) if math.isfinite(v) and abs(v) <= 1e12 else None


def _int(v: Any, where: str) -> int:
    if _num(v) is None or int(v) != v:
        raise InputError(f"{where}: expected an integer, got {v!r}"[:300])
    return int(v)


def _position(v: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(v, list) or len(v) < 3 or any(_num(c) is None for c in v[:3]):
        raise InputError(f"{where}: expected [lat, lon, alt]")
    lat, lon, alt = (float(c) for c in v[:3])
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise InputError(f"{where}: latitude {lat} / longitude {lon} out of range")
    return lat, lon, alt


def to_mission(plan: Plan, o: ImportOptions) -> tuple[dict[str, Any], list[str]]:
    """The mission document of ``plan`` and the warnings, in sequence order."""
    if o.environment not in TYPES:
        raise InputError(f"environment {o.environment!r}: expected urban, terrain or simple")
    keyed: list[tuple[int, str]] = list(plan.warnings)
    lat0, lon0, home_m = plan.home
    doc: dict[str, Any] = {"name": o.name, "description": "", "origin": {"lat": lat0, "lon": lon0}}
    doc["terrain"] = ({"file": o.terrain_file} if o.terrain_file
                      else {"flat_alt_ft": round(home_m * FT_PER_M, 2)})
    doc["start"] = {"lat": lat0, "lon": lon0, "alt_ft": 0.0, "alt_ref": "agl"}
    waypoints: list[dict[str, Any]] = []
    takeoff, landing, takeoff_height = False, False, None
    for it in plan.items:
        cmd, why = it.command, ""
        if cmd == NAV_TAKEOFF and (waypoints or takeoff):
            why = "after the start: skipped (a take-off is the first item)"
        elif cmd == NAV_TAKEOFF:
            takeoff, takeoff_height = True, _height_ft(it, plan)
        elif cmd in (NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LAND, NAV_RTL):
            if landing:
                why = "after the landing: skipped"
            else:
                wp, why = _waypoint(it, plan, o, waypoints)
                if wp is not None:
                    waypoints.append(wp)
                    held = None if plan.by_ctgplan else hold_warning(it)
                    if held is not None:
                        keyed.append((it.seq, held))
                landing = cmd in (NAV_LAND, NAV_RTL) and not why
        else:
            why = "has no meaning here: skipped"
        if why:
            keyed.append((it.seq, f"item {it.seq}: command {command_name(cmd)} {why}"))
    if not waypoints:
        raise InputError("the plan has no waypoint (NAV_WAYPOINT, LOITER, LAND or RTL item)")
    if not takeoff:
        keyed.append((0, "no NAV_TAKEOFF item: a normal take-off from home is added "
                         "(the vehicle starts on the ground)"))
    doc["takeoff"] = "normal"
    _fence_items(plan, doc)
    if o.obstacle_files:
        rules = {k: v for k, v in (("default_height_ft", o.default_height_ft),
                                   ("storey_height_ft", o.storey_height_ft)) if v is not None}
        doc["obstacle_files"] = [{"file": f, "kind": "buildings", **rules} for f in o.obstacle_files]
    doc["waypoints"] = waypoints
    doc["landing"] = "normal" if landing else "none"
    if takeoff_height is not None and takeoff_height > 0:
        doc["planner"] = {"takeoff": {"normal_height_ft": round(takeoff_height, 2)}}
    return doc, [w for _, w in sorted(keyed, key=lambda kw: kw[0])]


def _height_ft(it: Item, plan: Plan) -> float | None:
    alt = it.params[6]
    if alt is None:
        return None
    frame = FRAME_ALIASES.get(it.frame, it.frame)
    return (alt - plan.home[2]) * FT_PER_M if frame == FRAME_MSL else alt * FT_PER_M


def _waypoint(it: Item, plan: Plan, o: ImportOptions, before: list[dict]
              ) -> tuple[dict[str, Any] | None, str]:
    """(waypoint, "") or (None, why it is skipped); a landing in place makes the last
    waypoint a hover point and returns (None, "")."""
    cmd, frame = it.command, FRAME_ALIASES.get(it.frame, it.frame)
    lat, lon, alt = it.params[4], it.params[5], it.params[6]
    hover_type = TYPES[o.environment][0]
    if cmd == NAV_RTL:
        last = before[-1] if before else {"alt_ft": 100.0, "alt_ref": "agl"}
        return {"name": _name(it, plan), "type": hover_type, "lat": plan.home[0],
                "lon": plan.home[1], "alt_ft": last["alt_ft"], "alt_ref": last["alt_ref"]}, ""
    if cmd == NAV_LAND and not lat and not lon:          # land where the vehicle is
        if not before:
            return None, "without a position and no waypoint before it: skipped"
        before[-1]["type"] = _hover_of(before[-1]["type"])
        return None, ""
    if lat is None or lon is None or not (-90 <= lat <= 90 and -180 <= lon <= 180):
        return None, "has no usable position: skipped"
    if cmd == NAV_LAND:         # over the landing point at the height flown before it
        last = before[-1] if before else {"alt_ft": 100.0, "alt_ref": "agl"}
        return {"name": _name(it, plan), "type": hover_type, "lat": lat, "lon": lon,
                "alt_ft": last["alt_ft"], "alt_ref": last["alt_ref"]}, ""
    if alt is None:
        return None, "has no altitude: skipped"
    if frame not in (FRAME_MSL, FRAME_RELATIVE, FRAME_TERRAIN):
        return None, (f"in altitude frame {it.frame} (only 0 MSL, 3 relative to home and "
                      "10 above terrain are known): skipped")
    hold = it.params[0] or 0.0
    hover = cmd in (NAV_LOITER_UNLIM, NAV_LOITER_TIME) or (cmd == NAV_WAYPOINT and hold > 0)
    types = CONTOUR if frame == FRAME_TERRAIN and o.terrain_file else TYPES[o.environment]
    if frame == FRAME_MSL:
        alt_ft, ref = alt * FT_PER_M, "msl"
    elif frame == FRAME_RELATIVE and o.terrain_file:
        alt_ft, ref = (plan.home[2] + alt) * FT_PER_M, "msl"
    else:
        alt_ft, ref = alt * FT_PER_M, "agl"
    return {"name": _name(it, plan), "type": types[0] if hover else types[1], "lat": lat, "lon": lon,
            "alt_ft": round(alt_ft, 2), "alt_ref": ref}, ""


def _name(it: Item, plan: Plan) -> str:
    """The item's kept name, else ``WP<seq>`` (suffixed when a kept name already is that)."""
    if it.seq in plan.names:
        return plan.names[it.seq]
    kept, name, n = set(plan.names.values()), f"WP{it.seq}", 1
    while name in kept:
        name, n = f"WP{it.seq}.{n}", n + 1
    return name


def hold_warning(it: Item) -> str | None:
    """A hold or loiter time the mission cannot fly: the vehicle hovers at the waypoint on
    arrival and goes on (no timed hold), so the import says so."""
    hold = it.params[0] or 0.0
    if it.command in (NAV_WAYPOINT, NAV_LOITER_TIME) and hold > 0:
        return (f"item {it.seq}: command {command_name(it.command)} holds {hold:g} s: imported "
                "as a hover waypoint, which the vehicle reaches at rest and leaves at once "
                "(a timed hold is not flown)")
    if it.command == NAV_LOITER_UNLIM:
        return (f"item {it.seq}: command {command_name(it.command)} loiters without end: "
                "imported as a hover waypoint, left once reached")
    return None


def _hover_of(kind: int) -> int:
    return {6: 1, 7: 2, 3: 0, 5: 4}.get(kind, kind)


def _fence_items(plan: Plan, doc: dict[str, Any]) -> None:
    zones, areas = [], []
    for k, f in enumerate(plan.fences):
        if "circle" in f:
            lat, lon, radius = f["circle"]
            shape: dict[str, Any] = {"lat": lat, "lon": lon, "radius_ft": round(radius * FT_PER_M, 2)}
        else:
            shape = {"outline_latlon": [[a, b] for a, b in f["polygon"]]}
        if f["inclusion"]:
            areas.append(shape)
        else:
            zones.append({"name": f"FENCE{k + 1}", **shape})
    if zones:
        doc["no_fly_zones"] = zones
    if areas:
        doc["operating_area"] = areas
