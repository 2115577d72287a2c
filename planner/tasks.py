"""What one planning step must achieve (tasks) and what its solves produced (StepPlan).

The task builder (:mod:`.task_builder`) makes a task from the predicted state;
the task solver (:mod:`.task_solver`) builds, solves and reads back its MILPs:

- :class:`GoTask`: one goal (single-goal MILP, eqs. 2.1-2.33; ``stay`` for
  hover arrivals, eq. 1.19), optionally with a vertical speed range (take-off
  and landing rates, §4.3.1);
- :class:`ThroughTask`: pass the goals in order (multi-waypoint MILP, §3.1);
- :class:`ContourTask`: the terrain fit (§3.2.1) of the points along the
  line to the local goal, then the contour MILP (§3.2.2) in that plane;
- :class:`NoTask`: nothing the MILP can do (no CTG route): a planning failure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .milp.baseline import Face
from .milp.plan import Plan


@dataclass(frozen=True)
class Corridor:
    """A convex horizontal region the plan must stay in (soft): the half-planes
    ``normals_ne[k] . (north, east) <= offsets_ft[k]``."""

    normals_ne: NDArray           # (k, 2) unit normals, pointing out of the region
    offsets_ft: NDArray           # (k,)
    # a floor under the region (soft): c . (north, east, up) <= b, c's up coefficient -1
    floor: tuple[NDArray, float] | None = None

    def rows(self) -> tuple[NDArray, NDArray]:
        """(coefficients, offsets) of every half-space: (k, 2) horizontal ones alone, or
        (k + 1, 3) with the floor last (the horizontal ones' up coefficient 0)."""
        n, b = np.asarray(self.normals_ne, float).reshape(-1, 2), np.asarray(self.offsets_ft, float)
        if self.floor is None:
            return n, b
        c, off = self.floor
        return (np.vstack([np.column_stack([n, np.zeros(len(n))]), np.asarray(c, float)[None]]),
                np.r_[b, float(off)])

    @classmethod
    def band(cls, origin_ne_ft: NDArray, direction: NDArray, half_width_ft: float) -> Corridor:
        """``half_width_ft`` either side of the line through ``origin_ne_ft`` along the unit
        ``direction`` (no bound along the line)."""
        d = np.asarray(direction, float)
        n = np.array([-d[1], d[0]])
        o = np.asarray(origin_ne_ft, float)
        return cls(np.array([n, -n]), np.array([half_width_ft + n @ o, half_width_ft - n @ o]))


@dataclass(frozen=True)
class GoTask:
    goal_ft: NDArray
    max_speed_fps: float
    margin_h_ft: float
    margin_z_ft: float
    stay: bool
    vz_range_fps: tuple[float, float] | None = None
    corridor: Corridor | None = None
    obstacles: tuple[tuple[Face, ...], ...] = ()   # the obstacle MILP's (eqs. 1.41-1.47); () none
    corridor_after: tuple[Corridor, ...] = ()      # regions to turn into from ``corridor``, in order


@dataclass(frozen=True)
class ThroughTask:
    goals_ft: NDArray             # (n, 3)
    max_speed_fps: float
    margin_h_ft: float
    margin_z_ft: float


@dataclass(frozen=True, kw_only=True)
class ContourTask:
    origin_ne_ft: NDArray         # the plane starts at the predicted position
    direction_ne: NDArray         # unit vector toward the local goal
    goal_w_ft: float
    w_ft: NDArray                 # terrain points along the line
    ground_ft: NDArray
    height_ft: float              # above the modelled terrain
    margin_plus_ft: float
    margin_minus_ft: float
    max_segments: int
    max_speed_fps: float
    margin_w_ft: float
    margin_z_ft: float
    stay: bool
    cross_gain_per_s: float
    center_weight: float = 0.0
    plane_keep_fps2: float = 0.0      # the plane's plan keeps at least this of the circle
    damp_first: bool = False          # the motion across the plane is damped first

    @property
    def goal_ft(self) -> NDArray:
        ne = self.origin_ne_ft + self.goal_w_ft * self.direction_ne
        return np.array([ne[0], ne[1], float(self.ground_ft[-1]) + self.height_ft])


@dataclass(frozen=True)
class NoTask:
    """The step has nothing the MILP can do (no CTG route): a planning failure."""

    reason: str


Task = GoTask | ThroughTask | ContourTask


@dataclass(frozen=True)
class StepPlan:
    """What one step's solves produced: every plan, and the 3-D result when one succeeded."""

    plans: tuple[Plan, ...]
    states: NDArray | None        # (H+1, 9)
    inputs: NDArray | None        # (H, 3)
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.inputs is not None


def task_kind(task: Task | NoTask) -> str:
    """The log's name of a task: go | through | contour | none."""
    return {GoTask: "go", ThroughTask: "through", ContourTask: "contour"}.get(type(task), "none")


def task_goal(task: Task | NoTask) -> NDArray | None:
    """The step's local waypoint (the first goal of a pass-through task)."""
    if isinstance(task, GoTask):
        return np.asarray(task.goal_ft, float)
    if isinstance(task, ThroughTask):
        return np.asarray(task.goals_ft[0], float)
    if isinstance(task, ContourTask):
        return task.goal_ft
    return None

