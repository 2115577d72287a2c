"""Figures of a CTG map: horizontal layers (thesis Fig. 2-3) and vertical slices (Fig. 2-4).

Colour is the time to the goal in seconds (darker = closer, as the thesis's
lighter-is-lower grey scale inverted into a perceptual colour map), with
iso-time contours. Blocked points are light grey, points that cannot reach
the goal are dark red. Obstacles that reach a layer are filled; those the
layer passes over are dashed outlines. Uses ``matplotlib.figure.Figure``
only (no pyplot state), so it is safe in batch runs.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib
import numpy as np
import shapely
from matplotlib.collections import PathCollection
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ...terrain.ctg import CtgMap
from ..files.outputs import write_bytes
from .shapes import MAX_LABELS, footprint_path, label_point

_CMAP = "viridis"
_UNREACHABLE = ListedColormap(["#7f0000"])


def pick_indices(values: np.ndarray, wanted: list[float] | None, count: int) -> list[int]:
    """Indices of ``values`` nearest to each wanted value, or ``count`` spread evenly."""
    if wanted:
        return sorted({int(np.argmin(np.abs(values - w))) for w in wanted})
    return sorted({int(round(x)) for x in np.linspace(0, len(values) - 1, min(count, len(values)))})


def _grid_shape(n: int) -> tuple[int, int]:
    cols = min(n, 2 if n <= 4 else 3)
    return int(np.ceil(n / cols)), cols


def _finite_range(costs: np.ndarray) -> tuple[float, float]:
    ok = np.isfinite(costs)
    return (0.0, float(costs[ok].max())) if ok.any() else (0.0, 1.0)


def _draw_cost(ax, img: np.ndarray, extent, vmax: float):
    shown = np.ma.masked_invalid(np.where(np.isinf(img), np.nan, img))
    cmap = matplotlib.colormaps[_CMAP].with_extremes(bad="#d9d9d9")
    im = ax.imshow(shown, origin="lower", extent=extent, cmap=cmap, vmin=0, vmax=vmax,
                   interpolation="nearest", aspect="equal")
    unreachable = np.isinf(img)
    if unreachable.any():
        ax.imshow(np.ma.masked_where(~unreachable, unreachable), origin="lower", extent=extent,
                  cmap=_UNREACHABLE, interpolation="nearest", aspect=im.axes.get_aspect())
    finite = np.where(np.isfinite(img), img, np.nan)
    if np.isfinite(finite).sum() > 4 and vmax > 0:
        ny, nx = img.shape
        xs = np.linspace(extent[0], extent[1], nx)
        ys = np.linspace(extent[2], extent[3], ny)
        step = max(1.0, float(np.round(vmax / 8)))
        ax.contour(xs, ys, finite, levels=np.arange(step, vmax, step), colors="white",
                   linewidths=0.5, alpha=0.7)
    return im


def _extent_plan(ctg: CtgMap):
    w = ctg.decomposition.window
    f = w.fine_ft
    return [w.east_ft[0] - f / 2, w.east_ft[-1] + f / 2, w.north_ft[0] - f / 2, w.north_ft[-1] + f / 2]


def horizontal_figure(ctg: CtgMap, costs: np.ndarray, from_ft: np.ndarray, title: str,
                      z_ft: list[float] | None = None, count: int = 4) -> Figure:
    """Several horizontal layers of the map (thesis Fig. 2-3)."""
    w = ctg.decomposition.window
    layers = pick_indices(w.z_ft, z_ft, count)
    rows, cols = _grid_shape(len(layers))
    fig, axes = _panels(5.2 * cols, 4.8 * rows, rows, cols)
    vmax = _finite_range(costs)[1]
    paths = [footprint_path(fp) for fp in ctg.env.footprints]
    im = None
    for ax, k in zip(axes, layers):
        im = _draw_cost(ax, costs[k], _extent_plan(ctg), vmax)
        _draw_obstacles_plan(ax, ctg, w.z_ft[k], paths)
        ax.plot(ctg.goal_ft[1], ctg.goal_ft[0], marker="*", ms=14, color="gold", mec="black")
        ax.plot(from_ft[1], from_ft[0], marker="o", ms=8, color="white", mec="black")
        ext = _extent_plan(ctg)
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
        ax.set_title(f"z = {w.z_ft[k]:.0f} ft MSL")
        ax.set_xlabel("east (ft)")
        ax.set_ylabel("north (ft)")
    return _finish(fig, axes, len(layers), im, title)


# margins of the panels, inches: a fixed layout draws in half the time of matplotlib's
# constrained one (which lays the figure out again on every draw)
_LEFT_IN, _RIGHT_IN, _TOP_IN, _BOTTOM_IN, _GAP_H_IN, _GAP_W_IN = 0.8, 1.25, 0.8, 0.55, 0.8, 0.85


def _panels(width_in: float, height_in: float, rows: int, cols: int) -> tuple[Figure, np.ndarray]:
    """A figure of ``rows`` x ``cols`` panels with room for their titles and labels, a
    suptitle and a colour bar at the right."""
    fig = Figure(figsize=(width_in, height_in))
    panel_w = (width_in - _LEFT_IN - _RIGHT_IN - (cols - 1) * _GAP_W_IN) / cols
    panel_h = (height_in - _TOP_IN - _BOTTOM_IN - (rows - 1) * _GAP_H_IN) / rows
    grid = {"left": _LEFT_IN / width_in, "right": 1 - _RIGHT_IN / width_in,
            "bottom": _BOTTOM_IN / height_in, "top": 1 - _TOP_IN / height_in,
            "wspace": _GAP_W_IN / panel_w, "hspace": _GAP_H_IN / panel_h}
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False, gridspec_kw=grid)).ravel()
    return fig, axes


def _finish(fig: Figure, axes, used: int, im, title: str) -> Figure:
    """Hide the unused panels, add the shared colour bar (seconds) and the title."""
    for ax in axes[used:]:
        ax.set_visible(False)
    if im is not None:
        w, h = fig.get_size_inches()
        cax = fig.add_axes((1 - (_RIGHT_IN - 0.25) / w, 0.2, 0.18 / w, 0.6))
        fig.colorbar(im, cax=cax, label="time to goal (s)")
    fig.suptitle(title)
    return fig


def _draw_obstacles_plan(ax, ctg: CtgMap, z: float, paths: list) -> None:
    """The footprints at altitude ``z``: one collection per style (zones; buildings reaching
    ``z``, filled; lower ones, dashed), so a city of thousands draws as three artists
    (``paths``: every footprint's, made once for all the panels)."""
    env = ctg.env
    label = len(env.footprints) <= MAX_LABELS
    tops = np.asarray(env.tops_ft, float)
    zone, reaches = ~np.isfinite(tops), z <= tops
    styles = ((zone, {"facecolor": "none", "edgecolor": "red", "linestyle": "-"}),
              (reaches & ~zone, {"facecolor": "#404040", "edgecolor": "black", "linestyle": "-"}),
              (~reaches & ~zone, {"facecolor": "none", "edgecolor": "black", "linestyle": "--"}))
    for sel, style in styles:
        chosen = [paths[k] for k in np.flatnonzero(sel)]
        if chosen:
            ax.add_collection(PathCollection(chosen, linewidths=1.2, alpha=0.9,
                                             transform=ax.transData, **style), autolim=False)
    if label:
        for fp, name, r, zn in zip(env.footprints, env.names, reaches, zone):
            ax.annotate(name, label_point(fp), color="white" if r and not zn else "black",
                        fontsize=7, ha="center", va="center")


def vertical_figure(ctg: CtgMap, costs: np.ndarray, title: str,
                    north_ft: list[float] | None = None, count: int = 6) -> Figure:
    """Several vertical slices at constant north (thesis Fig. 2-4)."""
    dec = ctg.decomposition
    w = dec.window
    rows_idx = pick_indices(w.north_ft, north_ft, count)
    rows, cols = _grid_shape(len(rows_idx))
    fig, axes = _panels(6.0 * cols, 2.8 * rows, rows, cols)
    vmax = _finite_range(costs)[1]
    dz = (w.z_ft[1] - w.z_ft[0]) if len(w.z_ft) > 1 else 10.0
    im = None
    for ax, i in zip(axes, rows_idx):
        f = w.fine_ft
        extent = [w.east_ft[0] - f / 2, w.east_ft[-1] + f / 2, w.z_ft[0] - dz / 2, w.z_ft[-1] + dz / 2]
        im = _draw_cost(ax, costs[:, i, :], extent, vmax)
        ax.set_aspect("auto")
        ax.plot(w.east_ft, dec.ground_ft[i], color="saddlebrown", linewidth=1.5)
        _draw_obstacles_section(ax, ctg, float(w.north_ft[i]), extent)
        ax.set_xlim(extent[0], extent[1])
        ax.set_ylim(min(extent[2], float(np.nanmin(dec.ground_ft[i], initial=extent[2]))), extent[3])
        ax.set_title(f"north = {w.north_ft[i]:.0f} ft")
        ax.set_xlabel("east (ft)")
        ax.set_ylabel("z (ft MSL)")
    return _finish(fig, axes, len(rows_idx), im, title)


def _draw_obstacles_section(ax, ctg: CtgMap, north: float, extent) -> None:
    env = ctg.env
    line = shapely.LineString([(north, extent[0] - 1e6), (north, extent[1] + 1e6)])
    for fp, top, _name in zip(env.footprints, env.tops_ft, env.names):
        cut = fp.intersection(line)
        t = top if np.isfinite(top) else extent[3] + 1e6
        base = extent[2] - 1e6
        for piece in getattr(cut, "geoms", [cut]):     # a non-convex outline cuts in pieces
            if piece.is_empty or piece.length <= 0:
                continue
            e = np.asarray(piece.bounds)[[1, 3]]
            ax.add_patch(Rectangle((e[0], base), e[1] - e[0], t - base, fill=np.isfinite(top),
                                   facecolor="#404040",
                                   edgecolor="red" if not np.isfinite(top) else "black",
                                   hatch=None if np.isfinite(top) else "//", linewidth=1.0))


def save(fig: Figure, path: Path, dpi: int = 110) -> Path:
    """Render ``fig`` as PNG and write it whole to ``path`` (a new file, renamed into place)."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png")
    return write_bytes(path, buf.getvalue())
