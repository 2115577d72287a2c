"""Schema-valid raw mission -> resolved :class:`Mission` in local feet.

Also the checks that need the whole file: the frame's origin, files on disk,
the parameter set, and event references followed in time order.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from .errors import InputError, MissionError, Problem
from .geodesy import LocalFrame
from .geojson import HeightRules, read_obstacles
from .inputs import read_text_capped
from .model import (
    AddBuilding,
    AddNoFlyZone,
    Building,
    DeleteWaypoint,
    Event,
    InsertWaypoint,
    LaunchPlanner,
    Mission,
    MoveWaypoint,
    NoFlyZone,
    Outline,
    RemoveObstacle,
    Sensor,
    SetParameters,
    Start,
    StopPlanner,
    TerrainSource,
    Waypoint,
    WaypointType,
    frozen_mapping,
)
from .outlines import (
    OutlineError,
    building_from_outline,
    circle_outline,
    make_outline,
    union_outline,
    zone_from_outline,
)
from .params import PARAMETER_SETS, Params, apply_overrides
from .schema import (
    RawBuilding,
    RawEvent,
    RawMission,
    RawNoFlyZone,
    RawSensor,
    RawWaypoint,
    _Positioned,
    _Shaped,
    expected,
)
from .yamlsafe import MAX_BYTES, load_yaml

Locate = Callable[[tuple], str]
LineOf = Callable[[tuple], int | None]


class _Ctx:
    """Collects problems while converting; knows how to name a location."""

    def __init__(self, locate: Locate, line_of: LineOf):
        self.locate, self.line_of = locate, line_of
        self.problems: list[Problem] = []

    def add(self, loc: tuple, message: str, value: Any = None, show_value: bool = True) -> None:
        where = self.locate(loc)
        if show_value and value is not None:
            where += f" = {value!r}"
        self.problems.append(Problem(where, message, self.line_of(loc)))


def to_mission(raw: RawMission, *, file: Path | None, base_dir: Path, locate: Locate,
               line_of: LineOf) -> tuple[Mission | None, list[Problem]]:
    ctx = _Ctx(locate, line_of)
    frame = _frame(raw, ctx)
    terrain = _terrain(raw, base_dir, ctx)
    params = _params(raw, base_dir, ctx)
    xy = lambda item: _local(item, frame)  # noqa: E731
    start = Start(*xy(raw.start), raw.start.alt_ft, raw.start.alt_ref)
    waypoints = tuple(_waypoint(w, frame) for w in raw.waypoints)
    buildings = tuple(_building(b, frame, ("buildings", i), ctx) for i, b in enumerate(raw.buildings))
    zones = tuple(_zone(z, frame, ("no_fly_zones", i), ctx) for i, z in enumerate(raw.no_fly_zones))
    more_b, more_z, notes = _obstacle_files(raw, base_dir, frame, buildings + zones, ctx)
    buildings, zones = buildings + more_b, zones + more_z
    area = _operating_area(raw, frame, ctx)
    events = _events(raw, frame, params, waypoints, buildings + zones, ctx)
    sensor = _sensor(raw, buildings, ctx)
    if ctx.problems or params is None:
        return None, ctx.problems
    return Mission(name=raw.name, description=raw.description, file=file, frame=frame,
                   terrain=terrain, vehicle=raw.vehicle, start=start, buildings=buildings,
                   no_fly_zones=zones, waypoints=waypoints, takeoff=raw.takeoff,
                   landing=raw.landing, events=events, params=params, notes=notes,
                   obstacle_files=tuple((base_dir / f.file).resolve()
                                        for f in raw.obstacle_files),
                   operating_area=area, start_utc=raw.start_utc,
                   sensor=sensor), []


def _sensor(raw: RawMission, buildings: tuple[Building, ...], ctx: _Ctx) -> Sensor | None:
    s = raw.sensor
    if s is None:
        return None
    names = {b.name for b in buildings}
    for i, name in enumerate(s.known):
        if name not in names:
            ctx.add(("sensor", "known", i), "no building of this name", name)
    return Sensor(s.range_ft, s.fov_h_deg, s.fov_v_deg, s.update_s, s.occlusion, s.delay_s,
                  s.miss_probability, tuple(s.known), s.braking)


def sensor_dict(sensor: Sensor | None) -> dict[str, Any] | None:
    """A mission's sensor as plain values, as a ``sensor:`` block writes it (None without one)."""
    if sensor is None:
        return None
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(sensor).items()}


