"""The report's figures of one or several runs (``Figure()`` only, no pyplot state).

plan view (terrain, obstacles, pop-ups, waypoints, local waypoints, track),
profile (altitude, ground, AGL, contour bands, take-off and landing phases),
3-D view, speeds and accelerations against their limits and the step's
speed bound, solve times (per step by status, distribution by formulation,
model sizes), and a comparison of several runs.
"""

from __future__ import annotations

import numpy as np
from matplotlib.collections import PathCollection
from matplotlib.colors import LightSource
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ...missions.model import AddBuilding, AddNoFlyZone
from ...missions.outlines import outline_geometry
from ...terrain.dem import FlatTerrain
from ...terrain.obstacles import building_footprint, zone_footprint
from ..analysis.clearance import breaches
from ..analysis.run_data import RunView, wind_fps, wind_push
from ..analysis.timeline import BANDS, event_marks, first_planned, first_seen, phase_spans
from .shapes import MAX_LABELS, footprint_patch, footprint_path, label_point, rings

STATUS_COLOURS = {"optimal": "#2c7bb6", "feasible": "#fdae61", "fallback": "#d7191c"}


def _legend(ax, **kw) -> None:
    """A legend only where something is labelled (a log cut short may have nothing to draw)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kw)


def _timeline(ax, v: RunView, labels: bool = True) -> None:
    """The phases as bands and the events as marks (labelled on the axes that ask)."""
    seen: set[str] = set()
    for sp in phase_spans(v):
        ax.axvspan(sp.from_s, sp.until_s, color=BANDS[sp.name], alpha=0.45, lw=0,
                   label=sp.name if labels and sp.name not in seen else None)
        seen.add(sp.name)
    for k, (t, text) in enumerate(event_marks(v)):
        ax.axvline(t, color="#7b3294", lw=0.9, ls="-.", label="event" if labels and k == 0 else None)
        if labels:
            ax.annotate(text, (t, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -2),
                        textcoords="offset points", fontsize=6, color="#7b3294", rotation=90,
                        va="top", ha="left")


def _scale_bar(ax, b: tuple[float, float, float, float]) -> None:
    """A bar of a round length in ft, labelled in ft and m (lower left)."""
    span = (b[3] - b[2]) / 5.0
    length = float(10 ** np.floor(np.log10(span)))
    length *= 5 if span / length >= 5 else 2 if span / length >= 2 else 1
    x0, y0 = b[2] + 0.04 * (b[3] - b[2]), b[0] + 0.04 * (b[1] - b[0])
    ax.plot([x0, x0 + length], [y0, y0], color="black", lw=3, solid_capstyle="butt", zorder=7)
    ax.annotate(f"{length:g} ft ({length * 0.3048:.0f} m)", (x0 + length / 2, y0), xytext=(0, 4),
                textcoords="offset points", ha="center", fontsize=8, zorder=7)


def _bounds(v: RunView, pad_ft: float = 300.0) -> tuple[float, float, float, float]:
    pts = [v.x[:, :2]] if len(v.x) else []
    m = v.mission
    if m is not None:
        pts.append(np.array([[w.north_ft, w.east_ft] for w in m.waypoints]))
        pts.append(np.array([[m.start.north_ft, m.start.east_ft]]))
    p = np.vstack(pts) if pts else np.zeros((1, 2))
    return (p[:, 0].min() - pad_ft, p[:, 0].max() + pad_ft, p[:, 1].min() - pad_ft,
            p[:, 1].max() + pad_ft)


def _terrain(ax, v: RunView, b) -> None:
    if v.world is None or isinstance(v.world.terrain, FlatTerrain):
        return
    n = np.linspace(b[0], b[1], 220)
    e = np.linspace(b[2], b[3], 220)
    nn, ee = np.meshgrid(n, e, indexing="ij")
    z = v.world.terrain.height_ft(nn, ee, strict=False)
    if not np.isfinite(z).any():
        return
    zf = np.where(np.isfinite(z), z, np.nanmin(z))
    shade = LightSource(azdeg=315, altdeg=45).hillshade(zf, vert_exag=2.0, dx=n[1] - n[0],
                                                        dy=e[1] - e[0])
    ax.imshow(shade.T, origin="lower", extent=(b[2], b[3], b[0], b[1]), cmap="gray", alpha=0.5)
    cs = ax.contour(ee, nn, zf, levels=10, colors="#8c6d31", linewidths=0.5, alpha=0.7)
    ax.clabel(cs, fontsize=6, fmt="%.0f")


def _collection(ax, footprints: list, colour: str, alpha: float, width: float) -> None:
    if footprints:
        ax.add_collection(PathCollection([footprint_path(fp) for fp in footprints],
                                         facecolor=colour, edgecolor=colour, alpha=alpha,
                                         linewidths=width, transform=ax.transData), autolim=False)


def _obstacles(ax, v: RunView) -> None:
    m = v.mission
    if m is None:
        return
    popups = [(ev.at_s, ev.action) for ev in m.events
              if isinstance(ev.action, (AddBuilding, AddNoFlyZone))]
    label = len(m.buildings) + len(m.no_fly_zones) + len(popups) <= MAX_LABELS
    # one collection per kind: a city of thousands draws as two artists
    buildings = [building_footprint(b) for b in m.buildings]
    zones = [zone_footprint(z) for z in m.no_fly_zones]
    _collection(ax, buildings, "#636363", 0.8, 0.5)
    _collection(ax, zones, "#d7191c", 0.25, 1.0)
    if label:
        for name, fp in zip([b.name for b in m.buildings] + [z.name for z in m.no_fly_zones],
                            buildings + zones):
            ax.annotate(name, label_point(fp), fontsize=7, ha="center")
    if m.operating_area is not None:        # the geofence: everything outside is blocked
        ax.add_patch(footprint_patch(outline_geometry(m.operating_area), fill=False, ls=":",
                                     edgecolor="#7b3294", lw=1.5, label="operating area"))
    for at_s, a in popups:       # pop-ups, with their time of appearance
        is_b = isinstance(a, AddBuilding)
        item = a.building if isinstance(a, AddBuilding) else a.zone
        fp = building_footprint(a.building) if isinstance(a, AddBuilding) else zone_footprint(a.zone)
        colour = "#636363" if is_b else "#d7191c"
        ax.add_patch(footprint_patch(fp, fill=False, ls="--", edgecolor=colour, lw=1.5))
        ax.annotate(f"{item.name} @ {at_s:g} s", label_point(fp), fontsize=7, ha="center",
                    color="#252525" if is_b else colour)


def _sightings(ax, v: RunView) -> None:
    """With a sensor: where each building was first seen from (the vehicle's position then,
    joined to the building) and when; the sensor's range around the start."""
    s = v.mission.sensor if v.mission is not None else None
    seen = first_seen(v)
    if s is None or v.world is None or not len(v.x):
        return
    env, first = v.world.env, True
    for k, name in enumerate(env.names[:len(v.world.mission.buildings)]):
        at = label_point(env.footprints[k])
        if name in seen:
            i = min(int(np.searchsorted(v.t, seen[name])), len(v.t) - 1)
            ax.plot([v.x[i, 1], at[0]], [v.x[i, 0], at[1]], color="#7b3294", lw=0.8, ls=":", zorder=4,
                    label="first sighting" if first else None)
            first = False
            ax.annotate(f"seen {seen[name]:g} s", at, xytext=(0, -9), textcoords="offset points",
                        fontsize=6, ha="center", color="#7b3294")
        elif name not in s.known:
            ax.annotate("never seen", at, xytext=(0, -9), textcoords="offset points", fontsize=6,
                        ha="center", color="#7b3294")
    ax.add_patch(Circle((v.x[0, 1], v.x[0, 0]), s.range_ft, fill=False, ls="--", lw=0.8,
                        edgecolor="#7b3294", label=f"sensor range ({s.range_ft:g} ft)"))


