"""Environment decomposition (thesis §2.2, §4.3.2): the window and its nodes.

The window of operation is a box around two points (the current position or
waypoint and the goal waypoint) with a margin, snapped outward to multiples of
the coarse spacing. It is cut into a fine lattice of spacing
``spacing_ft / refine`` and ``n_layers`` horizontal layers. A lattice point is
a node when it is free and either lies on the coarse lattice (open space) or
is near an obstacle (the finer cells the thesis uses around obstacles), so
the node spacing is ``spacing_ft`` in the open and ``spacing_ft / refine``
next to buildings and no-fly zones. Near nodes also get the lower reference
speed (§2.3).

Arrays are indexed ``[layer, i_north, j_east]``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import shapely
from affine import Affine
from numpy.typing import NDArray
from rasterio import features

from ..missions.errors import WindowTooLargeError
from ..missions.params import CtgParams, CtgProfile
from .obstacles import Environment

_BIG_FT = 1.0e30  # stands for the infinite top of a no-fly zone in rasters


@dataclass(frozen=True)
class Window:
    """A fine lattice: point (i, j) is at north0 + i*fine, east0 + j*fine; layers at z_ft."""

    north0_ft: float
    east0_ft: float
    fine_ft: float
    refine: int
    ni: int
    nj: int
    z_ft: NDArray

    @property
    def coarse_ft(self) -> float:
        return self.fine_ft * self.refine

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.z_ft), self.ni, self.nj)

    @property
    def north_ft(self) -> NDArray:
        return self.north0_ft + self.fine_ft * np.arange(self.ni)

    @property
    def east_ft(self) -> NDArray:
        return self.east0_ft + self.fine_ft * np.arange(self.nj)

    @property
    def area_ft2(self) -> float:
        return (self.ni - 1) * (self.nj - 1) * self.fine_ft ** 2

    def raster_transform(self) -> Affine:
        """Pixel (col = j, row = i) corners -> (east, north): rows run northward."""
        f = self.fine_ft
        return Affine(f, 0.0, self.east0_ft - f / 2, 0.0, f, self.north0_ft - f / 2)


def horizontal_window(a_ft: NDArray, b_ft: NDArray, profile: CtgProfile, ctg: CtgParams,
                      layers: int | None = None) -> Window:
    """The window around points ``a`` and ``b`` (north, east, ...), without layers yet.

    Raises :class:`WindowTooLargeError` when it exceeds ``max_window_area_ft2``
    or ``max_nodes`` lattice points.
    """
    c = profile.spacing_ft
    lo = np.floor((np.minimum(a_ft[:2], b_ft[:2]) - profile.margin_ft) / c) * c
    hi = np.ceil((np.maximum(a_ft[:2], b_ft[:2]) + profile.margin_ft) / c) * c
    hi = np.maximum(hi, lo + c)
    fine = c / profile.refine
    ni, nj = (np.rint((hi - lo) / fine).astype(int) + 1).tolist()
    win = Window(float(lo[0]), float(lo[1]), fine, profile.refine, ni, nj, np.zeros(0))
    n_layers = layers if layers is not None else profile.n_layers
    points = ni * nj * n_layers
    side = f"{(hi - lo)[0]:.0f} ft x {(hi - lo)[1]:.0f} ft"
    if win.area_ft2 > ctg.max_window_area_ft2:
        raise WindowTooLargeError(
            f"CTG window {side} ({win.area_ft2:.3g} ft^2) exceeds the maximum of "
            f"{ctg.max_window_area_ft2:.3g} ft^2 (planner.ctg.max_window_area_ft2); add a "
            "waypoint between the two points or raise the limit")
    if points > ctg.max_nodes:
        raise WindowTooLargeError(
            f"CTG window {side} at {fine:g} ft with {n_layers} layers has {points} lattice "
            f"points, more than planner.ctg.max_nodes = {ctg.max_nodes}; use a coarser "
            "spacing, a smaller margin or fewer layers")
    return win


def layer_altitudes(za_ft: float, zb_ft: float, ground_min_ft: float, profile: CtgProfile,
                    ctg: CtgParams) -> NDArray:
    """``n_layers`` altitudes from just above the ground to above both end points."""
    lowest = ground_min_ft + ctg.terrain_clearance_ft
    z_lo = max(lowest, min(za_ft, zb_ft) - profile.vertical_margin_ft)
    z_hi = max(z_lo, max(za_ft, zb_ft) + profile.vertical_margin_ft)
    if profile.n_layers == 1:
        return np.array([max(zb_ft, lowest)])
    return np.linspace(z_lo, z_hi, profile.n_layers)


@dataclass(frozen=True)
class Decomposition:
    """The nodes of a window: which lattice points are free, near and active."""

    window: Window
    ground_ft: NDArray        # (ni, nj), NaN where unknown
    free: NDArray             # (nl, ni, nj) bool
    near: NDArray             # (nl, ni, nj) bool
    active: NDArray           # (nl, ni, nj) bool: the nodes
    clearance_ft: float       # obstacle inflation actually used

    @property
    def coarse_pos(self) -> NDArray:
        r = self.window.refine
        i, j = np.arange(self.window.ni), np.arange(self.window.nj)
        return ((i % r) == 0)[:, None] & ((j % r) == 0)[None, :]

    def positions(self, idx: NDArray) -> NDArray:
        """(K, 3) lattice indices [layer, i, j] -> (K, 3) points (north, east, alt)."""
        w = self.window
        return np.column_stack([w.north0_ft + w.fine_ft * idx[:, 1],
                                w.east0_ft + w.fine_ft * idx[:, 2], w.z_ft[idx[:, 0]]])


def arc_clearance_ft(window: Window, ctg: CtgParams) -> float:
    """Obstacle inflation large enough that no arc between free nodes enters an obstacle.

    Every point of an arc of length L is within L/2 of one of its ends, so
    inflating by half the longest fine arc keeps arcs out of the (uninflated)
    buildings and no-fly zones; coarse arcs are checked at every fine point.
    """
    dz = float(np.max(np.diff(window.z_ft))) if len(window.z_ft) > 1 else 0.0
    return max(ctg.clearance_ft, 0.5 * float(np.sqrt(2 * window.fine_ft ** 2 + dz ** 2)))


def top_raster(env: Environment, window: Window, buffer_ft: float, mitre: bool) -> NDArray:
    """(ni, nj) highest obstacle top over each lattice point of footprints grown by ``buffer_ft``.

    -inf where no obstacle covers the point; no-fly zones count as infinitely high.
    """
    if not env.footprints:
        return np.full((window.ni, window.nj), -np.inf)
    grown = (env.inflated(buffer_ft) if mitre
             else [shapely.buffer(f, buffer_ft) if buffer_ft > 0 else f for f in env.footprints])
    order = np.argsort(env.tops_ft, kind="stable")    # later shapes overwrite: highest wins
    # (east, north) for the raster, as GeoJSON mappings (rasterio's own conversion of
    # shapely geometries is Python per coordinate: seconds for a city of thousands)
    flipped = shapely.transform(np.asarray(grown, dtype=object)[order], lambda c: c[:, ::-1])
    shapes = [(json.loads(g), float(min(top, _BIG_FT)))
              for g, top in zip(shapely.to_geojson(flipped), np.asarray(env.tops_ft)[order])]
    out = features.rasterize(shapes, out_shape=(window.ni, window.nj), fill=-_BIG_FT,
                             transform=window.raster_transform(), dtype="float64")
    out[out <= -_BIG_FT] = -np.inf
    out[out >= _BIG_FT] = np.inf
    return out


def decompose_on_ground(env: Environment, window: Window, ctg: CtgParams,
                        ground: NDArray) -> Decomposition:
    z = window.z_ft[:, None, None]
    clearance = arc_clearance_ft(window, ctg)
    top_block = top_raster(env, window, clearance, mitre=True)
    top_near = top_raster(env, window, ctg.near_obstacle_ft, mitre=False)
    with np.errstate(invalid="ignore"):
        above_ground = z >= ground[None] + ctg.terrain_clearance_ft   # NaN ground -> False
    free = above_ground & (z > top_block[None] + clearance)
    near = z <= top_near[None] + ctg.near_above_ft
    r = window.refine
    coarse = ((np.arange(window.ni) % r) == 0)[:, None] & ((np.arange(window.nj) % r) == 0)[None]
    active = free & (coarse[None] | near)
    return Decomposition(window, ground, free, near, active, clearance)