def sensor_overrides(sensor: Sensor | None, overrides: Mapping[str, Any]) -> Sensor:
    """``sensor`` (or a new one) with ``--set sensor.KEY=VALUE`` overrides, checked as a
    mission's ``sensor:`` block is (InputError naming the field)."""
    base = sensor_dict(sensor) or {}
    try:
        s = RawSensor.model_validate({**base, **overrides})
    except ValidationError as exc:
        e = exc.errors()[0]
        raise InputError(f"--set sensor.{'.'.join(map(str, e['loc']))}: {e['msg']}") from None
    return Sensor(s.range_ft, s.fov_h_deg, s.fov_v_deg, s.update_s, s.occlusion, s.delay_s,
                  s.miss_probability, tuple(s.known), s.braking)


def _frame(raw: RawMission, ctx: _Ctx) -> LocalFrame:
    if raw.origin is not None:
        return LocalFrame(raw.origin.lat, raw.origin.lon)
    if raw.start.lat is not None and raw.start.lon is not None:
        return LocalFrame(raw.start.lat, raw.start.lon)
    geo_items = [("waypoints", i) for i, w in enumerate(raw.waypoints) if w.is_geographic]
    geo_items += [("buildings", i) for i, b in enumerate(raw.buildings) if b.is_geographic]
    geo_items += [("no_fly_zones", i) for i, z in enumerate(raw.no_fly_zones) if z.is_geographic]
    geo_items += [("obstacle_files", i) for i in range(len(raw.obstacle_files))]
    geo_items += [("operating_area", i) for i, a in enumerate(raw.operating_area) if a.is_geographic]
    if geo_items:
        ctx.add(geo_items[0], "positions in lat/lon need an origin: add origin: {lat: .., lon: ..} "
                "or give the start in lat/lon")
    if raw.terrain.file is not None:
        ctx.add(("terrain", "file"), "a terrain file is georeferenced: the mission needs an "
                "origin (origin: {lat: .., lon: ..}) or a start in lat/lon", show_value=False)
    return LocalFrame(0.0, 0.0, georeferenced=False)


def _terrain(raw: RawMission, base_dir: Path, ctx: _Ctx) -> TerrainSource:
    t = raw.terrain
    if t.file is None:
        return TerrainSource(None, t.flat_alt_ft or 0.0)
    path = (base_dir / t.file).resolve()
    if not path.is_file():
        ctx.add(("terrain", "file"), f"terrain file not found (looked for {path})", t.file)
    floor = True if t.sea_level_floor is None else t.sea_level_floor
    return TerrainSource(path, 0.0, t.vertical_units, floor)


def _params(raw: RawMission, base_dir: Path, ctx: _Ctx) -> Params | None:
    base: Params | None = PARAMETER_SETS.get(raw.vehicle)
    if base is None:
        base = _params_file(raw.vehicle, base_dir, ctx)
    if base is None:
        return None
    return _overrides(base, raw.planner, ("planner",), ctx)


def _overrides(base: Params, overrides: Mapping[str, Any], loc: tuple, ctx: _Ctx) -> Params | None:
    """``base`` with ``overrides``; every invalid or unknown key becomes a problem at ``loc``."""
    params, errors = apply_overrides(base, overrides)
    for eloc, msg, value in errors:
        shown = value if not isinstance(value, (Mapping, list)) else None
        if msg.startswith("Extra inputs") or "nexpected keyword argument" in msg:
            ctx.add((*loc, *eloc), "unknown parameter", show_value=False)
            continue
        ctx.add((*loc, *eloc), expected(msg), shown)
    return params


