"""An onboard sensor (beyond the thesis, its §5.2 future work): what the vehicle sees of the
buildings it does not know, and the speed at which it can still stop inside what it sees.

:func:`in_sight` is the geometry of one look: a building is seen when a point of its outline
(its corners, the middles of its walls, the point nearest the vehicle) lies within the range
and the fields of view and, with occlusion, the straight line from the vehicle to that point
(aimed at the lower of the vehicle's altitude and the building's roof) passes over every
other building it crosses and over the terrain. :class:`Sensing` keeps, over a flight, which
buildings are still unseen and when a sighting reaches the planner; :func:`sensed_speed_fps`
is the braking rule. The numeric core: arrays and frozen records in, names and speeds out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import NDArray

from ..missions.model import Sensor

LINE_SAMPLES = 16          # terrain samples along a line of sight
HEADING_MIN_SPEED_FPS = 5.0   # slower, the field of view keeps the last direction of flight


@dataclass(frozen=True)
class Body:
    """An obstacle as the sensor meets it: a footprint and its roof, ft MSL."""

    name: str
    footprint: shapely.Geometry
    top_ft: float


@dataclass(frozen=True)
class Occluders:
    """The buildings a line of sight may meet: their footprints shrunk a little (so a wall
    seen along its face is seen) in one tree."""

    bodies: tuple[Body, ...]
    cores: NDArray             # (n,) shapely geometries
    tree: shapely.STRtree
    names: NDArray             # (n,) str
    tops_ft: NDArray           # (n,)

    @classmethod
    def of(cls, bodies: Sequence[Body]) -> Occluders:
        cores = shapely.buffer(np.array([b.footprint for b in bodies], dtype=object), -0.5) \
            if bodies else np.zeros(0, dtype=object)
        shapely.prepare(cores)
        return cls(tuple(bodies), cores, shapely.STRtree(cores),
                   np.array([b.name for b in bodies], dtype=object),
                   np.array([b.top_ft for b in bodies], float))


def _candidates(fp: shapely.Geometry, at: NDArray) -> NDArray:
    """The points of an outline a look is aimed at: corners, middles of walls, the nearest point."""
    rings = [fp.exterior] if isinstance(fp, shapely.Polygon) else [g.exterior for g in fp.geoms]
    pts = []
    for ring in rings:
        c = np.asarray(ring.coords)[:-1]
        pts += [c, (c + np.roll(c, -1, axis=0)) / 2]
    near = shapely.get_coordinates(shapely.shortest_line(fp.boundary, shapely.Point(at)))[0]
    pts.append(near[None])
    return np.vstack(pts)


def in_sight(sensor: Sensor, position_ft: NDArray, heading: NDArray | None, targets: Sequence[Body],
             occluders: Sequence[Body] | Occluders,
             ground_ft: Callable[[NDArray, NDArray], NDArray] | None = None) -> list[str]:
    """The names of ``targets`` one look from ``position_ft`` (north, east, up ft) sees.

    ``heading`` (a horizontal unit vector) centres the horizontal field of view (None: all
    round); ``occluders`` are every building the line of sight may meet (the targets
    included; built into :class:`Occluders` when given as bodies); ``ground_ft(north,
    east)`` the terrain, for its occlusion.
    """
    p = np.asarray(position_ft, float)
    seen: list[str] = []
    if not targets:
        return seen
    # only what lies in range is looked at; the occluders' shrunk footprints in one tree
    near = shapely.distance([b.footprint for b in targets], shapely.Point(p[:2])) <= sensor.range_ft
    occ = occluders if isinstance(occluders, Occluders) else Occluders.of(occluders)
    looked = [b for b, ok in zip(targets, near) if ok]
    pts, zs, owner = [], [], []
    for k, body in enumerate(looked):
        c = _candidates(body.footprint, p[:2])
        z = np.full(len(c), min(p[2], body.top_ft))
        ok = _in_view(sensor, p, c, z, heading)
        pts.append(c[ok])
        zs.append(z[ok])
        owner += [k] * int(ok.sum())
    if not owner:
        return seen
    at = np.asarray(owner)
    names = np.array([looked[k].name for k in at], dtype=object)
    clear = _clear_many(p, np.vstack(pts), np.concatenate(zs), names, occ, ground_ft) \
        if sensor.occlusion else np.ones(len(at), bool)
    hit = np.zeros(len(looked), bool)
    hit[at[clear]] = True
    return [b.name for b, h in zip(looked, hit) if h]


def _in_view(sensor: Sensor, p: NDArray, pts: NDArray, z: NDArray, heading: NDArray | None
             ) -> NDArray:
    """Which of the points (north, east; heights ``z``) lie within the range and both fields
    of view from ``p``."""
    d = pts - p[:2]
    dist = np.hypot(d[:, 0], d[:, 1])
    ok = dist <= sensor.range_ft
    if heading is not None and sensor.fov_h_deg < 360.0:
        cos = (d @ heading) / np.maximum(dist, 1e-9)
        ok &= cos >= np.cos(np.radians(sensor.fov_h_deg / 2)) - 1e-12
    elev = np.degrees(np.arctan2(z - p[2], np.maximum(dist, 1e-9)))
    return ok & (np.abs(elev) <= sensor.fov_v_deg / 2 + 1e-9)


def seen_way_ft(sensor: Sensor, position_ft: NDArray, heading: NDArray | None, way_ft: NDArray,
                occ: Occluders, ground_ft: Callable[[NDArray, NDArray], NDArray] | None = None,
                step_ft: float = 25.0) -> float:
    """How far along ``way_ft`` ((K, 3) from the vehicle on: the way it means to fly) one look
    from ``position_ft`` sees it, ft: the arc length of the last point sampled every
    ``step_ft`` before the first out of range, out of a field of view or hidden by a building
    of ``occ`` or the terrain. The range when all of it within the range is in sight.

    What lies past a corner the way turns round is hidden by the corner's building until the
    vehicle is there: a building there may be unknown, so the way counts as seen up to it only.
    """
    p = np.asarray(position_ft, float)
    way = np.asarray(way_ft, float)
    seg = np.linalg.norm(np.diff(way[:, :2], axis=0), axis=1)
    total = float(seg.sum())
    if len(way) < 2 or total <= 0.0:
        return float(sensor.range_ft)
    s = np.arange(step_ft, min(total, sensor.range_ft) + step_ft, step_ft)
    s = np.minimum(s, total)
    cum = np.r_[0.0, np.cumsum(seg)]
    pts = np.column_stack([np.interp(s, cum, way[:, i]) for i in range(3)])
    ok = _in_view(sensor, p, pts[:, :2], pts[:, 2], heading)
    if sensor.occlusion and ok.any():
        ok[ok] = _clear_many(p, pts[ok, :2], pts[ok, 2], np.full(int(ok.sum()), None, dtype=object),
                             occ, ground_ft)
    if ok.all():
        return float(sensor.range_ft)
    k = int(np.argmin(ok))
    return float(s[k - 1]) if k > 0 else 0.0


def _clear_many(p: NDArray, qs: NDArray, zqs: NDArray, targets: NDArray, occ: Occluders,
                ground_ft: Callable[[NDArray, NDArray], NDArray] | None) -> NDArray:
    """Per line from ``p`` to (``qs[k]``, ``zqs[k]``): whether it passes over every building of
    ``occ`` it crosses (but ``targets[k]``, the one looked at, or None) and over the terrain.
    The lines run down from the vehicle (or level): a building hides ``qs[k]`` when the part
    of the line at or under its roof meets its footprint."""
    qs = np.asarray(qs, float).reshape(-1, 2)
    m = len(qs)
    clear = np.ones(m, bool)
    if not m:
        return clear
    d = qs - p[:2]
    if len(occ.bodies):
        lines = shapely.linestrings(np.stack([np.broadcast_to(p[:2], qs.shape), qs], axis=1))
        li, oi = occ.tree.query(lines, predicate="intersects")
        other = occ.names[oi] != targets[li]
        li, oi = li[other], oi[other]
        # the line runs down: it is at or under a roof from s* = (z_p - top) / (z_p - z_q) of
        # its length on, and that end of it meeting the footprint hides q
        top, zq = occ.tops_ft[oi], np.asarray(zqs, float)[li]
        drop = p[2] - zq
        start = np.where(p[2] <= top, 0.0,
                         np.where(zq < top, (p[2] - top) / np.maximum(drop, 1e-12), np.inf))
        low = start < 1.0
        li, oi, start = li[low], oi[low], start[low]
        a = p[:2] + start[:, None] * d[li]
        ends = shapely.linestrings(np.stack([a, qs[li]], axis=1))
        clear[li[shapely.intersects(ends, occ.cores[oi])]] = False
    if ground_ft is not None:
        f = np.linspace(0.05, 0.95, LINE_SAMPLES)
        north = p[0] + f[None, :] * d[:, :1]
        east = p[1] + f[None, :] * d[:, 1:]
        ground = np.asarray(ground_ft(north.ravel(), east.ravel()), float).reshape(m, -1)
        line_z = p[2] + f[None, :] * (np.asarray(zqs, float)[:, None] - p[2])
        clear &= ~np.any(np.nan_to_num(ground, nan=-np.inf) > line_z, axis=1)
    return clear


def sensed_speed_fps(sensor: Sensor, brake_fps2: float, lag_s: float, clearance_ft: float,
                     seen_ft: float | None = None, step_s: float = 1.0) -> float:
    """The highest speed from which the vehicle stops inside what it has seen, the clearance
    kept: v (look period + delay + step + lag) + v^2 / (2 a) = seen - clearance.

    ``seen_ft`` is the way seen ahead (:func:`seen_way_ft`; default the range). A building
    first in sight just inside the range is seen up to a look period later, reaches the
    planner after the delay, and its plan flies from the next step (``step_s``: the plan is
    made from the state predicted one step on), after the command lag.
    """
    d = max((sensor.range_ft if seen_ft is None else seen_ft) - clearance_ft, 0.0)
    t = lag_s + sensor.update_s + sensor.delay_s + step_s
    return float(brake_fps2 * (-t + np.sqrt(t * t + 2.0 * d / brake_fps2)))


@dataclass
class Sensing:
    """A flight's knowledge: the buildings still unseen, and sightings on their way to the
    planner (``delay_s``). ``rng`` draws the misses."""

    sensor: Sensor
    unseen: set[str]
    rng: np.random.Generator
    next_look_s: float = 0.0
    arriving: list[tuple[float, str]] = field(default_factory=list)
    first_seen_s: dict[str, float] = field(default_factory=dict)

    @classmethod
    def start(cls, sensor: Sensor, buildings: Sequence[str], seed: int) -> Sensing:
        unseen = {name for name in buildings if name not in set(sensor.known)}
        return cls(sensor, unseen, np.random.default_rng([seed, 0x5E45]))

    def look(self, t_s: float, position_ft: NDArray, heading: NDArray | None, bodies: Sequence[Body],
             ground_ft: Callable[[NDArray, NDArray], NDArray] | None,
             occluders: Occluders | None = None) -> list[str]:
        """A look if one is due at ``t_s``; the names whose sightings reach the planner now
        (``occluders``: ``bodies`` as :class:`Occluders`, when the caller keeps them)."""
        if t_s + 1e-9 >= self.next_look_s:
            self.next_look_s = t_s + self.sensor.update_s
            pending = {name for _, name in self.arriving}
            targets = [b for b in bodies if b.name in self.unseen and b.name not in pending]
            for name in in_sight(self.sensor, position_ft, heading, targets,
                                 bodies if occluders is None else occluders, ground_ft):
                if self.rng.random() >= self.sensor.miss_probability:
                    self.arriving.append((t_s + self.sensor.delay_s, name))
                    self.first_seen_s.setdefault(name, t_s)
        due = sorted(name for at, name in self.arriving if at <= t_s + 1e-9)
        self.arriving = [(at, name) for at, name in self.arriving if at > t_s + 1e-9]
        self.unseen -= set(due)
        return due
