"""Random cities: missions nobody tuned the planner for, to test its guarantees on.

:func:`random_city` turns a seed into a mission document (the mapping a mission
YAML file holds): a grid of city blocks of random sizes between streets 15-80
ft wide, each block one polygon building (an L-shaped or notched one at times,
a courtyard in some) or split into several, heights 15-200 ft with a share of
roofs lower than the waypoints, and waypoints at random points of free space
20-150 ft above the ground, the vehicle starting in the air. The same seed
gives the same city on every machine (NumPy's PCG64 generator).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

STREET_FT = (15.0, 80.0)
HEIGHT_FT = (15.0, 200.0)
ALT_AGL_FT = (20.0, 150.0)
MIN_PART_FT = 10.0           # the narrowest part of a split block


@dataclass(frozen=True)
class CitySize:
    """How big a city: blocks per side, block sides (ft), waypoints."""

    blocks: tuple[int, int] = (3, 4)
    block_ft: tuple[float, float] = (120.0, 320.0)
    waypoints: tuple[int, int] = (2, 3)


SIZES = {"small": CitySize((2, 3), (100.0, 240.0), (1, 2)),
         "medium": CitySize(),
         "large": CitySize((5, 8), (150.0, 400.0), (3, 5))}


def random_city(seed: int, size: str | CitySize = "small", clearance_ft: float = 20.0,
                low_roof_share: float = 0.35) -> dict[str, Any]:
    """A mission document for the city of ``seed``; waypoints keep ``clearance_ft`` + 10 ft
    from every building in 3-D."""
    s = SIZES[size] if isinstance(size, str) else size
    rng = np.random.default_rng(seed)
    rows, cols = (int(rng.integers(s.blocks[0], s.blocks[1] + 1)) for _ in range(2))
    north = _edges(rng, rows, s.block_ft)
    east = _edges(rng, cols, s.block_ft)
    buildings: list[dict[str, Any]] = []
    for i in range(rows):
        for j in range(cols):
            lot = (north[i][0], east[j][0], north[i][1], east[j][1])
            buildings += _block(rng, lot, f"B{i}-{j}", low_roof_share)
    prisms = [(shapely.Polygon(b["outline_ft"], b.get("holes")), float(b["height_ft"])) for b in buildings]
    extent = (north[0][0] - 60.0, east[0][0] - 60.0, north[-1][1] + 60.0, east[-1][1] + 60.0)
    n_wp = int(rng.integers(s.waypoints[0], s.waypoints[1] + 1))
    points = _free_points(rng, n_wp + 1, prisms, extent, clearance_ft + 10.0)
    start, wps = points[0], points[1:]
    return {
        "name": f"city-{seed}",
        "description": f"A random city ({rows} x {cols} blocks, {len(buildings)} buildings), seed {seed}.",
        "origin": {"lat": 40.0, "lon": -75.0},
        "terrain": {"flat_alt_ft": 0},
        "vehicle": "renegade",
        "start": {"north_ft": start[0], "east_ft": start[1], "alt_ft": start[2], "alt_ref": "agl"},
        "buildings": buildings,
        "waypoints": [{"name": f"W{k + 1}", "type": int(rng.choice([1, 6])) if k < len(wps) - 1 else 1,
                       "north_ft": p[0], "east_ft": p[1], "alt_ft": p[2], "alt_ref": "agl"}
                      for k, p in enumerate(wps)],
    }


def _edges(rng: np.random.Generator, n: int, block_ft: tuple[float, float]) -> list[tuple[float, float]]:
    """``n`` blocks along one axis: (start, end) ft, streets of random width between them."""
    out, at = [], 0.0
    for _ in range(n):
        size = float(rng.uniform(*block_ft))
        out.append((round(at, 1), round(at + size, 1)))
        at += size + float(rng.uniform(*STREET_FT))
    return out


def _height(rng: np.random.Generator, low_roof_share: float) -> float:
    if rng.random() < low_roof_share:
        return round(float(rng.uniform(HEIGHT_FT[0], 45.0)), 1)
    return round(float(np.exp(rng.uniform(np.log(45.0), np.log(HEIGHT_FT[1])))), 1)


def _block(rng: np.random.Generator, lot: tuple[float, float, float, float], name: str,
           low_roof_share: float) -> list[dict[str, Any]]:
    """One block: a single building (plain, notched or with a courtyard) or 2-4 parts."""
    n0, e0, n1, e1 = lot
    kind = rng.choice(["whole", "courtyard", "notched", "split"], p=[0.25, 0.2, 0.2, 0.35])
    if kind == "split":
        parts = int(rng.integers(2, 5))
        cuts = np.sort(rng.uniform(0.25, 0.75, parts - 1))
        along_north = (n1 - n0) >= (e1 - e0)
        lo, hi = (n0, n1) if along_north else (e0, e1)
        bounds = [lo, *(lo + c * (hi - lo) for c in cuts), hi]
        gap = float(rng.uniform(0.0, 12.0))            # a passage between parts, or none
        out = []
        for k in range(parts):
            a, b = bounds[k] + (gap / 2 if k else 0.0), bounds[k + 1] - (gap / 2 if k < parts - 1 else 0.0)
            height = _height(rng, low_roof_share)
            if b - a < MIN_PART_FT:          # two cuts that close: open ground there instead
                continue
            sub = (a, e0, b, e1) if along_north else (n0, a, n1, b)
            out.append(_building(f"{name}-{k + 1}", _rect(*sub), None, height))
        return out
    ring = _rect(n0, e0, n1, e1)
    holes = None
    if kind == "courtyard" and min(n1 - n0, e1 - e0) > 120.0:
        inset = float(rng.uniform(0.25, 0.35)) * min(n1 - n0, e1 - e0)
        holes = [_rect(n0 + inset, e0 + inset, n1 - inset, e1 - inset)]
    elif kind == "notched":
        fn, fe = float(rng.uniform(0.3, 0.6)), float(rng.uniform(0.3, 0.6))
        cn, ce = n1 - fn * (n1 - n0), e1 - fe * (e1 - e0)
        ring = [[n0, e0], [n0, e1], [cn, e1], [cn, ce], [n1, ce], [n1, e0]]
    return [_building(name, ring, holes, _height(rng, low_roof_share))]


def _rect(n0: float, e0: float, n1: float, e1: float) -> list[list[float]]:
    return [[n0, e0], [n0, e1], [n1, e1], [n1, e0]]


def _building(name: str, ring: list[list[float]], holes: list[list[list[float]]] | None,
              height_ft: float) -> dict[str, Any]:
    b: dict[str, Any] = {"name": name, "outline_ft": _ring(ring), "height_ft": float(height_ft)}
    if holes:
        b["holes"] = [_ring(h) for h in holes]
    return b


def _ring(ring: list[list[float]]) -> list[list[float]]:
    return [[round(float(n), 1), round(float(e), 1)] for n, e in ring]


def prism_distance_ft(prisms: list[tuple[shapely.Polygon, float]], p: np.ndarray) -> np.ndarray:
    """3-D distance of each point (N, 3) to the nearest prism (footprint, top ft above a
    flat ground at 0): horizontal beside a building, slanted or straight up above it."""
    p = np.atleast_2d(p)
    pts = shapely.points(p[:, 0], p[:, 1])
    out = np.full(len(p), np.inf)
    for fp, top in prisms:
        h = shapely.distance(fp, pts)
        d = np.where(p[:, 2] > top, np.hypot(h, p[:, 2] - top), h)
        out = np.minimum(out, d)
    return out


def _free_points(rng: np.random.Generator, n: int, prisms: list[tuple[shapely.Polygon, float]],
                 extent: tuple[float, float, float, float], clearance_ft: float,
                 min_spacing_ft: float = 250.0) -> list[list[float]]:
    """``n`` random points 20-150 ft above the ground keeping ``clearance_ft`` from every
    prism, at least ``min_spacing_ft`` apart (horizontally) where the city allows."""
    n0, e0, n1, e1 = extent
    out: list[list[float]] = []
    spacing = min_spacing_ft
    for attempt in range(20_000):
        if len(out) == n:
            break
        if attempt and attempt % 2_000 == 0:
            spacing *= 0.7                       # a crowded city: allow closer points
        q = np.array([rng.uniform(n0, n1), rng.uniform(e0, e1), rng.uniform(*ALT_AGL_FT)])
        if prism_distance_ft(prisms, q[None])[0] < clearance_ft:
            continue
        if any(np.hypot(q[0] - o[0], q[1] - o[1]) < spacing for o in out):
            continue
        out.append([round(float(v), 1) for v in q])
    if len(out) < n:
        raise ValueError("no room for the waypoints in this city")
    return out
