"""Planner parameters: frozen, validated, every value with its unit in its name.

A parameter set is a tree of frozen dataclasses (pydantic dataclasses: real
``dataclasses`` that validate on construction, forbid unknown keys and NaN).
The built-in set ``renegade`` holds the thesis's values; a mission overrides
any of them under ``planner:`` and ``ctgplan`` reports an unknown or invalid
key with its full path (``planner.ctg.urban.spacing_ft``).
"""

from __future__ import annotations

import dataclasses
from types import MappingProxyType
from typing import Annotated, Any, Mapping

from pydantic import ConfigDict, Field, TypeAdapter, ValidationError
from pydantic.dataclasses import dataclass

_CONFIG = ConfigDict(extra="forbid", allow_inf_nan=False, strict=False)

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]


@dataclass(frozen=True, config=_CONFIG)
class CtgProfile:
    """How a window of operation is decomposed (thesis §2.2, §4.3.2).

    spacing_ft: node spacing in open space (the coarse cells), ft.
    refine: near obstacles the spacing is ``spacing_ft / refine`` (1 = uniform).
    n_layers: number of horizontal layers of nodes.
    margin_ft: horizontal margin of the window around its two end points, ft.
    vertical_margin_ft: layers span the end points' altitudes +/- this, ft.
    """

    spacing_ft: Positive = 50.0
    refine: Annotated[int, Field(ge=1, le=8)] = 2
    n_layers: Annotated[int, Field(ge=1, le=200)] = 8
    margin_ft: NonNegative = 500.0
    vertical_margin_ft: NonNegative = 100.0


@dataclass(frozen=True, config=_CONFIG)
class CtgParams:
    """The cost-to-go map (thesis §2.3).

    fast_speed_fps: reference speed of nodes in open space, ft/s.
    slow_speed_fps: reference speed of nodes near obstacles, ft/s.
    climb_speed_fps: vertical reference speed, ft/s; an arc takes
        max(horizontal / node speed, vertical / climb speed) seconds.
    near_obstacle_ft: a node within this horizontal distance of an obstacle
        (one that reaches its altitude) is "near": fine spacing, slow speed.
    clearance_ft: nodes closer than this to a building or no-fly zone are
        dropped (raised to half the longest arc so that no arc cuts a corner).
    terrain_clearance_ft: nodes less than this above the ground are dropped.
    max_window_area_ft2: largest allowed window (thesis: checked before use).
    max_nodes: largest allowed number of lattice points in a window.
    urban, terrain: decomposition of windows toward urban (types 1, 6) and
        terrain (types 2, 7) waypoints; terrain windows are typically smaller,
        finer and have more layers.
    """

    fast_speed_fps: Positive = 100.0
    slow_speed_fps: Positive = 40.0
    climb_speed_fps: Positive = 10.0
    near_obstacle_ft: NonNegative = 100.0
    clearance_ft: NonNegative = 20.0
    terrain_clearance_ft: NonNegative = 30.0
    max_window_area_ft2: Positive = 4.0e8
    max_nodes: Annotated[int, Field(gt=0)] = 20_000_000
    urban: CtgProfile = CtgProfile()
    terrain: CtgProfile = CtgProfile(spacing_ft=50.0, refine=2, n_layers=12,
                                     margin_ft=300.0, vertical_margin_ft=300.0)

    def profile(self, environment: str) -> CtgProfile:
        """The decomposition for a waypoint environment ('urban' or 'terrain')."""
        return self.terrain if environment == "terrain" else self.urban


@dataclass(frozen=True, config=_CONFIG)
class Params:
    """Every tunable of the planner, grouped by subsystem."""

    ctg: CtgParams = CtgParams()


PARAMETER_SETS: Mapping[str, Params] = MappingProxyType({"renegade": Params()})

_ADAPTER = TypeAdapter(Params)


def params_to_dict(params: Params) -> dict[str, Any]:
    return dataclasses.asdict(params)


def deep_merge(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` applied key by key, recursing into mappings."""
    out = dict(base)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def apply_overrides(base: Params, overrides: Mapping[str, Any]
                    ) -> tuple[Params | None, list[tuple[tuple[str | int, ...], str, Any]]]:
    """Validate ``base`` + ``overrides``.

    Returns the new parameters (None when invalid) and a list of
    ``(location, message, value)`` for every problem found.
    """
    merged = deep_merge(params_to_dict(base), overrides)
    try:
        return _ADAPTER.validate_python(merged), []
    except ValidationError as exc:
        return None, [(tuple(e["loc"]), e["msg"], e.get("input")) for e in exc.errors()]
