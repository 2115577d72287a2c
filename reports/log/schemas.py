"""The JSON Schema of every ``/ctgplan/*`` channel (draft 2020-12, units in the descriptions).

Written for two readers: the ``jsonschema`` library, which the tests run over
every message of every example log (``additionalProperties: false``, so a key
the schema does not name fails), and the JSON-schema parser of Foxglove Studio
and Lichtblick, which turns each property into a plottable field and accepts
only ``type`` as one string (no ``null``, no arrays of arrays) and ``oneOf`` of
numeric ``const`` values (shown as named constants). The log's form is built
by :mod:`.messages`.
"""

from __future__ import annotations

from typing import Any

from . import topics as lt
from .messages import CLEARANCES, FORMULATIONS, STATE_COLUMNS, STATUS_CODES

DIALECT = "https://json-schema.org/draft/2020-12/schema"
S = dict[str, Any]

_COLUMN_UNITS = {"north_ft": "north position, ft (local frame)", "east_ft": "east position, ft",
                 "alt_ft": "altitude MSL, ft", "v_north_fps": "north velocity, ft/s",
                 "v_east_fps": "east velocity, ft/s", "v_up_fps": "vertical velocity (up), ft/s",
                 "a_north_fps2": "north acceleration, ft/s^2", "a_east_fps2": "east acceleration, ft/s^2",
                 "a_up_fps2": "vertical acceleration (up), ft/s^2"}


def num(desc: str) -> S:
    return {"type": "number", "description": desc}


def integer(desc: str) -> S:
    return {"type": "integer", "description": desc}


def text(desc: str, enum: tuple[str, ...] | None = None) -> S:
    out: S = {"type": "string", "description": desc}
    if enum:
        out["enum"] = list(enum)
    return out


def flag(desc: str) -> S:
    return {"type": "boolean", "description": desc}


def array(desc: str, item: str = "number", n: int | None = None) -> S:
    out: S = {"type": "array", "description": desc, "items": {"type": item}}
    if n is not None:
        out["minItems"] = out["maxItems"] = n
    return out


def obj(desc: str, props: dict[str, S], required: tuple[str, ...] | None = None) -> S:
    """An object naming all its keys; every key required unless ``required`` says otherwise."""
    return {"type": "object", "description": desc, "properties": props,
            "required": list(props if required is None else required), "additionalProperties": False}


def status_code(desc: str) -> S:
    return {"description": desc, "oneOf": [{"title": name, "const": code}
                                           for name, code in STATUS_CODES.items()]}


def _columns(what: str) -> dict[str, S]:
    return {c: array(f"{_COLUMN_UNITS[c]}, {what}") for c in STATE_COLUMNS}


def _state() -> S:
    clear = {"building_ft": "distance to the nearest building (3-D, to its prism), ft; absent: no "
                            "buildings",
             "zone_ft": "horizontal distance to the nearest no-fly zone, ft (negative inside); absent: "
                        "no zones",
             "terrain_ft": "height above the ground (AGL), ft; absent: a sample off the DEM"}
    props: dict[str, S] = {
        "t_s": array("simulated time of each truth sample, s"),
        "phase": text("mission phase over the step (takeoff, leg:NAME, landing:STAGE, hold, done)"),
        **_columns("per sample"),
        "speed_h_fps": array("horizontal speed per sample, ft/s"),
        "command_fps2": array("acceleration command held over the step (north, east, up), ft/s^2", n=3),
        "wind_north_fps": array("wind toward north per sample, ft/s"),
        "wind_east_fps": array("wind toward east per sample, ft/s"),
        **{k: array(clear[k]) for k in CLEARANCES},
        "saturated": array("per sample, the truth envelope's flags (bits: accel_h 1, accel_z 2, "
                           "speed_z 4), 0 = inside the envelope", item="integer")}
    required = tuple(k for k in props if k not in CLEARANCES + ("saturated",))
    return obj("truth samples over one planning step", props, required)


