"""What the closed loop yields: frozen records, in time order, for the log and the summary.

Everything here is simulated (bit-for-bit reproducible from mission + seed)
except the fields named ``wall_*``: wall-clock measurements, which the log
keeps on their own topic.
"""

from __future__ import annotations

from dataclasses import dataclass

from numpy.typing import NDArray

from .ctg_cache import MapComputed
from .lower_bound import LegBound
from .monitor import Incursion
from .phases import Transition


@dataclass(frozen=True)
class Samples:
    """Truth samples over one planning step (every substep), with their clearances."""

    t_s: NDArray             # (n,)
    states: NDArray          # (n, 9)
    command: NDArray         # (3,) held over the step
    wind_fps: NDArray        # (n, 2)
    phase: str
    building_ft: NDArray     # (n,) clearance to the nearest building
    zone_ft: NDArray
    terrain_ft: NDArray      # height above the ground
    saturated: NDArray | None = None   # (n,) int: the envelope's flags (truth.SAT_BITS), 0 = free


@dataclass(frozen=True)
class SolveRecord:
    formulation: str
    status: str
    solver: str
    objective: float
    arrival_step: int | None
    n_vars: int
    n_binaries: int
    n_rows: int
    iterations: int
    hinted: bool
    message: str
    wall_build_s: float
    wall_solve_s: float


@dataclass(frozen=True, kw_only=True)
class StepRecord:
    """One planning step: the task, the solves, the command chosen for the next step."""

    t_s: float
    phase: str
    waypoint: str | None
    task: str                        # go | through | contour | none
    predicted: NDArray               # (9,) state predicted for t + dt
    goal_ft: NDArray | None          # the local waypoint (first goal) of the step
    speed_bound_fps: float | None
    plan_states: NDArray | None      # (H+1, 9) from the predicted state
    solves: tuple[SolveRecord, ...]
    command: NDArray                 # applied from t + dt
    fallback: str | None             # None, or: plan | hover
    message: str = ""
    disturbance_fps2: NDArray | None = None   # (2,) the push the plan carried (north, east)
    damp_first: bool | None = None    # contour: the motion across the plane damped first
    wind_error_fps: float | None = None   # the wind margin kept off the airspeed, ft/s
    wall_task_s: float = 0.0          # the rest: local goal, free region, hint, fallback
    wall_maps_s: float = 0.0          # CTG maps the step waited for
    wall_total_s: float = 0.0         # the whole step: task, maps, builds, solves, fallback
    wall_ahead_s: float = 0.0         # CTG maps computed ahead in the step (not in the total)


@dataclass(frozen=True)
class EventRecord:
    t_s: float
    description: str
    maps_dropped: tuple[str, ...] = ()
    seen: tuple[str, ...] = ()        # a sensor's sighting: the buildings that entered the planner's world


@dataclass(frozen=True)
class TransitionRecord:
    t_s: float
    transition: Transition


@dataclass(frozen=True)
class LegRecord:
    """A leg begins: the lower bound of its flight time (``planner.lower_bound``)."""

    t_s: float
    waypoint: str
    bound: LegBound


@dataclass(frozen=True)
class MapRecord:
    t_s: float
    note: MapComputed


@dataclass(frozen=True)
class IncursionRecord:
    incursion: Incursion


@dataclass(frozen=True)
class Outcome:
    status: str              # completed | aborted | timed_out | trapped | interrupted
    t_s: float
    reason: str = ""


Record = (Samples | StepRecord | EventRecord | TransitionRecord | LegRecord | MapRecord | IncursionRecord
          | Outcome)