def _names(items: Any) -> set[str]:
    """The string names of the mappings in ``items`` (anything else is ignored)."""
    if not isinstance(items, list):
        return set()
    return {i["name"] for i in items if isinstance(i, Mapping) and isinstance(i.get("name"), str)}


def check_references(data: Mapping[str, Any], locate: Locate, line_of: LineOf) -> list[Problem]:
    """The events' references to unknown names, from the raw data (when the schema failed).

    Lenient: a name is known if any waypoint, obstacle or event of the file
    declares it; the order in time is checked once the file is valid.
    """
    ctx = _Ctx(locate, line_of)
    waypoints = _names(data.get("waypoints"))
    obstacles = _names(data.get("buildings")) | _names(data.get("no_fly_zones"))
    raw_events = data.get("events")
    events: list[Any] = raw_events if isinstance(raw_events, list) else []
    for ev in (e for e in events if isinstance(e, Mapping)):
        obstacles |= _names([ev.get("add_building"), ev.get("add_no_fly_zone")])
        ins = ev.get("insert_waypoint")
        if isinstance(ins, Mapping):
            waypoints |= _names([ins.get("waypoint")])
    for i, ev in enumerate(events):
        if not isinstance(ev, Mapping):
            continue
        refs: list[tuple[str, tuple[str, ...], Any, set[str], str]] = [
            ("remove_obstacle", (), ev.get("remove_obstacle"), obstacles, "building or no-fly zone"),
            ("delete_waypoint", (), ev.get("delete_waypoint"), waypoints, "waypoint")]
        if isinstance(ev.get("move_waypoint"), Mapping):
            refs.append(("move_waypoint", ("name",), ev["move_waypoint"].get("name"), waypoints,
                         "waypoint"))
        if isinstance(ev.get("insert_waypoint"), Mapping):
            refs.append(("insert_waypoint", ("before",), ev["insert_waypoint"].get("before"),
                         waypoints, "waypoint"))
        for action, sub, name, known, what in refs:
            if isinstance(name, str) and name not in known:
                ctx.add(("events", i, action, *sub), f"no {what} of this name in the file", name)
    return ctx.problems


def check_planner(overrides: Mapping[str, Any], locate: Locate, line_of: LineOf) -> list[Problem]:
    """Check ``planner:`` overrides on their own (when the rest of the file is invalid)."""
    ctx = _Ctx(locate, line_of)
    _overrides(PARAMETER_SETS["renegade"], overrides, ("planner",), ctx)
    return ctx.problems


def _params_file(ref: str, base_dir: Path, ctx: _Ctx) -> Params | None:
    """``vehicle:`` names a built-in set or a YAML file of overrides of ``renegade``."""
    path = (base_dir / ref).resolve()
    if not ref.endswith((".yaml", ".yml")):
        ctx.add(("vehicle",), f"expected a built-in parameter set ({', '.join(PARAMETER_SETS)}) "
                "or a .yaml parameter file", ref)
        return None
    if not path.is_file():
        ctx.add(("vehicle",), f"parameter file not found (looked for {path})", ref)
        return None
    try:
        data = load_yaml(read_text_capped(path, MAX_BYTES, "parameter file"), path)[0] or {}
    except MissionError as exc:
        ctx.add(("vehicle",), f"cannot read the parameter file: {exc}", ref)
        return None
    except InputError as exc:
        ctx.add(("vehicle",), str(exc).removeprefix(f"{path}: "), ref)
        return None
    if not isinstance(data, Mapping):
        ctx.add(("vehicle",), "the parameter file must hold a mapping", ref)
        return None
    params, errors = apply_overrides(PARAMETER_SETS["renegade"], data)
    for loc, msg, _value in errors:
        ctx.add(("vehicle",), f"{path.name}: {'.'.join(map(str, loc))}: {msg}", None)
    return params