def _truth() -> S:
    props: dict[str, S] = {
        "t_s": num("simulated time of the sample, s"),
        "phase": text("mission phase (takeoff, leg:NAME, landing:STAGE, hold, done)"),
        "north_ft": num("north of the origin, ft"), "east_ft": num("east of the origin, ft"),
        "alt_ft": num("altitude MSL, ft"), "agl_ft": num("height above the ground, ft (absent: off the DEM)"),
        "speed_h_fps": num("horizontal speed over the ground, ft/s"),
        "speed_z_fps": num("vertical speed (up positive), ft/s"),
        "accel_h_fps2": num("horizontal acceleration, ft/s^2"),
        "accel_z_fps2": num("vertical acceleration (up positive), ft/s^2"),
        "lat_deg": num("latitude, degrees (WGS 84)"), "lon_deg": num("longitude, degrees (WGS 84)"),
        "alt_m": num("altitude MSL, m"), "agl_m": num("height above the ground, m"),
        "speed_h_mps": num("horizontal speed, m/s"), "speed_z_mps": num("vertical speed, m/s"),
        "accel_h_mps2": num("horizontal acceleration, m/s^2")}
    required = tuple(k for k in props if k not in ("agl_ft", "agl_m"))
    return obj("one truth sample", props, required)


def _solve() -> S:
    return obj("one MILP solve", {
        "formulation": text("formulation built", FORMULATIONS),
        "status": text("solver status", tuple(STATUS_CODES)),
        "status_code": status_code("solver status as a number"),
        "solver": text("OR-Tools backend"),
        "objective": num("objective value (absent when there is none)"),
        "arrival_step": integer("planned arrival step within the horizon (absent: not within it)"),
        "n_vars": integer("variables"), "n_binaries": integer("binary variables"),
        "n_rows": integer("constraints"), "iterations": integer("simplex iterations"),
        "hinted": flag("warm-started from the previous plan"),
        "message": text("solver or fallback message")},
        required=("formulation", "status", "status_code", "solver", "n_vars", "n_binaries", "n_rows",
                  "iterations", "hinted", "message"))


def _step() -> S:
    props: dict[str, S] = {
        "t_s": num("simulated time of the step, s"),
        "phase": text("mission phase"), "waypoint": text("the leg's waypoint (absent: none)"),
        "task": text("what the step flew", ("go", "through", "contour", "none")),
        "predicted": array("state predicted for t + 1 step (north, east, alt ft; velocities ft/s; "
                           "accelerations ft/s^2)", n=9),
        "goal_ft": array("local waypoint (north, east, alt MSL), ft; absent: none", n=3),
        "speed_bound_fps": num("the step's horizontal speed bound, ft/s"),
        "plan": obj("the plan over the horizon from the predicted state", _columns("per plan step")),
        "solves": {"type": "array", "description": "the step's solves in order", "items": _solve()},
        "command_fps2": array("acceleration command applied from t + 1 step (north, east, up), ft/s^2",
                              n=3),
        "fallback": text("fallback taken (plan: the previous plan; hover); absent: none",
                         ("plan", "hover")),
        "message": text("why a fallback was taken"),
        "disturbance_fps2": array("the wind's push the plan's model carried (north, east), ft/s^2 "
                                  "(planner.milp.disturbance_gain)", n=2),
        "damp_first": flag("contour: the motion across the plane was damped first (the ground "
                           "under it rises past the band's margin); absent: not a contour step"),
        "wind_error_fps": num("the wind the estimate may be off by, kept off the airspeed the speed "
                              "bound holds (guidance.airspeed_gust_margin x the recent peak of "
                              "the wind the prediction missed), ft/s; absent: no push estimate"),
        "status": text("status of the step's last solve", tuple(STATUS_CODES)),
        "status_code": status_code("status of the step's last solve as a number"),
        "objective": num("objective of the step's last solve"),
        "speed_h_fps": num("flown horizontal speed at t, ft/s"),
        "speed_z_fps": num("flown vertical speed at t (absolute), ft/s"),
        "agl_ft": num("flown height above the ground at t, ft"),
        "distance_to_waypoint_ft": num("3-D distance from the flown state at t to the leg's waypoint, ft"),
        "distance_to_goal_ft": num("3-D distance from the flown state at t to the local waypoint, ft")}
    return obj("one planning step", props,
               required=("t_s", "phase", "task", "predicted", "solves", "command_fps2", "message"))


