"""A mission's world: its terrain and obstacles, positions resolved to ft MSL.

``World.from_mission`` is the one place where a mission's terrain file is read;
the rest of ctgplan works on the resulting frozen objects.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..missions.errors import InputError
from ..missions.model import AltRef, Mission, Start, Waypoint
from ..missions.names import CTG_ENVIRONMENTS
from .ctg import CtgMap, build_ctg_map
from .dem import DemTerrain, FlatTerrain, load_terrain
from .obstacles import Environment


@dataclass(frozen=True)
class World:
    mission: Mission
    terrain: FlatTerrain | DemTerrain
    env: Environment

    @classmethod
    def from_mission(cls, mission: Mission) -> World:
        terrain = load_terrain(mission.terrain, mission.frame)
        return cls(mission, terrain, Environment.from_mission(mission, terrain))

    def position_ft(self, item: Waypoint | Start) -> NDArray:
        """(north_ft, east_ft, alt_ft MSL) of a waypoint or the start.

        AGL altitudes are resolved against the terrain (raising
        :class:`TerrainCoverageError` outside the coverage).
        """
        alt = item.alt_ft
        if item.alt_ref == AltRef.AGL:
            alt += float(self.terrain.height_ft(item.north_ft, item.east_ft))
        return np.array([item.north_ft, item.east_ft, alt])

    def leg_start_ft(self, name: str) -> NDArray:
        """Where the leg to waypoint ``name`` begins: the previous waypoint, or the start."""
        k = self.mission.waypoint_index(name)
        prev = self.mission.waypoints[k - 1] if k > 0 else self.mission.start
        return self.position_ft(prev)

    def ctg_map(self, name: str, environment: str | None = None,
                from_ft: NDArray | None = None, margin_ft: float | None = None) -> CtgMap:
        """The CTG map toward waypoint ``name`` over the window of its leg.

        The window spans the leg's start (or ``from_ft``: the vehicle's position
        when a map is computed mid-leg) and the waypoint, with the profile's
        horizontal margin (or ``margin_ft``).

        ``environment`` ('urban' or 'terrain') defaults to the waypoint type's;
        simple and contour waypoints fly without a map, so asking for theirs
        without naming an environment is an error.
        """
        wp = self.mission.waypoint(name)
        kind = environment or wp.type.environment
        if kind not in CTG_ENVIRONMENTS:
            raise InputError(
                f"waypoint {name} is type {int(wp.type)} ({wp.type.environment}): it is flown "
                "without a cost-to-go map; choose an environment (urban or terrain) to map it anyway")
        env = self.env
        if kind == "urban" and not isinstance(self.terrain, FlatTerrain):
            # thesis §4.3.1: urban waypoints fly over flat ground, here the ground at the waypoint
            ground = float(self.terrain.height_ft(wp.north_ft, wp.east_ft))
            env = Environment(FlatTerrain(ground), self.env.buildings, self.env.zones)
        start = self.leg_start_ft(name) if from_ft is None else np.asarray(from_ft, float)
        ctg = self.mission.params.ctg
        if margin_ft is not None:
            profile = replace(ctg.profile(kind), margin_ft=float(margin_ft))
            ctg = replace(ctg, urban=profile) if kind == "urban" else replace(ctg, terrain=profile)
        return build_ctg_map(env, start, self.position_ft(wp), ctg, kind)