def _local(item: _Positioned, frame: LocalFrame) -> tuple[float, float]:
    # the schema gives an item lat/lon or north_ft/east_ft, both of a pair
    if item.lat is not None and item.lon is not None:
        north, east = frame.to_local(item.lat, item.lon)
        return float(north), float(east)
    return float(item.north_ft or 0.0), float(item.east_ft or 0.0)


def _waypoint(w: RawWaypoint, frame: LocalFrame) -> Waypoint:
    return Waypoint(w.name, WaypointType(w.type), *_local(w, frame), w.alt_ft, w.alt_ref)


def _building(b: RawBuilding, frame: LocalFrame, loc: tuple, ctx: _Ctx) -> Building:
    if b.has_outline:
        outline = _outline(b, frame, loc, ctx)
        if outline is not None:
            return building_from_outline(b.name, outline, b.height_ft)
        return Building(b.name, 0.0, 0.0, 1.0, 1.0, b.height_ft)     # reported: never flown
    assert b.length_ft is not None and b.width_ft is not None       # the schema's rule
    return Building(b.name, *_local(b, frame), b.length_ft, b.width_ft, b.height_ft, b.heading_deg)


def _zone(z: RawNoFlyZone, frame: LocalFrame, loc: tuple, ctx: _Ctx) -> NoFlyZone:
    if z.has_outline:
        outline = _outline(z, frame, loc, ctx)
        if outline is not None:
            return zone_from_outline(z.name, outline)
        return NoFlyZone(z.name, 0.0, 0.0, 1.0)                     # reported: never flown
    assert z.radius_ft is not None                                  # the schema's rule
    return NoFlyZone(z.name, *_local(z, frame), z.radius_ft)


def _outline(item: _Shaped, frame: LocalFrame, loc: tuple, ctx: _Ctx) -> Outline | None:
    """The item's ``outline_ft``/``outline_latlon`` and ``holes`` as a checked local Outline."""
    key = "outline_ft" if item.outline_ft is not None else "outline_latlon"
    rings = [getattr(item, key), *item.holes]
    if item.outline_latlon is not None:
        bad = [k for k, r in enumerate(item.holes)
               if any(not (-90 <= a <= 90 and -180 <= b <= 180) for a, b in r)]
        if bad:
            ctx.add((*loc, "holes", bad[0]), "expected [lat, lon] pairs within -90..90, -180..180",
                    show_value=False)
            return None
        rings = [list(zip(*(v.tolist() for v in frame.to_local(*np.asarray(r, float).T))))
                 for r in rings]
    try:
        return make_outline([rings])
    except OutlineError as exc:
        ctx.add((*loc, key), str(exc), show_value=False)
        return None


def _operating_area(raw: RawMission, frame: LocalFrame, ctx: _Ctx) -> Outline | None:
    """The union of the ``operating_area`` shapes (circles as 64-gons), or None."""
    parts = []
    for i, a in enumerate(raw.operating_area):
        loc = ("operating_area", i)
        if a.has_outline:
            outline = _outline(a, frame, loc, ctx)
            if outline is not None:
                parts.append(outline)
        else:
            assert a.radius_ft is not None                           # the schema's rule
            parts.append(circle_outline(*_local(a, frame), a.radius_ft))
    return union_outline(parts) if parts else None


def _obstacle_files(raw: RawMission, base_dir: Path, frame: LocalFrame, known: tuple, ctx: _Ctx
                    ) -> tuple[tuple[Building, ...], tuple[NoFlyZone, ...], tuple[str, ...]]:
    """The buildings and zones of the mission's GeoJSON files, named apart from the file's."""
    buildings: list[Building] = []
    zones: list[NoFlyZone] = []
    notes: list[str] = []
    names = {o.name: "this file" for o in known}
    for i, entry in enumerate(raw.obstacle_files):
        loc = ("obstacle_files", i, "file")
        path = (base_dir / entry.file).resolve()
        got = read_obstacles(path, entry.kind, frame,
                             HeightRules(entry.storey_height_ft, entry.default_height_ft),
                             ctx.locate(loc))
        for p in got.problems:
            ctx.problems.append(Problem(p.where, p.message, ctx.line_of(loc)))
        for name in [o.name for o in got.buildings] + [o.name for o in got.zones]:
            if name in names:
                ctx.add(loc, f"{path.name}: obstacle {name!r} is already named in "
                        f"{names[name]}", show_value=False)
            names.setdefault(name, path.name)
        buildings += got.buildings
        zones += got.zones
        notes += got.notes
    return tuple(buildings), tuple(zones), tuple(notes)


