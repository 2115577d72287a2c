"""Obstacles and the environment: buildings, no-fly zones and the ground.

Buildings are prisms standing on the ground: rotated rectangles (their top is
the ground height at their centre plus ``height_ft``) or extruded polygons
(the lowest ground under the outline plus ``height_ft``, as OpenStreetMap
measures ``height``); no-fly zones are circles or polygons barring the whole
column of air. Footprints are shapely polygons in
the local frame with x = north, y = east. Every query takes ``(N, 3)`` arrays
of points (north_ft, east_ft, alt_ft MSL) and returns ``(N,)`` arrays.

Clearances inflate obstacles as shapely's mitred buffer does: a rectangle grows
into a larger rectangle (corners stay square, which is conservative), a
circle into a larger circle, a polygon into one holding the round buffer.
Queries go through shapely's STRtree, so hundreds of footprints stay fast.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from ..missions.model import Building, Mission, NoFlyZone
from ..missions.outlines import outline_geometry, outside_zone


class Terrain(Protocol):
    def height_ft(self, north_ft: ArrayLike, east_ft: ArrayLike,
                  strict: bool = True) -> NDArray: ...


def building_footprint(b: Building) -> shapely.Polygon | shapely.MultiPolygon:
    """The footprint of ``b``: its outline, or its rectangle (length along the heading)."""
    if b.outline is not None:
        return outline_geometry(b.outline)
    h = np.radians(b.heading_deg)
    along = np.array([np.cos(h), np.sin(h)]) * b.length_ft / 2   # (north, east)
    across = np.array([-np.sin(h), np.cos(h)]) * b.width_ft / 2
    c = np.array([b.north_ft, b.east_ft])
    return shapely.Polygon([c + along + across, c + along - across,
                            c - along - across, c - along + across])


def zone_footprint(z: NoFlyZone) -> shapely.Polygon | shapely.MultiPolygon:
    if z.outline is not None:
        return outline_geometry(z.outline)
    return shapely.Point(z.north_ft, z.east_ft).buffer(z.radius_ft, quad_segs=32)


def as_points(points: ArrayLike) -> NDArray:
    p = np.asarray(points, float)
    if p.ndim == 1:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"expected points of shape (N, 3), got {p.shape}")
    return p


FEW_OBSTACLES = 24     # inside_obstacle: up to this many near the points, tested one by one


def convex_pieces(footprint: shapely.Geometry) -> list[shapely.Geometry]:
    """``footprint`` as convex polygons: itself when convex, else its triangles."""
    out: list[shapely.Geometry] = []
    for part in getattr(footprint, "geoms", [footprint]):
        if part.is_empty:
            continue
        hull = part.convex_hull
        if not part.interiors and abs(hull.area - part.area) <= 1e-9 * max(hull.area, 1.0):
            out.append(part)
        else:
            out.extend(shapely.get_parts(shapely.constrained_delaunay_triangles(part)))
    return out


@dataclass(frozen=True)
class Environment:
    """Terrain plus obstacles, with vectorized clearance queries.

    ``tops_ft[k]`` is the top altitude (ft MSL) of obstacle ``k`` (inf for
    no-fly zones); ``footprints[k]`` its shapely footprint; ``names[k]`` its name.
    """

    terrain: Terrain
    buildings: tuple[Building, ...] = ()
    zones: tuple[NoFlyZone, ...] = ()
    footprints: tuple[shapely.Polygon | shapely.MultiPolygon, ...] = field(init=False, repr=False)
    tops_ft: NDArray = field(init=False, repr=False)
    names: tuple[str, ...] = field(init=False, repr=False)
    _trees: dict = field(default_factory=dict, init=False, repr=False, compare=False)  # STRtrees by key

    def __post_init__(self) -> None:
        prints = [building_footprint(b) for b in self.buildings]
        prints += [zone_footprint(z) for z in self.zones]
        tops = np.array([self._base_ft(b, fp) + b.height_ft
                         for b, fp in zip(self.buildings, prints)], float)
        tops = np.concatenate([tops, np.full(len(self.zones), np.inf)])
        object.__setattr__(self, "footprints", tuple(prints))
        object.__setattr__(self, "tops_ft", tops)
        names = [b.name for b in self.buildings] + [z.name for z in self.zones]
        object.__setattr__(self, "names", tuple(names))

    def _base_ft(self, b: Building, footprint) -> float:
        """The ground a building stands on: at its centre (rectangles), or the lowest
        ground under its outline (polygons, as OpenStreetMap's ``height``)."""
        if b.outline is None:
            return float(self.terrain.height_ft(b.north_ft, b.east_ft, strict=False))
        xy = np.vstack([shapely.get_coordinates(footprint), [[b.north_ft, b.east_ft]]])
        g = np.asarray(self.terrain.height_ft(xy[:, 0], xy[:, 1], strict=False), float)
        return float(np.nanmin(g)) if np.isfinite(g).any() else float("nan")

    @classmethod
    def from_mission(cls, mission: Mission, terrain: Terrain) -> Environment:
        """The mission's obstacles; an operating area adds the zone of everything outside it."""
        zones = mission.no_fly_zones
        if mission.operating_area is not None:
            zones = (*zones, outside_zone(mission.operating_area))
        return cls(terrain, mission.buildings, zones)

    def inflated(self, clearance_ft: float) -> list[shapely.Polygon]:
        """Footprints grown by ``clearance_ft`` (mitred: rectangles stay rectangles)."""
        return list(self._tree(clearance_ft).geometries)

    def _tree(self, clearance_ft: float) -> shapely.STRtree:
        """An STRtree of the footprints grown by ``clearance_ft`` (kept per clearance)."""
        key = max(float(clearance_ft), 0.0)
        tree = self._trees.get(key)
        if tree is None:
            grown = (np.asarray(self.footprints, dtype=object) if key == 0.0 else
                     shapely.buffer(np.asarray(self.footprints, dtype=object), key,
                                    join_style="mitre"))
            tree = self._trees[key] = shapely.STRtree(grown)
        return tree

    def convex_parts(self) -> tuple[NDArray, NDArray]:
        """(convex polygons, the obstacle index of each): every footprint as itself when
        convex, else as its triangles (polygon buildings, the outside of an operating
        area); built once per environment."""
        got = self._trees.get("convex")
        if got is None:
            parts: list[shapely.Geometry] = []
            owner: list[int] = []
            for k, fp in enumerate(self.footprints):
                pieces = convex_pieces(fp)
                parts += pieces
                owner += [k] * len(pieces)
            got = self._trees["convex"] = (np.asarray(parts, dtype=object),
                                           np.asarray(owner, dtype=np.int64))
        return got

    def group_tree(self, zones: bool) -> tuple[NDArray, shapely.STRtree]:
        """(obstacle indices, STRtree of their footprints) of the buildings or the zones,
        built once per environment."""
        key = ("zones" if zones else "buildings")
        got = self._trees.get(key)
        if got is None:
            nb = len(self.buildings)
            idx = np.arange(nb, len(self.footprints)) if zones else np.arange(nb)
            got = self._trees[key] = (idx, shapely.STRtree(np.asarray(self.footprints,
                                                                      dtype=object)[idx]))
        return got

    def near_pairs(self, points: ArrayLike, within_ft: float) -> tuple[NDArray, NDArray, NDArray]:
        """(point index, obstacle index, horizontal distance) of every footprint within
        ``within_ft`` of a point (0 inside)."""
        p = as_points(points)
        if not self.footprints or not len(p):
            return np.zeros(0, int), np.zeros(0, int), np.zeros(0)
        pts = shapely.points(p[:, :2])
        pi, oi = self._tree(0.0).query(pts, predicate="dwithin", distance=within_ft)
        return pi, oi, shapely.distance(np.asarray(self.footprints, dtype=object)[oi], pts[pi])

    def ground_ft(self, points: ArrayLike) -> NDArray:
        """Ground height under each point (NaN outside coverage or on voids)."""
        p = as_points(points)
        return self.terrain.height_ft(p[:, 0], p[:, 1], strict=False)

    def inside_obstacle(self, points: ArrayLike, clearance_ft: float = 0.0) -> NDArray:
        """True where a point is within ``clearance_ft`` of a building or no-fly zone."""
        p = as_points(points)
        out = np.zeros(len(p), bool)
        if not self.footprints or not len(p):
            return out
        tree = self._tree(clearance_ft)
        (n0, e0), (n1, e1) = p[:, :2].min(axis=0), p[:, :2].max(axis=0)
        near = tree.query(shapely.box(n0, e0, n1, e1))
        near = near[self.tops_ft[near] + clearance_ft >= p[:, 2].min()]
        if len(near) > FEW_OBSTACLES:      # many: one query of every point
            pi, oi = tree.query(shapely.points(p[:, :2]), predicate="intersects")
            hit = p[pi, 2] <= self.tops_ft[oi] + clearance_ft
            out[pi[hit]] = True
            return out
        for k in near:                     # few: the points inside each one's bounds
            g = tree.geometries[k]
            b0, b1, b2, b3 = g.bounds
            m = ((p[:, 0] >= b0) & (p[:, 0] <= b2) & (p[:, 1] >= b1) & (p[:, 1] <= b3)
                 & (p[:, 2] <= self.tops_ft[k] + clearance_ft))
            if m.any():
                out[m] |= shapely.intersects_xy(g, p[m, 0], p[m, 1])
        return out

    def below_terrain(self, points: ArrayLike, clearance_ft: float = 0.0) -> NDArray:
        """True where a point is less than ``clearance_ft`` above the ground.

        Ground that is unknown (outside the coverage, or a void) counts as too
        high: a point there is never declared safe.
        """
        p = as_points(points)
        g = self.ground_ft(p)
        return ~(p[:, 2] >= g + clearance_ft)

    def blocked(self, points: ArrayLike, clearance_ft: float = 0.0,
                terrain_clearance_ft: float = 0.0) -> NDArray:
        """Inside an obstacle (with clearance) or below the terrain (with clearance)."""
        p = as_points(points)
        return self.inside_obstacle(p, clearance_ft) | self.below_terrain(p, terrain_clearance_ft)

    def segment_blocked(self, a: ArrayLike, b: ArrayLike, clearance_ft: float = 0.0,
                        terrain_clearance_ft: float = 0.0, step_ft: float = 5.0) -> NDArray:
        """True where the straight segment a[i] -> b[i] passes through an obstacle.

        The segment is sampled every ``step_ft`` (both ends included).
        """
        a, b = as_points(a), as_points(b)
        length = np.linalg.norm(b - a, axis=1)
        n = int(np.ceil(length.max() / step_ft)) + 1 if len(a) else 1
        t = np.linspace(0.0, 1.0, max(n, 2))
        pts = a[:, None, :] + (b - a)[:, None, :] * t[None, :, None]
        hit = self.blocked(pts.reshape(-1, 3), clearance_ft, terrain_clearance_ft)
        return np.asarray(hit.reshape(len(a), -1).any(axis=1))

    def obstacle_distance_ft(self, points: ArrayLike, within_ft: float = np.inf) -> NDArray:
        """Horizontal distance to the nearest obstacle reaching each point's altitude.

        0 inside an obstacle, inf when no obstacle reaches that altitude (or
        none within ``within_ft``, when that is finite: the STRtree answers).
        """
        p = as_points(points)
        out = np.full(len(p), np.inf)
        if np.isfinite(within_ft):
            pi, oi, d = self.near_pairs(p, within_ft)
            reach = p[pi, 2] <= self.tops_ft[oi]
            np.minimum.at(out, pi[reach], d[reach])
            return out
        pts = shapely.points(p[:, :2])
        for fp, top in zip(self.footprints, self.tops_ft):
            d = shapely.distance(fp, pts)
            out = np.where(p[:, 2] <= top, np.minimum(out, d), out)
        return out

    def segment_distance_ft(self, a: ArrayLike, b: ArrayLike, clearance_ft: float = 0.0) -> float:
        """Horizontal distance from the straight segment a -> b to the nearest obstacle
        reaching within ``clearance_ft`` of its lower end's altitude (inf: none does)."""
        pa, pb = as_points(a)[0], as_points(b)[0]
        low = min(float(pa[2]), float(pb[2])) - clearance_ft
        line = shapely.LineString([pa[:2], pb[:2]]) if np.any(pa[:2] != pb[:2]) else shapely.Point(pa[:2])
        near = [fp for fp, top in zip(self.footprints, self.tops_ft) if low <= top]
        return float(min(shapely.distance(line, near))) if near else np.inf

    def free_disc_radius_ft(self, points: ArrayLike, max_radius_ft: float,
                            clearance_ft: float = 0.0, terrain_clearance_ft: float = 0.0,
                            ring_step_ft: float = 25.0, n_bearings: int = 36) -> NDArray:
        """Radius of the largest obstacle-free horizontal disc around each point (§2.4.1).

        Obstacles count when they reach the point's altitude (with clearance);
        terrain counts where the ground plus clearance rises above the point,
        sampled on rings every ``ring_step_ft`` and ``n_bearings`` bearings.
        Capped at ``max_radius_ft``.
        """
        p = as_points(points)
        lifted = p.copy()
        lifted[:, 2] -= clearance_ft
        r = np.minimum(self.obstacle_distance_ft(lifted, max_radius_ft + clearance_ft + 1.0)
                       - clearance_ft, max_radius_ft)
        r = np.maximum(r, 0.0)
        radii = np.arange(ring_step_ft, max_radius_ft + ring_step_ft / 2, ring_step_ft)
        if not len(radii):
            return r
        ang = np.linspace(0, 2 * np.pi, n_bearings, endpoint=False)
        dn = radii[:, None] * np.cos(ang)[None, :]
        de = radii[:, None] * np.sin(ang)[None, :]
        north = p[:, 0, None, None] + dn[None]
        east = p[:, 1, None, None] + de[None]
        g = self.terrain.height_ft(north, east, strict=False)
        high = np.asarray(~(g + terrain_clearance_ft <= p[:, 2, None, None]))   # (N, rings, bearings)
        ring_hit: NDArray = np.any(high, axis=2)
        first = np.where(ring_hit.any(axis=1), radii[np.argmax(ring_hit, axis=1)] - ring_step_ft,
                         np.inf)
        return np.minimum(r, np.maximum(first, 0.0))
