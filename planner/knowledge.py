"""What the planner knows of the world: all of it, or, with a sensor, what it has seen.

Without a ``sensor:`` the planner's world is the world (the thesis). With one, the closed loop
keeps two: the **truth** (every obstacle, the scripted events applied), which the simulated
vehicle and the safety monitor fly in, and the **known** world, the truth less the buildings
not yet seen, which the phases, the CTG maps, the local goal and the MILP use. A sighting
enters the known world as a pop-up obstacle does (the maps whose window it touches are
dropped and computed again); an event about a building the planner has not seen changes the
truth only.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import shapely
from numpy.typing import NDArray

from ..missions.model import AddBuilding, Event, RemoveObstacle
from ..terrain.world import World
from .events import without_buildings
from .sensor import HEADING_MIN_SPEED_FPS, Body, Occluders, Sensing
from .vehicle import POS, VEL


def world_bodies(world: World) -> list[Body]:
    """The buildings of ``world`` as a sensor and its lines of sight meet them."""
    env, n = world.env, len(world.mission.buildings)
    return [Body(env.names[k], env.footprints[k], float(env.tops_ft[k])) for k in range(n)]


def ground_of(world: World) -> Callable[[NDArray, NDArray], NDArray]:
    """The ground height (ft MSL) of ``world`` at (north, east) arrays, NaN off the terrain."""
    terrain = world.terrain

    def ground(north: NDArray, east: NDArray) -> NDArray:
        return np.asarray(terrain.height_ft(north, east, strict=False), float)

    return ground


class Knowledge:
    def __init__(self, truth: World, seed: int) -> None:
        s = truth.mission.sensor
        names = [b.name for b in truth.mission.buildings]
        self.sensing = Sensing.start(s, names, seed) if s is not None else None
        self.heading: NDArray | None = None
        self._bodies: tuple[World, list[Body], Occluders] | None = None
        self.known = self._hide(truth)

    def _hide(self, truth: World) -> World:
        return truth if self.sensing is None else without_buildings(truth, self.sensing.unseen)

    def hidden_footprints(self, truth: World) -> tuple[shapely.Geometry, ...]:
        """The footprints of the buildings the planner has not seen (maps over them go)."""
        return tuple(b.footprint for b in self.bodies(truth) if self.sensing and b.name in self.sensing.unseen)

    def bodies(self, truth: World) -> list[Body]:
        return self._sight(truth)[1]

    def _sight(self, truth: World) -> tuple[World, list[Body], Occluders]:
        """The truth's buildings as the sensor meets them, and as lines of sight do (kept
        while the truth stays the same)."""
        if self._bodies is None or self._bodies[0] is not truth:
            bodies = world_bodies(truth)
            self._bodies = (truth, bodies, Occluders.of(bodies))
        return self._bodies

    def event(self, truth: World, ev: Event) -> tuple[World, bool]:
        """The known world after the event ``ev`` made ``truth``; whether the planner sees the
        change (an event about an unseen building it does not)."""
        a = ev.action
        visible = True
        if self.sensing is not None:
            if isinstance(a, AddBuilding) and a.building.name not in self.sensing.sensor.known:
                self.sensing.unseen.add(a.building.name)
                visible = False
            elif isinstance(a, RemoveObstacle) and a.name in self.sensing.unseen:
                self.sensing.unseen.discard(a.name)
                visible = False
        self.known = self._hide(truth)
        return self.known, visible

    def look(self, truth: World, t_s: float, x: NDArray) -> tuple[list[str], tuple[shapely.Geometry, ...]]:
        """A sensor look at ``t_s`` from the truth state ``x``: the buildings that enter the
        known world now, and their footprints."""
        if self.sensing is None:
            return [], ()
        v = np.asarray(x[VEL][:2], float)
        if float(np.hypot(*v)) >= HEADING_MIN_SPEED_FPS:
            self.heading = v / float(np.hypot(*v))
        _, bodies, occluders = self._sight(truth)
        new = self.sensing.look(t_s, np.asarray(x[POS], float), self.heading, bodies,
                                ground_of(truth), occluders)
        if not new:
            return [], ()
        self.known = self._hide(truth)
        prints = tuple(b.footprint for b in self.bodies(truth) if b.name in set(new))
        return new, prints