def _timing() -> S:
    per = obj("wall time of one formulation's solves in the step",
              {"build_s": num("model build, wall s"), "solve_s": num("solver, wall s")})
    return obj("wall-clock measurements (the one topic that differs between runs)", {
        "t_s": num("simulated time, s"),
        "source": text("what was timed", ("step", "map", "run")),
        "total_s": num("the whole planning step (its latency), wall s"),
        "maps_s": num("CTG maps computed in the step, wall s"),
        "task_s": num("the step outside maps, builds and solves (local goal, free region, "
                      "hint, fallback), wall s"),
        "ahead_s": num("CTG maps computed ahead in the step, off its critical path (not in "
                       "total_s), wall s"),
        "build_s": num("model builds of the step, wall s"), "solve_s": num("solves of the step, wall s"),
        "solves": {"type": "array", "description": "per solve, in the step's order",
                   "items": obj("one solve's wall time", {"formulation": text("formulation"),
                                                          "build_s": num("build, wall s"),
                                                          "solve_s": num("solve, wall s")})},
        "formulations": obj("per formulation, summed over the step", {f: per for f in FORMULATIONS},
                            required=()),
        "map_s": num("CTG map computation, wall s"), "waypoint": text("the map's waypoint"),
        "run_s": num("the whole run, wall s")}, required=("t_s", "source"))


def _simple() -> dict[str, S]:
    transition = obj("a change of phase", {
        "kind": text("arrival, phase, stage or touchdown"), "name": text("waypoint, phase or stage"),
        "detail": text("free text")})
    bound = obj("the leg's lower bound on its flight time", {
        "bound_s": num("lower bound, s"), "path_ft": num("horizontal length of the shortest way, ft"),
        "horizontal_s": num("rest-to-rest time along it, s"), "vertical_s": num("climb or descent time, s"),
        "takeoff_s": num("take-off time included, s"),
        "free_entry_s": num("the bound from any state at the leg's start, s (bound_s is from the "
                            "state the flight began it in)"),
        "entry_speed_fps": num("horizontal speed the flight began the leg at, ft/s")}, required=())
    note = obj("a CTG map computed", {"waypoint": text("its waypoint"), "reason": text("why"),
                                      "n_nodes": integer("graph nodes"), "n_arcs": integer("graph arcs"),
                                      "from_ft": array("the point its window was computed from (north, "
                                                       "east, alt MSL), ft; absent: the leg's start", n=3),
                                      "margin_ft": num("its window's horizontal margin, ft; absent: "
                                                       "the profile's"),
                                      "ahead": flag("computed ahead of need, off the step's "
                                                    "critical path")},
               required=("waypoint", "reason", "n_nodes", "n_arcs"))
    incursion = obj("a safety-monitor incursion", {
        "at_s": num("simulated time, s"), "kind": text("building, no_fly_zone or terrain"),
        "obstacle": text("its name"), "clearance_ft": num("how deep, ft (negative: below the ground)"),
        "position_ft": array("where (north, east, alt MSL), ft", n=3)},
        required=("at_s", "kind", "obstacle", "position_ft"))
    t = num("simulated time, s")
    return {
        lt.EVENT: obj("a scripted event applied, or a sensor's sighting", {
            "t_s": t, "description": text("what changed"),
            "maps_dropped": array("CTG maps it invalidated (waypoint names)", item="string"),
            "seen": array("a sighting: the buildings that entered the planner's world", item="string")},
            required=("t_s", "description", "maps_dropped")),
        lt.TRANSITION: obj("arrival, phase change, landing stage, touchdown",
                           {"t_s": t, "transition": transition}),
        lt.LEG: obj("a leg begins", {"t_s": t, "waypoint": text("its waypoint"), "bound": bound}),
        lt.MAP: obj("a CTG map computed", {"t_s": t, "note": note}),
        lt.INCURSION: obj("an incursion", {"t_s": t, "incursion": incursion}),
        lt.OUTCOME: obj("how the run ended (the last message of a finished log)", {
            "status": text("outcome", ("completed", "aborted", "timed_out", "trapped", "interrupted",
                                       "error")),
            "t_s": t, "reason": text("why it ended so")})}


def schema_of(topic: str) -> S:
    """The topic's JSON Schema (a KeyError for a topic ctgplan does not write)."""
    body = {lt.STATE: _state, lt.TRUTH: _truth, lt.STEP: _step, lt.TIMING: _timing}.get(topic)
    s = body() if body is not None else _simple()[topic]
    return {"$schema": DIALECT, "$id": f"ctgplan{topic}", "title": topic.rsplit("/", 1)[-1], **s}
