"""A Foxglove (and Lichtblick) layout for ctgplan logs: ``ctgplan layout --out FILE.json``.

The layout file is the viewers' "import layout" JSON: ``configById`` (one entry
per panel, its id ``Type!name``), ``layout`` (the mosaic tree of splits whose
leaves are panel ids), ``globalVariables``, ``userNodes`` and
``playbackConfig``. What it shows:

- left, large: the 3-D panel following the vehicle, with the scene (buildings,
  zones, waypoints, labels), the flown track, the plan, the terrain and the CTG
  grid (hidden until chosen: one field per layer);
- right, top: the Map panel with the vehicle's fixes and the mission's GeoJSON;
- right, below it: Plots of solve times (per step and per formulation),
  horizontal speed (every truth sample) against the step's speed bound, AGL,
  the distance to the waypoint, the accelerations flown; and the Log panel
  (``/log``: events, fallbacks, incursions, outcome).

Every plotted path names a field of a topic's JSON Schema (a test checks it).
Panel titles are in the keys the viewers read from a panel's config
(:data:`TITLE_KEYS`: Foxglove's and Lichtblick's).
"""

from __future__ import annotations

from typing import Any

from ..log import topics as lt

PlotPath = tuple[str, str]           # (message path, legend label)
TITLE_KEYS = ("foxglovePanelTitle", "lichtblickPanelTitle")
TITLES = {"3D!ctgplan": "scene (follows the vehicle)", "map!ctgplan": "map: fixes and the mission",
          "RosOut!ctgplan": "log: events, fallbacks, incursions, outcome"}

PLOTS: dict[str, tuple[str, list[PlotPath]]] = {
    "Plot!solve": ("solve time (s, wall)", [
        (f"{lt.TIMING}.solve_s", "all solves of the step"),
        (f"{lt.TIMING}.formulations.single_goal.solve_s", "single goal"),
        (f"{lt.TIMING}.formulations.contour.solve_s", "contour"),
        (f"{lt.TIMING}.formulations.terrain_fit.solve_s", "terrain fit"),
        (f"{lt.TIMING}.formulations.multi_waypoint.solve_s", "two waypoints")]),
    "Plot!speed": ("horizontal speed (ft/s)", [
        (f"{lt.TRUTH}.speed_h_fps", "flown (every sample)"),
        (f"{lt.STEP}.speed_bound_fps", "step's speed bound")]),
    "Plot!height": ("height and distance (ft)", [
        (f"{lt.TRUTH}.agl_ft", "AGL (every sample)"),
        (f"{lt.STEP}.distance_to_waypoint_ft", "to the waypoint")]),
    "Plot!accel": ("acceleration flown (ft/s^2)", [
        (f"{lt.TRUTH}.accel_h_fps2", "horizontal"),
        (f"{lt.TRUTH}.accel_z_fps2", "vertical")]),
    "Plot!push": ("the wind's push the plan carried (ft/s^2)", [
        (f"{lt.STEP}.disturbance_fps2[0]", "north"),
        (f"{lt.STEP}.disturbance_fps2[1]", "east")]),
    "Plot!status": ("solver status (0 optimal, 1 feasible, 2 infeasible, 3 none, 4 abnormal)", [
        (f"{lt.STEP}.status_code", "last solve of the step")]),
}


def _titled(config: dict[str, Any], title: str) -> dict[str, Any]:
    return {**config, **{k: title for k in TITLE_KEYS}}


def _plot(title: str, paths: list[PlotPath]) -> dict[str, Any]:
    return {**{k: title for k in TITLE_KEYS}, "paths": [{"value": v, "enabled": True, "timestampMethod": "receiveTime",
                                       "label": label} for v, label in paths],
            "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True,
            "legendDisplay": "floating", "isSynced": True, "xAxisVal": "timestamp",
            "sidebarDimension": 240}


def _three_d() -> dict[str, Any]:
    visible = {t: {"visible": True} for t in ("/scene", "/track", "/terrain", "/plan")}
    return {"followTf": "vehicle", "followMode": "follow-position",
            "cameraState": {"distance": 400, "perspective": True, "phi": 55, "thetaOffset": 30,
                            "target": [0, 0, 0], "targetOffset": [0, 0, 0],
                            "targetOrientation": [0, 0, 0, 1], "fovy": 45, "near": 0.5, "far": 20000},
            "scene": {"labelScaleFactor": 1},
            "topics": {**visible, "/ctg": {"visible": False, "colorMode": "colormap",
                                           "colorMap": "turbo"}},
            "transforms": {}, "layers": {"grid": {"layerId": "foxglove.Grid", "visible": True,
                                                  "frameId": "enu", "size": 2000, "divisions": 20}}}


def layout() -> dict[str, Any]:
    """The layout as a JSON-ready dict."""
    panels: dict[str, Any] = {
        "3D!ctgplan": _three_d(),
        "map!ctgplan": {"layer": "map", "zoomLevel": 15, "followTopic": lt.FIX, "disabledTopics": [],
                        "topicColors": {lt.FIX: "#ff8c00", "/geojson": "#3a7bd5"}},
        "RosOut!ctgplan": {"searchTerms": [], "minLogLevel": 1, "topicToRender": lt.LOG},
        **{pid: _plot(title, paths) for pid, (title, paths) in PLOTS.items()},
    }
    panels = {pid: _titled(cfg, TITLES[pid]) if pid in TITLES else cfg for pid, cfg in panels.items()}
    plots = {"first": {"first": "Plot!solve", "second": "Plot!speed", "direction": "column"},
             "second": {"first": "Plot!height",
                        "second": {"first": "Plot!accel",
                                   "second": {"first": "Plot!status", "second": "Plot!push",
                                              "direction": "column"},
                                   "direction": "column", "splitPercentage": 34},
                        "direction": "column", "splitPercentage": 40},
             "direction": "row"}
    right = {"first": "map!ctgplan",
             "second": {"first": plots, "second": "RosOut!ctgplan", "direction": "column",
                        "splitPercentage": 70},
             "direction": "column", "splitPercentage": 35}
    return {"configById": panels, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0},
            "layout": {"first": "3D!ctgplan", "second": right, "direction": "row",
                       "splitPercentage": 55}}