def plan_view(v: RunView) -> Figure:
    fig = Figure(figsize=(9, 8))
    ax = fig.add_subplot()
    b = _bounds(v)
    _terrain(ax, v, b)
    _obstacles(ax, v)
    goals = np.array([s["goal_ft"] for s in v.steps if "goal_ft" in s])
    if len(goals):
        ax.scatter(goals[:, 1], goals[:, 0], s=4, color="#fdae61", label="local waypoints", zorder=3)
    if len(v.x):
        sc = ax.scatter(v.x[:, 1], v.x[:, 0], c=v.x[:, 2], s=2, cmap="viridis", zorder=4)
        fig.colorbar(sc, ax=ax, label="altitude (ft MSL)", shrink=0.8)
        ax.plot(v.x[0, 1], v.x[0, 0], "g^", ms=10, label="start", zorder=5)
        ax.plot(v.x[-1, 1], v.x[-1, 0], "ks", ms=8, label="end", zorder=5)
    marks = np.array([b["position_ft"] for b in breaches(v.summary)]).reshape(-1, 3)
    if len(marks):
        ax.scatter(marks[:, 1], marks[:, 0], s=90, marker="X", color="#d7191c", edgecolor="white",
                   label="clearance breach (deepest point)", zorder=6)
    _sightings(ax, v)
    if v.mission is not None:
        for w in v.mission.waypoints:
            ax.plot(w.east_ft, w.north_ft, "r*", ms=11, zorder=5)
            ax.annotate(f"{w.name} ({int(w.type)})", (w.east_ft, w.north_ft), xytext=(5, 5),
                        textcoords="offset points", fontsize=8, color="#b2182b")
    _scale_bar(ax, b)
    ax.set_xlim(b[2], b[3])
    ax.set_ylim(b[0], b[1])
    ax.set_aspect("equal")
    ax.set_xlabel("east (ft)")
    ax.set_ylabel("north (ft)")
    _legend(ax, loc="best", fontsize=7)
    ax.set_title(f"{v.name}: plan view")
    return fig


