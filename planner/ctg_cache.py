"""The CTG maps of a flight, computed once and recomputed only when needed (§4.3.2).

A map is keyed by its waypoint, the waypoint's position, the environment kind
and the CTG parameters, so a moved waypoint or new parameters give a new map.
An obstacle that appears or disappears drops only the maps whose window it
touches: "the CTG map is recomputed only when the environment of the current
window changed" (thesis: compare the lists and decide). A leg flown gives its
map back (:meth:`CtgCache.retire`): nothing queries it again.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import shapely
from numpy.typing import NDArray

from ..terrain.ctg import CtgMap
from ..terrain.world import World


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


def window_box(m: CtgMap) -> shapely.Polygon:
    w = m.decomposition.window
    n1 = w.north0_ft + w.fine_ft * (w.ni - 1)
    e1 = w.east0_ft + w.fine_ft * (w.nj - 1)
    return shapely.box(w.north0_ft, w.east0_ft, n1, e1)


class CtgCache:
    def __init__(self) -> None:
        self._maps: dict[tuple, tuple[CtgMap, shapely.Polygon]] = {}
        self.notes: list[MapComputed] = []

    @staticmethod
    def key(world: World, name: str) -> tuple:
        wp = world.mission.waypoint(name)
        return (name, tuple(np.round(world.position_ft(wp), 6)), wp.type.environment,
                world.mission.params.ctg)

    def has(self, world: World, name: str) -> bool:
        return self.key(world, name) in self._maps

    def get(self, world: World, name: str, from_ft: NDArray | None, reason: str) -> CtgMap:
        """The map toward ``name``; computed over the window from ``from_ft`` when missing.

        Raises the terrain layer's errors (goal blocked or unreachable, window
        too large, terrain coverage).
        """
        k = self.key(world, name)
        if k not in self._maps:
            t0 = time.perf_counter()
            m = world.ctg_map(name, from_ft=from_ft).without_graph()
            self._maps[k] = (m, window_box(m))
            start = None if from_ft is None else (float(from_ft[0]), float(from_ft[1]), float(from_ft[2]))
            self.notes.append(MapComputed(name, reason, m.n_nodes, m.n_arcs,
                                          time.perf_counter() - t0, m, start))
        return self._maps[k][0]

    def drop(self, world: World, name: str) -> None:
        self._maps.pop(self.key(world, name), None)

    def retire(self, names: set[str]) -> None:
        """Drop the maps toward ``names`` (legs flown): nothing queries them again."""
        for k in [k for k in self._maps if k[0] in names]:
            del self._maps[k]

    def invalidate(self, footprints: tuple[shapely.Polygon, ...]) -> list[str]:
        """Drop the maps whose window touches any of ``footprints``; their waypoints."""
        gone = [k for k, (_, box) in self._maps.items()
                if any(shapely.intersects(box, fp) for fp in footprints)]
        for k in gone:
            del self._maps[k]
        return [k[0] for k in gone]

    def take_notes(self) -> list[MapComputed]:
        notes, self.notes = self.notes, []
        return notes
