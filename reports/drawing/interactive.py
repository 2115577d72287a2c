"""The report's interactive plots (bokeh, resources inline: the page needs no network).

One bokeh layout per run: the plan view (obstacles, waypoints, the track with
time, position, latitude/longitude, altitude and speed on hover; a scale bar
and a north arrow) and, on one linked time axis (pan or zoom one, all
follow), the altitude over the ground, the height above it, the speeds and
accelerations against their limits and the step's speed bound, the first
planned step against the flown state, the solve time of every step by status,
and the clearances; every time plot with the phases as bands and the events as
marks. As in Flight Review, bokeh; the
static PNGs stay beside the page for CI artifacts.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from bokeh.layouts import column
from bokeh.models import ColumnDataSource, HoverTool, Range1d
from bokeh.models.annotations.arrows import Arrow, NormalHead
from bokeh.models.annotations.geometry import BoxAnnotation, Span
from bokeh.models.annotations.labels import Label
from bokeh.plotting import figure

from ...missions.model import AddBuilding, AddNoFlyZone
from ...missions.outlines import outline_geometry
from ...terrain.obstacles import building_footprint, zone_footprint
from ..analysis.clearance import breaches
from ..analysis.run_data import RunView
from ..analysis.timeline import BANDS, event_marks, first_planned, phase_spans
from .report_figures import STATUS_COLOURS, step_status
from .shapes import parts

TOOLS = "pan,wheel_zoom,box_zoom,reset,save"
MAX_POINTS = 20_000          # samples per series at most (a long flight is decimated evenly)


def _legend(p, location: str) -> None:
    """Clickable legends, where the plot has one (a short log may have nothing to label)."""
    if len(p.legend):
        p.legend.click_policy = "hide"
        p.legend.location = location


def _every(n: int) -> slice:
    return slice(None, None, max(1, int(np.ceil(n / MAX_POINTS))))


def _polygons(geoms) -> tuple[list, list]:
    """bokeh multi_polygons coordinates (east, north) of footprints, holes kept."""
    xs, ys = [], []
    for g in geoms:
        px, py = [], []
        for p in parts(g):
            ringset = [np.asarray(p.exterior.coords)] + [np.asarray(r.coords) for r in p.interiors]
            px.append([r[:, 1] for r in ringset])
            py.append([r[:, 0] for r in ringset])
        xs.append(px)
        ys.append(py)
    return xs, ys


def _popups(v: RunView) -> tuple[list, list[str]]:
    """Footprints and labels of the buildings and zones that events add."""
    geoms, names = [], []
    for e in v.mission.events if v.mission is not None else ():
        if isinstance(e.action, AddBuilding):
            geoms.append(building_footprint(e.action.building))
            names.append(f"{e.action.building.name} at {e.at_s:g} s")
        elif isinstance(e.action, AddNoFlyZone):
            geoms.append(zone_footprint(e.action.zone))
            names.append(f"{e.action.zone.name} at {e.at_s:g} s")
    return geoms, names


def _obstacles(p, v: RunView) -> None:
    m = v.mission
    if m is None:
        return
    popups, popup_names = _popups(v)
    for geoms, names, colour, alpha, label in (
            ([building_footprint(b) for b in m.buildings], [b.name for b in m.buildings], "#636363",
             0.6, "buildings"),
            ([zone_footprint(z) for z in m.no_fly_zones], [z.name for z in m.no_fly_zones], "#d7191c",
             0.25, "no-fly zones"),
            (popups, popup_names, "#e66101", 0.2, "pop-ups")):
        if not geoms:
            continue
        xs, ys = _polygons(geoms)
        src = ColumnDataSource({"xs": xs, "ys": ys, "name": names})
        r = p.multi_polygons("xs", "ys", source=src, fill_color=colour, fill_alpha=alpha,
                             line_color=colour, legend_label=label)
        p.add_tools(HoverTool(renderers=[r], tooltips=[("obstacle", "@name")]))
    if m.operating_area is not None:
        for poly in parts(outline_geometry(m.operating_area)):
            c = np.asarray(poly.exterior.coords)
            p.line(c[:, 1], c[:, 0], line_dash="dotted", color="#1a9641", legend_label="operating area")


def plan_view(v: RunView) -> Any:
    p = figure(title=f"{v.name}: plan view (drag to pan, wheel to zoom)", tools=TOOLS,
               active_scroll="wheel_zoom", match_aspect=True, sizing_mode="stretch_width",
               height=560, x_axis_label="east (ft)", y_axis_label="north (ft)", name="plan")
    _obstacles(p, v)
    if len(v.x):
        k = _every(len(v.x))
        x, t = v.x[k], v.t[k]
        data = {"east": x[:, 1], "north": x[:, 0], "alt": x[:, 2], "t": t,
                "speed": np.hypot(x[:, 3], x[:, 4]), "phase": v.phase[k]}
        if v.mission is not None:
            lat, lon = v.mission.frame.to_geodetic(x[:, 0], x[:, 1])
            data |= {"lat": np.asarray(lat, float), "lon": np.asarray(lon, float)}
        src = ColumnDataSource(data)
        p.line("east", "north", source=src, color="#2c7bb6", line_width=2, legend_label="flown track")
        dots = p.scatter("east", "north", source=src, size=3, color="#2c7bb6", alpha=0.0,
                         hover_alpha=1.0, hover_color="#d7191c")
        tips = [("t", "@t{0.0} s"), ("north, east", "@north{0}, @east{0} ft"), ("alt", "@alt{0} ft MSL"),
                ("speed", "@speed{0.0} ft/s"), ("phase", "@phase")]
        if "lat" in data:
            tips.insert(2, ("lat, lon", "@lat{0.000000}, @lon{0.000000}"))
        p.add_tools(HoverTool(renderers=[dots], tooltips=tips))
        p.scatter([x[0, 1]], [x[0, 0]], marker="triangle", size=12, color="#1a9641", legend_label="start")
    found = breaches(v.summary)
    if found:
        src = ColumnDataSource({"east": [b["position_ft"][1] for b in found],
                                "north": [b["position_ft"][0] for b in found],
                                "what": [f"{b['class']}: {b['deepest_ft']:.1f} ft below {b['required_ft']:.0f} ft, "
                                         f"t {b['from_s']:.1f}-{b['until_s']:.1f} s" for b in found]})
        r = p.scatter("east", "north", source=src, marker="x", size=16, line_width=3, color="#d7191c",
                      legend_label="clearance breach")
        p.add_tools(HoverTool(renderers=[r], tooltips=[("breach", "@what")]))
    if v.mission is not None:
        wps = v.mission.waypoints
        src = ColumnDataSource({"east": [w.east_ft for w in wps], "north": [w.north_ft for w in wps],
                                "name": [f"{w.name} ({int(w.type)})" for w in wps]})
        r = p.scatter("east", "north", source=src, marker="star", size=14, color="#b2182b",
                      legend_label="waypoints")
        p.text("east", "north", text="name", source=src, x_offset=6, y_offset=-6, text_font_size="9pt",
               text_color="#b2182b")
        p.add_tools(HoverTool(renderers=[r], tooltips=[("waypoint", "@name")]))
    _scale_bar(p, v)
    p.add_layout(Arrow(end=NormalHead(size=10), x_start=40, y_start=40, x_end=40, y_end=90,
                       start_units="screen", end_units="screen"))
    p.add_layout(Label(x=34, y=94, x_units="screen", y_units="screen", text="N", text_font_style="bold"))
    _legend(p, "top_right")
    return p


def _scale_bar(p, v: RunView) -> None:
    """A bar of a round length in ft at the lower left of the flown area, labelled in ft and m
    (bokeh's ScaleBar speaks imperial units as furlongs and miles)."""
    if not len(v.x):
        return
    e0, e1 = float(v.x[:, 1].min()), float(v.x[:, 1].max())
    n0 = float(v.x[:, 0].min())
    span = max((e1 - e0) / 5.0, 10.0)
    length = float(10 ** np.floor(np.log10(span)))
    length *= 5 if span / length >= 5 else 2 if span / length >= 2 else 1
    p.line([e0, e0 + length], [n0, n0], line_width=4, color="black", legend_label="scale")
    p.add_layout(Label(x=e0, y=n0, text=f"{length:g} ft ({length * 0.3048:.0f} m)", y_offset=6,
                       text_font_size="9pt"))


def _timeline(p, v: RunView) -> None:
    """The phases as bands and the events as labelled marks, on a time plot."""
    for sp in phase_spans(v):
        p.add_layout(BoxAnnotation(left=sp.from_s, right=sp.until_s, fill_color=BANDS[sp.name],
                                   fill_alpha=0.35, level="underlay"))
    for t, text in event_marks(v):
        p.add_layout(Span(location=t, dimension="height", line_color="#7b3294", line_dash="dashdot"))
        p.add_layout(Label(x=t, y=4, y_units="screen", text=text, angle=1.5708, x_offset=-3,
                           text_font_size="7pt", text_color="#7b3294", text_align="left"))


def _time_figure(title: str, y_label: str, x_range, name: str, height: int = 230):
    return figure(title=title, tools=TOOLS, active_scroll="wheel_zoom", x_range=x_range, height=height,
                  sizing_mode="stretch_width", x_axis_label="time (s)", y_axis_label=y_label, name=name)


def _series(v: RunView) -> ColumnDataSource:
    k = _every(len(v.x))
    x, agl = v.x[k], v.clear["terrain_ft"][k]
    agl = np.where(np.isfinite(agl), agl, np.nan)
    return ColumnDataSource({"t": v.t[k], "alt": x[:, 2], "ground": x[:, 2] - agl, "agl": agl,
                             "vh": np.hypot(x[:, 3], x[:, 4]), "vz": x[:, 5],
                             "ah": np.hypot(x[:, 6], x[:, 7]), "az": x[:, 8],
                             "building": np.where(np.isfinite(v.clear["building_ft"][k]),
                                                  v.clear["building_ft"][k], np.nan),
                             "zone": np.where(np.isfinite(v.clear["zone_ft"][k]), v.clear["zone_ft"][k],
                                              np.nan)})


def _limit(p, value: float, label: str, t: tuple[float, float], dash: str = "dashed") -> None:
    """A limit as a line over the flight (drawn, so its legend entry has its swatch)."""
    p.line(list(t), [value, value], line_dash=dash, color="black", line_width=1, legend_label=label)


def time_plots(v: RunView) -> list[Any]:
    if not len(v.t):
        return []
    xr = Range1d(start=float(v.t[0]), end=float(v.t[-1]), name="time")
    src = _series(v)
    hover = HoverTool(mode="vline", tooltips=[("t", "@t{0.0} s"), ("alt", "@alt{0} ft MSL"),
                                              ("ground", "@ground{0} ft MSL"), ("AGL", "@agl{0.0} ft")])
    alt = _time_figure("altitude over the ground (ft MSL)", "ft MSL", xr, "altitude", 260)
    floor = float(np.nanmin([np.nanmin(src.data["ground"]), np.nanmin(src.data["alt"])])) - 50.0
    alt.varea("t", y1=floor, y2="ground", source=src, fill_color="#a6611a", fill_alpha=0.4,
              legend_label="ground under the track")
    alt.line("t", "alt", source=src, color="#2c7bb6", line_width=2, legend_label="altitude")
    alt.add_tools(hover)
    agl = _time_figure("height above the ground (ft)", "ft AGL", xr, "agl", 200)
    agl.line("t", "agl", source=src, color="#5e3c99", legend_label="AGL")
    agl.add_tools(HoverTool(mode="vline", tooltips=[("t", "@t{0.0} s"), ("AGL", "@agl{0.0} ft")]))
    sp = _time_figure("horizontal speed (ft/s)", "ft/s", xr, "speed")
    sp.line("t", "vh", source=src, color="#2c7bb6", legend_label="flown")
    bounds = [(s["t_s"] + 1, s["speed_bound_fps"]) for s in v.steps if "speed_bound_fps" in s]
    if bounds:
        bt, bv = zip(*bounds)
        sp.step(list(bt), list(bv), mode="after", color="#fdae61", legend_label="step's speed bound")
    sp.add_tools(HoverTool(mode="vline", tooltips=[("t", "@t{0.0} s"), ("speed", "@vh{0.0} ft/s")]))
    vz = _time_figure("vertical speed (ft/s, up)", "ft/s", xr, "vertical_speed", 200)
    vz.line("t", "vz", source=src, color="#1a9641", legend_label="flown")
    acc = _time_figure("accelerations (ft/s²)", "ft/s²", xr, "accelerations")
    acc.line("t", "ah", source=src, color="#2c7bb6", legend_label="horizontal")
    acc.line("t", "az", source=src, color="#1a9641", legend_label="vertical")
    if v.mission is not None:
        veh, span = v.mission.params.vehicle, (float(v.t[0]), float(v.t[-1]))
        _limit(sp, veh.max_speed_h_fps, "max", span)
        _limit(sp, veh.vlim_fps, "vlim (hover below)", span, "dotted")
        for lim in (veh.min_speed_z_fps, veh.max_speed_z_fps):
            _limit(vz, lim, "limits", span)
        _limit(acc, veh.max_accel_h_cruise_fps2, "cruise accel limit", span)
        _limit(acc, veh.max_accel_h_hover_fps2, "hover accel limit", span, "dotted")
    out = [alt, agl, sp, vz, acc, _planned_vs_flown(v, xr), _solve_times(v, xr), _clearances(src, xr, v.summary)]
    for p in out:
        _timeline(p, v)
        _legend(p, "top_left")
    return out


def _planned_vs_flown(v: RunView, xr) -> Any:
    p = _time_figure("first planned step minus flown (ft)", "ft", xr, "planned_vs_flown", 200)
    t, planned, flown = first_planned(v)
    for k, (name, colour) in enumerate((("north", "#2c7bb6"), ("east", "#d7191c"), ("altitude", "#1a9641"))):
        if len(t):
            p.line(t, planned[:, k] - flown[:, k], color=colour, legend_label=name)
    return p


def _solve_times(v: RunView, xr) -> Any:
    p = _time_figure("solve time of each step (ms, wall)", "ms", xr, "solve_times")
    data: dict[str, list] = {"t": [], "ms": [], "status": [], "forms": [], "objective": [], "colour": []}
    for s, w in zip(v.steps, v.step_wall_s):
        if not s["solves"]:
            continue
        st = step_status(s)
        data["t"].append(s["t_s"])
        data["ms"].append(float(w) * 1000)
        data["status"].append(st)
        data["forms"].append("+".join(q["formulation"] for q in s["solves"]))
        data["objective"].append(s.get("objective", float("nan")))
        data["colour"].append(STATUS_COLOURS[st])
    src = ColumnDataSource(data)
    r = p.scatter("t", "ms", source=src, color="colour", size=5, legend_field="status")
    p.add_tools(HoverTool(renderers=[r], tooltips=[("t", "@t{0} s"), ("solve", "@ms{0.0} ms"),
                                                   ("status", "@status"), ("formulations", "@forms"),
                                                   ("objective", "@objective{0.000e}")]))
    return p


def _clearances(src: ColumnDataSource, xr, summary: dict | None = None) -> Any:
    p = _time_figure("clearances (ft)", "ft", xr, "clearances", 200)
    if np.isfinite(src.data["building"]).any():
        p.line("t", "building", source=src, color="#636363", legend_label="nearest building")
    if np.isfinite(src.data["zone"]).any():
        p.line("t", "zone", source=src, color="#d7191c", legend_label="nearest no-fly zone")
    p.line("t", "agl", source=src, color="#5e3c99", alpha=0.5, legend_label="AGL")
    need = ((summary or {}).get("clearance") or {}).get("buildings") or {}
    if need.get("required_ft") is not None:
        p.add_layout(Span(location=need["required_ft"], dimension="width", line_color="#636363",
                          line_dash="dashed"))       # the required clearance (buildings, zones)
    found = breaches(summary)
    for b in found:                    # the time below the clearance, shaded
        p.add_layout(BoxAnnotation(left=b["from_s"], right=max(b["until_s"], b["from_s"] + 0.1),
                                   fill_color="#d7191c", fill_alpha=0.25))
    if found:
        p.scatter([b["at_s"] for b in found], [b["required_ft"] - b["deepest_ft"] for b in found],
                  marker="x", size=12, line_width=2, color="#d7191c", legend_label="clearance breach")
    return p


def run_layout(v: RunView) -> Any:
    """The run's interactive plots, one column (the time plots share one x range)."""
    return column([plan_view(v), *time_plots(v)], sizing_mode="stretch_width", name=f"run:{v.name}")
