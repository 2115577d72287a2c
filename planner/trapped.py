"""Is the flight still getting anywhere? The ``trapped`` outcome.

A planner that cannot see the way around an obstacle (the thesis's obstacle
MILP with the goal beyond its horizon, §1.1.2) flies into a pocket and hovers
there: the run should end as ``trapped``, said as such, not run on to its time
limit. A leg is trapped when its 3-D distance to the waypoint has not come
down by ``simulation.trapped_min_gain_ft`` below the best of the leg for
``simulation.trapped_after_s`` of flight, while the vehicle is farther than
``trapped_min_distance_ft`` from the waypoint (nearer, the arrival logic
decides). Only legs count: take-off, landing and holds do not; an event
(a moved waypoint, a pop-up obstacle) starts the count again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..terrain.world import World
from .phases import Phases
from .vehicle import POS


@dataclass
class TrapWatch:
    leg: int | None = None
    best_ft: float = np.inf
    since_s: float = 0.0
    world: World | None = None       # an event (a new world) starts the count again

    def trapped(self, world: World, phases: Phases, x: NDArray, t: float) -> str | None:
        """Why the run is trapped at ``t``, or None."""
        sim = world.mission.params.simulation
        wp = phases.current(world) if phases.phase == "leg" else None
        if sim.trapped_after_s <= 0 or wp is None:
            self.leg, self.best_ft, self.since_s = None, np.inf, t
            return None
        if phases.leg_index != self.leg or world is not self.world:
            self.leg, self.best_ft, self.since_s, self.world = phases.leg_index, np.inf, t, world
        try:
            d = float(np.linalg.norm(x[POS] - world.position_ft(wp)))
        except Exception:          # the waypoint off the terrain: the planner says so itself
            return None
        if d < self.best_ft - sim.trapped_min_gain_ft or d <= sim.trapped_min_distance_ft:
            self.best_ft, self.since_s = min(d, self.best_ft), t
            return None
        if t - self.since_s >= sim.trapped_after_s:
            return (f"no nearer {wp.name} by {sim.trapped_min_gain_ft:g} ft for "
                    f"{sim.trapped_after_s:g} s ({d:.0f} ft from it, best {self.best_ft:.0f} ft)")
        return None
