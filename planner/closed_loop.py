"""The closed-loop simulation of a whole mission (thesis §4.3.2): a plain loop of records.

Every ``step_s`` (1 s) at time t, on the measured truth state x(t):

1. **events** due at t are applied (new obstacles drop the CTG maps whose
   window they touch); with a ``sensor:``, a look adds the buildings it sees to the
   planner's world (:mod:`.knowledge`), the truth being flown and monitored;
2. **phases** move on (arrivals, landing stages, touchdown: :mod:`.phases`);
3. **step**: one planning step (:mod:`.step`: predict, task, hint, solve,
   fallback) gives the command flown from t + dt; ``max_consecutive_failures``
   failed steps in a row abort the mission;
4. **integrate** the truth over [t, t + dt] in ``substep_s`` substeps with wind
   and gusts (:func:`.truth.integrate`);
5. **monitor** every sample (clearances and incursions: :mod:`.monitor`).

Nothing here reads files or writes logs: the caller consumes the records.
Results do not depend on the machine: single-threaded solves with a node
limit; the wall-clock limit is only a safety net (a solve that hits it is
marked, its message says so).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from numpy.typing import NDArray

from ..missions.errors import CtgplanError
from ..terrain.world import World
from .ctg_cache import CtgCache
from .events import Change, apply_event
from .knowledge import Knowledge
from .lower_bound import mission_leg_bound
from .monitor import clearances, incursions
from .phases import Phases
from .records import (
    EventRecord,
    IncursionRecord,
    LegRecord,
    MapRecord,
    Outcome,
    Record,
    Samples,
    TransitionRecord,
)
from .step import PlanningStep
from .trapped import TrapWatch
from .truth import Wind, integrate
from .vehicle import N_STATES, POS

GROUND_CONTACT_FT = 0.5      # below the ground by more than this: a terrain incursion


def initial_state(world: World) -> NDArray:
    x = np.zeros(N_STATES)
    x[POS] = world.position_ft(world.mission.start)
    return x


class Flight:
    """A mission being flown: iterate :meth:`records`; ``world`` is the current world
    (after the events applied so far), for whoever draws it.

    ``cache`` may hold maps computed before flight (by ``validate``); they are
    used as they are and logged at the first step.
    """

    def __init__(self, world: World, seed: int = 0, cache: CtgCache | None = None) -> None:
        self.world, self.seed = world, seed
        self.cache = CtgCache() if cache is None else cache

    def records(self) -> Iterator[Record]:
        """Fly ``world.mission``; yields records in time order, ending with an :class:`Outcome`."""
        truth = self.world
        know = Knowledge(truth, self.seed)
        if know.sensing is not None:          # maps checked before flight may hold unseen buildings
            self.cache.invalidate(know.hidden_footprints(truth))
        world = know.known                    # the planner's world; the truth is flown and monitored
        params = world.mission.params
        dt = params.milp.step_s
        phases, planner = Phases(world), PlanningStep(params, self.cache)
        wind = Wind(params, self.seed)
        events = sorted(world.mission.events, key=lambda e: e.at_s)
        x, command, recent = initial_state(world), np.zeros(3), None
        bounded: int | None = None          # the leg whose lower bound was logged last
        progress = TrapWatch()
        k = 0
        while True:
            t = k * dt
            while events and events[0].at_s <= t + 1e-9:                  # 1. events
                ev = events.pop(0)
                try:
                    truth, change = apply_event(truth, ev)
                except CtgplanError as exc:
                    yield Outcome("aborted", t, f"event at {ev.at_s:g} s: {exc}")
                    return
                self.world = truth
                world, visible = know.event(truth, ev)
                dropped = self.cache.invalidate(change.footprints) if change.footprints and visible else []
                if change.kind == "parameters":
                    planner.reconfigure(world.mission.params)
                    wind.reconfigure(world.mission.params)
                phases.on_change(world, change, x)
                yield EventRecord(t, change.description, tuple(dropped))
            seen, prints = know.look(truth, t, x)                               # 1b. sensor
            if seen:
                world = know.known
                dropped = self.cache.invalidate(prints)
                planner.forget_plan()
                sighting = Change("obstacles", "sensor sees " + ", ".join(seen), prints)
                phases.on_change(world, sighting, x)
                yield EventRecord(t, sighting.description, tuple(dropped), tuple(seen))
            for tr in phases.advance(world, x, recent):                       # 2. phases
                yield TransitionRecord(t, tr)
            leg = phases.leg_index
            if leg is not None and leg != bounded and leg < len(world.mission.waypoints):
                bounded = leg
                try:
                    yield LegRecord(t, world.mission.waypoints[leg].name, mission_leg_bound(truth, leg, x))
                except CtgplanError:        # a point off the terrain: validate says so; no bound
                    pass
            end = self._ended(world, phases, x, t)
            why = progress.trapped(world, phases, x, t) if end is None else None
            if why is not None:
                end = Outcome("trapped", t, why)
            if end is not None:
                yield end
                return
            try:                                                              # 3. step
                step = planner.plan(world, phases, x, command, t, k)
            except CtgplanError as exc:
                yield from (MapRecord(t, note) for note in planner.take_notes())
                yield Outcome("aborted", t, str(exc))
                return
            yield from (MapRecord(t, note) for note in planner.take_notes())
            waypoint = phases.current(world)
            yield step.record(phases.phase, waypoint.name if waypoint else None)
            if planner.failures >= world.mission.params.guidance.max_consecutive_failures:
                yield Outcome("aborted", t, f"{planner.failures} planning failures in a row "
                              f"(last: {step.plan.message})")
                return
            flown = integrate(planner.models.truth, wind, x, command, t, dt)  # 4. integrate
            x, recent = flown.end, flown.states
            planner.observe(step.predicted, x)
            c = clearances(truth.env, flown.states)                           # 5. monitor
            yield Samples(flown.t_s, flown.states, command.copy(), flown.wind_fps, phases.phase,
                          c.building_ft, c.zone_ft, c.terrain_ft, flown.saturated)
            for inc in incursions(c, flown.t_s, flown.states, GROUND_CONTACT_FT):
                yield IncursionRecord(inc)
            command, k = step.command, k + 1

    @staticmethod
    def _ended(world: World, phases: Phases, x: NDArray, t: float) -> Outcome | None:
        if phases.done:
            return Outcome("completed", t)
        limit = world.mission.params.simulation.max_sim_s
        if t >= limit:
            return Outcome("timed_out", t, f"simulated-time limit of {limit:g} s reached "
                           f"{phases.describe(world, x)}")
        return None
