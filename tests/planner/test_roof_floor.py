"""The floor a plan keeps over the roofs beside and under its sight line (free_region)."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from ctgplan.missions.model import Building
from ctgplan.planner.free_region import free_region, roof_floor
from ctgplan.terrain.dem import FlatTerrain
from ctgplan.terrain.obstacles import Environment

CLEARANCE_FT = 20.0


def _floor_at(floor, p_ne):
    c, off = floor
    return float(np.asarray(c)[:2] @ np.asarray(p_ne, float) - off)     # c_up = -1


def test_a_level_line_over_a_low_roof_keeps_the_clearance_above_it():
    # flown north at 100 ft over a 50 ft roof: the floor is level, at 100 - (100 - 70) = 70 ft
    a, b = np.array([0.0, 0.0, 100.0]), np.array([400.0, 0.0, 100.0])
    c, off = roof_floor(a, b, np.array([shapely.box(150, -30, 250, 30)]), np.array([50.0]),
                        CLEARANCE_FT)
    assert np.allclose(c, [0.0, 0.0, -1.0])
    assert _floor_at((c, off), [0, 0]) == 70.0 == _floor_at((c, off), [400, 0])


def test_a_descending_line_is_lowered_to_the_tightest_roof_and_never_above_itself():
    # from 120 ft down to 60 ft over 600 ft; a 60 ft roof at 200-300 ft along: the line is
    # at 120 - 0.1 * 320 = 88 ft at the far edge of its span grown by the clearance, so the
    # floor is the line lowered by 88 - 80 = 8 ft
    a, b = np.array([0.0, 0.0, 120.0]), np.array([600.0, 0.0, 60.0])
    floor = roof_floor(a, b, np.array([shapely.box(200, 10, 300, 50)]), np.array([60.0]),
                       CLEARANCE_FT)
    assert abs(_floor_at(floor, [0, 0]) - 112.0) < 1e-9
    assert abs(_floor_at(floor, [320, 0]) - 80.0) < 1e-9
    # a roof the line passes lower over than the clearance: the floor is the line itself
    tight = roof_floor(a, b, np.array([shapely.box(200, 10, 300, 50)]), np.array([75.0]),
                       CLEARANCE_FT)
    assert abs(_floor_at(tight, [0, 0]) - 120.0) < 1e-9 and abs(_floor_at(tight, [600, 0]) - 60.0) < 1e-9


def test_the_region_of_a_line_past_low_roofs_has_a_floor_and_walls_for_the_tall_ones():
    env = Environment(FlatTerrain(0.0), (Building("LOW", 200.0, 0.0, 80.0, 80.0, 40.0),
                                         Building("TALL", 200.0, 150.0, 80.0, 80.0, 300.0)))
    r = free_region(env, np.array([0.0, 0.0, 100.0]), np.array([400.0, 0.0, 100.0]), 1000.0,
                    CLEARANCE_FT)
    # the 40 ft roof's clearance (60 ft) is below what a plan flying at 100 ft comes down to
    # (100 ft less the clearance): no floor; aiming at 50 ft past a turn, one at 60 ft
    assert r is not None and r.floor is None
    r = free_region(env, np.array([0.0, 0.0, 100.0]), np.array([400.0, 0.0, 100.0]), 1000.0,
                    CLEARANCE_FT, aim_z_ft=50.0)
    assert r is not None and r.floor is not None
    assert abs(_floor_at(r.floor, [200, 0]) - 60.0) < 1e-9          # 40 ft roof + 20 ft
    # the tall one bars its side: a wall half-plane at its face less the clearance
    assert len(r.offsets_ft) == 1 and np.allclose(r.normals_ne[0], [0.0, 1.0])
    assert abs(r.offsets_ft[0] - (110.0 - CLEARANCE_FT)) < 1e-9
    rows, offs = r.rows()
    assert rows.shape == (2, 3) and rows[-1, 2] == -1.0 and np.all(rows[:-1, 2] == 0.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_every_roof_near_the_line_keeps_the_clearance_under_the_floor_and_the_line_is_above_it(seed):
    rng = np.random.default_rng(seed)
    a = np.r_[0.0, 0.0, rng.uniform(60, 200)]
    b = np.r_[rng.uniform(-500, 500, 2), rng.uniform(60, 200)]
    parts, tops = [], []
    length = float(np.hypot(*b[:2]))
    for _ in range(rng.integers(1, 6)):
        s = rng.uniform(0, 1)
        c = b[:2] * s + rng.uniform(-15, 15, 2)
        half = rng.uniform(5, 40, 2)
        line_z = a[2] + s * (b[2] - a[2])
        parts.append(shapely.box(c[0] - half[0], c[1] - half[1], c[0] + half[0], c[1] + half[1]))
        tops.append(line_z - CLEARANCE_FT - rng.uniform(0, 80))
    floor = roof_floor(a, b, np.array(parts), np.array(tops), CLEARANCE_FT)
    for t in np.linspace(0, 1, 41):           # the sight line lies on or above the floor
        p = a + t * (b - a)
        assert p[2] >= _floor_at(floor, p[:2]) - 1e-6
    u = b[:2] / length if length > 1e-6 else np.zeros(2)
    for part, top in zip(parts, tops):          # every point of the line's plane over a roof
        corners = shapely.get_coordinates(part.buffer(CLEARANCE_FT))
        s = np.clip(corners @ u, 0, length)
        for p in np.c_[s] * u:
            assert _floor_at(floor, p) >= min(top + CLEARANCE_FT,
                                              a[2] + (b[2] - a[2]) * float(p @ u) / max(length, 1e-9)) - 1e-6