def _events(raw: RawMission, frame: LocalFrame, params: Params | None,
            waypoints: tuple[Waypoint, ...], obstacles: tuple, ctx: _Ctx) -> tuple[Event, ...]:
    """Convert events in time order, checking that every name they use exists then."""
    wp_names = [w.name for w in waypoints]
    obstacle_names = {o.name for o in obstacles}
    order = sorted(range(len(raw.events)), key=lambda i: raw.events[i].at_s)
    out: list[Event] = []
    for i in order:
        ev = raw.events[i]
        action = _action(ev, frame, params, ("events", i, ev.action_name), wp_names,
                         obstacle_names, ctx)
        if action is not None:
            out.append(Event(ev.at_s, action))
    return tuple(out)


def _action(ev: RawEvent, frame: LocalFrame, params: Params | None, loc: tuple,
            wp_names: list[str], obstacle_names: set[str], ctx: _Ctx):
    # the schema lets exactly one action of an event be set: the one named action_name
    name = ev.action_name
    if ev.add_building is not None or ev.add_no_fly_zone is not None:
        item = ev.add_building if ev.add_building is not None else ev.add_no_fly_zone
        assert item is not None
        if item.name in obstacle_names:
            ctx.add((*loc, "name"), "an obstacle of this name already exists then", item.name)
        obstacle_names.add(item.name)
        if isinstance(item, RawBuilding):
            return AddBuilding(_building(item, frame, loc, ctx))
        return AddNoFlyZone(_zone(item, frame, loc, ctx))
    if ev.remove_obstacle is not None:
        if ev.remove_obstacle not in obstacle_names:
            ctx.add(loc, "no building or no-fly zone of this name exists then", ev.remove_obstacle)
        obstacle_names.discard(ev.remove_obstacle)
        return RemoveObstacle(ev.remove_obstacle)
    if ev.move_waypoint is not None:
        m = ev.move_waypoint
        if m.name not in wp_names:
            ctx.add((*loc, "name"), "no waypoint of this name exists then", m.name)
        return MoveWaypoint(m.name, *_local(m, frame), m.alt_ft, m.alt_ref)
    if ev.insert_waypoint is not None:
        ins = ev.insert_waypoint
        if ins.waypoint.name in wp_names:
            ctx.add((*loc, "waypoint", "name"), "a waypoint of this name already exists then",
                    ins.waypoint.name)
        if ins.before is not None and ins.before not in wp_names:
            ctx.add((*loc, "before"), "no waypoint of this name exists then", ins.before)
        at = wp_names.index(ins.before) if ins.before in wp_names else len(wp_names)
        wp_names.insert(at, ins.waypoint.name)
        return InsertWaypoint(_waypoint(ins.waypoint, frame), ins.before)
    if ev.delete_waypoint is not None:
        if ev.delete_waypoint not in wp_names:
            ctx.add(loc, "no waypoint of this name exists then", ev.delete_waypoint)
        else:
            wp_names.remove(ev.delete_waypoint)
        return DeleteWaypoint(ev.delete_waypoint)
    if ev.set_parameters is not None:
        if params is not None:
            _overrides(params, ev.set_parameters, loc, ctx)
        return SetParameters(frozen_mapping(ev.set_parameters))
    return StopPlanner() if name == "stop_planner" else LaunchPlanner()