def profile(v: RunView) -> Figure:
    """Altitude over the ground on one MSL axis (the ground filled from the axis' floor), and
    below it, on its own axis from 0, the height above the ground with the contour bands."""
    fig = Figure(figsize=(10, 6.5))
    ax, agl = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    if len(v.x):
        ground = v.x[:, 2] - v.clear["terrain_ft"]
        finite = np.isfinite(ground)
        low = float(min(np.nanmin(ground[finite]) if finite.any() else 0.0, v.x[:, 2].min()))
        high = float(v.x[:, 2].max())
        floor = low - 0.05 * max(high - low, 100.0)
        ax.fill_between(v.t, floor, np.where(finite, ground, floor), color="#a6611a", alpha=0.4,
                        label="ground under the track (ft MSL)")
        ax.plot(v.t, v.x[:, 2], label="altitude (ft MSL)", color="#2c7bb6")
        ax.set_ylim(floor, high + 0.05 * max(high - low, 100.0))
        _timeline(ax, v)
        _timeline(agl, v, labels=False)
        agl.plot(v.t, v.clear["terrain_ft"], color="#5e3c99", lw=1.0, label="height above the ground")
        agl.set_ylim(bottom=min(0.0, float(np.nanmin(v.clear["terrain_ft"][finite])) if finite.any()
                                else 0.0))
        _contour_bands(agl, v)
    ax.set_ylabel("ft MSL")
    agl.set_ylabel("ft AGL")
    agl.set_xlabel("time (s)")
    _legend(ax, loc="upper left", fontsize=7)
    _legend(agl, loc="upper left", fontsize=7)
    ax.set_title(f"{v.name}: altitude profile")
    return fig


def _contour_bands(ax, v: RunView) -> None:
    m = v.mission
    if m is None:
        return
    contour = {w.name: w for w in m.waypoints if w.type.environment == "contour"}
    drawn = False
    for s in v.steps:
        w = contour.get(s.get("waypoint", ""))
        if w is not None and s["task"] == "contour":
            ax.fill_between([s["t_s"], s["t_s"] + 1], w.alt_ft - m.params.contour.margin_minus_ft,
                            w.alt_ft + m.params.contour.margin_plus_ft, color="#5e3c99", alpha=0.12, lw=0,
                            label=None if drawn else "contour band")
            drawn = True


