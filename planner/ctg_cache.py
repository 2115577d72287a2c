"""The CTG maps of a flight, computed once and recomputed only when needed (§4.3.2).

A map is keyed by its waypoint, the waypoint's position, the environment kind
and the CTG parameters, so a moved waypoint or new parameters give a new map.
An obstacle that appears or disappears drops only the maps whose window it
touches: "the CTG map is recomputed only when the environment of the current
window changed" (thesis: compare the lists and decide). A leg flown gives its
map back (:meth:`CtgCache.retire`): nothing queries it again.

A map's window is the leg's box plus a margin; a vehicle whose route swings
wider (a fast turn past a corner) would leave it. The planning step asks
:meth:`CtgCache.nearing_edge` and, ahead of the edge, :meth:`CtgCache.ahead`
computes the next map over a window widened by the vehicle's turn radius (and
doubled each further time on the leg); it replaces the current map a fixed
number of steps later (:meth:`CtgCache.current`), so the flight does not depend
on how long the map took and no step waits for it. A vehicle that leaves
anyway gets that map at once (:meth:`CtgCache.remap`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import NDArray

from ..missions.errors import CtgplanError, WindowTooLargeError
from ..terrain.ctg import CtgMap
from ..terrain.world import World

MAX_DOUBLINGS = 3        # a window left again and again: its margin doubles twice, no further


@dataclass(frozen=True)
class MapComputed:
    """A note for the log: which map was computed, why, its size and wall time."""

    waypoint: str
    reason: str
    n_nodes: int
    n_arcs: int
    wall_time_s: float
    ctg: CtgMap | None = field(default=None, compare=False, repr=False)   # for the log's /ctg grid
    from_ft: tuple[float, float, float] | None = None      # where its window was computed from
    margin_ft: float | None = None     # its window's horizontal margin (None: the profile's)
    background: bool = False           # computed ahead, off the step's critical path


def window_box(m: CtgMap) -> shapely.Polygon:
    w = m.decomposition.window
    n1 = w.north0_ft + w.fine_ft * (w.ni - 1)
    e1 = w.east0_ft + w.fine_ft * (w.nj - 1)
    return shapely.box(w.north0_ft, w.east0_ft, n1, e1)


class CtgCache:
    def __init__(self) -> None:
        self._maps: dict[tuple, tuple[CtgMap, shapely.Polygon]] = {}
        self._left: dict[str, int] = {}      # per waypoint: larger windows it needed
        self._pending: dict[tuple, tuple[int, CtgMap, shapely.Polygon]] = {}   # (ready step, map)
        self.notes: list[MapComputed] = []

    @staticmethod
    def key(world: World, name: str) -> tuple:
        wp = world.mission.waypoint(name)
        return (name, tuple(np.round(world.position_ft(wp), 6)), wp.type.environment,
                world.mission.params.ctg)

    def has(self, world: World, name: str) -> bool:
        return self.key(world, name) in self._maps

    def get(self, world: World, name: str, from_ft: NDArray | None, reason: str,
            margin_ft: float | None = None, background: bool = False) -> CtgMap:
        """The map toward ``name``; computed over the window from ``from_ft`` (with the
        horizontal ``margin_ft``, default the profile's) when missing.

        Raises the terrain layer's errors (goal blocked or unreachable, window
        too large, terrain coverage).
        """
        k = self.key(world, name)
        if k not in self._maps:
            m = self._compute(world, name, from_ft, reason, margin_ft, background)
            self._maps[k] = (m, window_box(m))
        return self._maps[k][0]

    def _compute(self, world: World, name: str, from_ft: NDArray | None, reason: str,
                 margin_ft: float | None, background: bool) -> CtgMap:
        t0 = time.perf_counter()
        m = world.ctg_map(name, from_ft=from_ft, margin_ft=margin_ft).without_graph()
        start = None if from_ft is None else (float(from_ft[0]), float(from_ft[1]), float(from_ft[2]))
        self.notes.append(MapComputed(name, reason, m.n_nodes, m.n_arcs, time.perf_counter() - t0,
                                      m, start, margin_ft, background))
        return m

    def current(self, world: World, name: str, from_ft: NDArray, step: int) -> CtgMap:
        """The leg's map at planning step ``step``: a map computed ahead replaces it once its
        step has come; computed from ``from_ft`` when there is none."""
        k = self.key(world, name)
        pending = self._pending.get(k)
        if pending is not None and step >= pending[0]:
            del self._pending[k]
            self._maps[k] = pending[1:]
        return self.get(world, name, from_ft, "leg")

    def nearing_edge(self, world: World, name: str, position_ft: NDArray, velocity_fps: NDArray,
                     lead_s: float, path_ft: NDArray | None = None) -> bool:
        """Whether the vehicle reaches the edge of the leg's window within ``lead_s`` (and no
        larger map is being computed ahead): along ``path_ft`` (the positions its plan passes
        in that time, which turns where the route turns) or, without one, flying on at
        ``velocity_fps``."""
        k = self.key(world, name)
        if lead_s <= 0 or k in self._pending or k not in self._maps:
            return False
        m, box = self._maps[k]
        q = np.atleast_2d(np.asarray(path_ft, float)[..., :2]) if path_ft is not None and len(path_ft) else \
            (np.asarray(position_ft, float)[:2] + np.asarray(velocity_fps, float)[:2] * lead_s)[None]
        inset = 2.0 * m.decomposition.window.fine_ft
        n0, e0, n1, e1 = box.bounds
        inside = (n0 + inset <= q[:, 0]) & (q[:, 0] <= n1 - inset) & (e0 + inset <= q[:, 1]) & \
            (q[:, 1] <= e1 - inset)
        return not bool(inside.all())

    def ahead(self, world: World, name: str, from_ft: NDArray, turn_ft: float, ready_step: int
              ) -> None:
        """Compute the leg's next map now, over the larger window of :meth:`remap`, to replace
        the current one at ``ready_step`` (:meth:`current`): the flight goes on meanwhile."""
        try:
            m = self._larger(world, name, from_ft, turn_ft, "window edge ahead", True)
        except CtgplanError:      # no larger map from here: the current one stays
            return
        self._pending[self.key(world, name)] = (ready_step, m, window_box(m))

    def remap(self, world: World, name: str, from_ft: NDArray, turn_ft: float = 0.0) -> CtgMap:
        """The vehicle left the map's window: map again from ``from_ft`` (a map computed ahead
        is taken at once, else a larger one is computed now)."""
        k = self.key(world, name)
        self._maps.pop(k, None)
        pending = self._pending.pop(k, None)
        if pending is not None and shapely.contains_xy(pending[2], from_ft[0], from_ft[1]):
            self._maps[k] = pending[1:]
            return pending[1]
        m = self._larger(world, name, from_ft, turn_ft, "vehicle outside the window", False)
        self._maps[k] = (m, window_box(m))
        return m

    def _larger(self, world: World, name: str, from_ft: NDArray, turn_ft: float, reason: str,
                background: bool) -> CtgMap:
        """A map from ``from_ft`` whose margin holds the vehicle's turn (``turn_ft``: the
        radius of a turn at its speed and horizontal acceleration, the way a fast vehicle
        swings past a corner of the route) beyond the profile's margin, doubling each further
        time the leg needs a larger window; the largest the window limits allow."""
        n = self._left[name] = self._left.get(name, 0) + 1
        base = world.mission.params.ctg.profile(world.mission.waypoint(name).type.environment).margin_ft
        margin = max(base * 2.0, base + max(float(turn_ft), 0.0)) * 2.0 ** (min(n, MAX_DOUBLINGS) - 1)
        while margin > base:
            try:
                return self._compute(world, name, from_ft, reason, margin, background)
            except WindowTooLargeError:
                margin /= 2.0
        return self._compute(world, name, from_ft, reason, None, background)

    def drop(self, world: World, name: str) -> None:
        self._maps.pop(self.key(world, name), None)
        self._pending.pop(self.key(world, name), None)

    def retire(self, names: set[str]) -> None:
        """Drop the maps toward ``names`` (legs flown): nothing queries them again."""
        for k in [k for k in self._maps if k[0] in names]:
            del self._maps[k]
        for k in [k for k in self._pending if k[0] in names]:
            del self._pending[k]
        for name in names:
            self._left.pop(name, None)

    def invalidate(self, footprints: tuple[shapely.Polygon, ...]) -> list[str]:
        """Drop the maps whose window touches any of ``footprints``; their waypoints."""
        gone = [k for k, (_, box) in self._maps.items()
                if any(shapely.intersects(box, fp) for fp in footprints)]
        for k in gone:
            del self._maps[k]
        for k in [k for k, (_, _, box) in self._pending.items()
                  if any(shapely.intersects(box, fp) for fp in footprints)]:
            del self._pending[k]
        return [k[0] for k in gone]

    def take_notes(self) -> list[MapComputed]:
        notes, self.notes = self.notes, []
        return notes