def view_3d(v: RunView) -> Figure:
    fig = Figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    m = v.mission
    if v.world is not None and not isinstance(v.world.terrain, FlatTerrain):
        b = _bounds(v)
        nn, ee = np.meshgrid(np.linspace(b[0], b[1], 45), np.linspace(b[2], b[3], 45), indexing="ij")
        zz = v.world.terrain.height_ft(nn, ee, strict=False)
        ax.plot_surface(ee, nn, np.ma.masked_invalid(zz), cmap="terrain", alpha=0.35, lw=0)
    if m is not None and v.world is not None:
        tops = v.world.env.tops_ft
        for bld, top in zip(m.buildings, tops):
            base = top - bld.height_ft
            for c in rings(building_footprint(bld)):
                for z in (base, top):
                    ax.plot(c[:, 1], c[:, 0], z, color="#636363", lw=1)
                for p in c[:-1] if len(c) <= 12 else c[:-1:max(1, len(c) // 12)]:
                    ax.plot([p[1], p[1]], [p[0], p[0]], [base, top], color="#636363", lw=1)
        zmax = float(v.x[:, 2].max()) + 100 if len(v.x) else 500.0
        popups = [e.action.zone for e in m.events if isinstance(e.action, AddNoFlyZone)]
        for zone in (*m.no_fly_zones, *popups):
            for c in rings(zone_footprint(zone)):
                for h in (zmax - 500, zmax):
                    ax.plot(c[:, 1], c[:, 0], h, color="#d7191c", lw=0.8)
    if len(v.x):
        ax.plot(v.x[:, 1], v.x[:, 0], v.x[:, 2], color="#2c7bb6", lw=1.5)
    ax.set_xlabel("east (ft)")
    ax.set_ylabel("north (ft)")
    ax.set_zlabel("alt (ft MSL)")
    ax.set_title(f"{v.name}: 3-D view")
    return fig


def speeds(v: RunView) -> Figure:
    fig = Figure(figsize=(10, 10))
    axs = fig.subplots(4, 1, sharex=True)
    m = v.mission
    if len(v.x):
        vh = np.hypot(v.x[:, 3], v.x[:, 4])
        axs[0].plot(v.t, vh, label="horizontal speed", color="#2c7bb6")
        tw, w = wind_fps(v)
        if len(tw) == len(v.t) and np.any(w):      # the speed limit is an airspeed limit
            axs[0].plot(v.t, np.hypot(*(v.x[:, 3:5] - w).T), label="airspeed", color="#2c7bb6",
                        ls="--", lw=0.8)
        bt = [s["t_s"] + 1 for s in v.steps if "speed_bound_fps" in s]
        bv = [s["speed_bound_fps"] for s in v.steps if "speed_bound_fps" in s]
        axs[0].step(bt, bv, where="post", color="#fdae61", label="step's speed bound")
        axs[1].plot(v.t, v.x[:, 5], label="vertical speed", color="#1a9641")
        axs[2].plot(v.t, np.hypot(v.x[:, 6], v.x[:, 7]), label="horizontal accel", color="#2c7bb6")
        axs[2].plot(v.t, v.x[:, 8], label="vertical accel", color="#1a9641")
        if m is not None:
            veh = m.params.vehicle
            axs[0].axhline(veh.max_speed_h_fps, color="k", ls="--", lw=0.8, label="max")
            axs[0].axhline(veh.vlim_fps, color="grey", ls=":", lw=0.8, label="vlim (hover below)")
            hover = vh <= veh.vlim_fps
            axs[0].fill_between(v.t, 0, 1, where=hover, color="#e0e0e0", alpha=0.6,
                                transform=axs[0].get_xaxis_transform(), label="hover mode")
            for k, lim in enumerate((veh.min_speed_z_fps, veh.max_speed_z_fps)):
                axs[1].axhline(lim, color="k", ls="--", lw=0.8, label="limits" if k == 0 else None)
            axs[2].axhline(veh.max_accel_h_cruise_fps2, color="k", ls="--", lw=0.8, label="cruise accel limit")
            axs[2].axhline(veh.max_accel_h_hover_fps2, color="grey", ls=":", lw=0.8, label="hover accel limit")
    tw, push, ts, est = wind_push(v)
    for k, (name, colour) in enumerate((("north", "#2c7bb6"), ("east", "#d7191c"))):
        if len(tw):
            axs[3].plot(tw, push[:, k], color=colour, lw=0.8, alpha=0.6, label=f"wind's push, {name}")
        if len(ts):
            axs[3].step(ts, est[:, k], where="post", color=colour, lw=1.5,
                        label=f"the plan's estimate, {name}")
    for k, (ax, label) in enumerate(zip(axs, ("ft/s", "ft/s", "ft/s²", "ft/s²"))):
        _timeline(ax, v, labels=k == 0)
        ax.set_ylabel(label)
        _legend(ax, loc="upper right", fontsize=7)
    axs[-1].set_xlabel("time (s)")
    axs[0].set_title(f"{v.name}: speeds and accelerations against their limits, and the wind")
    return fig


def step_status(s: dict) -> str:
    if s.get("fallback"):
        return "fallback"
    return "optimal" if all(q["status"] == "optimal" for q in s["solves"]) else "feasible"


def solve_times(v: RunView) -> Figure:
    fig = Figure(figsize=(11, 8))
    a1, a2, a3 = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 2, 3), fig.add_subplot(2, 2, 4)
    t = np.array([s["t_s"] for s in v.steps])
    st = [step_status(s) for s in v.steps]
    for name, colour in STATUS_COLOURS.items():
        sel = np.array([x == name for x in st], bool)
        if sel.any():
            a1.scatter(t[sel], v.step_wall_s[sel] * 1000, s=6, color=colour,
                       label=f"{name} ({sel.sum()})")
    a1.set_yscale("log")
    _timeline(a1, v)
    a1.set_xlabel("time (s)")
    a1.set_ylabel("build + solve (ms)")
    _legend(a1, fontsize=7)
    a1.set_title(f"{v.name}: solve time per planning step")
    forms: dict[str, list[float]] = {}
    for s, w in zip(v.steps, v.step_wall_s):
        if s["solves"]:
            forms.setdefault("+".join(q["formulation"] for q in s["solves"]), []).append(w * 1000)
    if forms:
        a2.hist(list(forms.values()), bins=30, label=list(forms), stacked=True)
        _legend(a2, fontsize=7)
    a2.set_xlabel("ms")
    a2.set_title("distribution by formulation", fontsize=9)
    nv = [s["solves"][-1]["n_vars"] for s in v.steps if s["solves"]]
    nb = [s["solves"][-1]["n_binaries"] for s in v.steps if s["solves"]]
    ts = [s["t_s"] for s in v.steps if s["solves"]]
    a3.plot(ts, nv, label="variables")
    a3.plot(ts, nb, label="binaries")
    a3.set_xlabel("time (s)")
    _legend(a3, fontsize=7)
    a3.set_title("model size", fontsize=9)
    return fig


def planned_vs_flown(v: RunView) -> Figure:
    """Per axis, each step's first planned step against the truth at its time, and the
    difference: how well the plan's model predicts the vehicle."""
    fig = Figure(figsize=(10, 9))
    axs = fig.subplots(4, 1, sharex=True, gridspec_kw={"height_ratios": [2, 2, 2, 1.5]})
    t, planned, flown = first_planned(v)
    for k, (name, unit) in enumerate((("north", "ft"), ("east", "ft"), ("altitude", "ft MSL"))):
        ax = axs[k]
        _timeline(ax, v, labels=k == 0)
        if len(t):
            ax.plot(t, flown[:, k], color="#2c7bb6", lw=1.2, label="flown (truth)")
            ax.plot(t, planned[:, k], ".", color="#d7191c", ms=2.5, label="first planned step")
            axs[3].plot(t, planned[:, k] - flown[:, k], lw=0.9, label=f"{name}")
        ax.set_ylabel(f"{name} ({unit})")
        _legend(ax, loc="upper right", fontsize=7)
    axs[3].axhline(0, color="k", lw=0.6)
    axs[3].set_ylabel("planned - flown (ft)")
    axs[3].set_xlabel("time (s)")
    _legend(axs[3], loc="upper right", fontsize=7)
    axs[0].set_title(f"{v.name}: planned vs flown, the first planned step of each step")
    return fig


def comparison(views: list[RunView]) -> Figure:
    fig = Figure(figsize=(12, 5))
    a1, a2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for v in views:
        if len(v.x):
            a1.plot(v.x[:, 1], v.x[:, 0], lw=1.2, label=v.data.path.parent.name or v.name)
    if views and views[0].mission is not None:
        _obstacles(a1, views[0])
    a1.set_aspect("equal")
    _legend(a1, fontsize=7)
    a1.set_title("tracks")
    data = [v.step_wall_s * 1000 for v in views]
    a2.boxplot(data, tick_labels=[v.data.path.parent.name or v.name for v in views], showfliers=True)
    a2.set_yscale("log")
    a2.set_ylabel("build + solve per step (ms)")
    a2.set_title("solve times")
    return fig
