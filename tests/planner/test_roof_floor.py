"""The floor a plan keeps over the roofs beside and under its sight line (free_region)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from ctgplan.missions.model import Building
from ctgplan.planner.free_region import free_region, line_floor, roof_floor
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


def test_the_line_floor_is_the_line_lowered_to_the_tightest_roof_and_never_above_itself():
    # from 120 ft down to 60 ft over 600 ft; a 60 ft roof at 200-300 ft along: the line is
    # at 120 - 0.1 * 320 = 88 ft at the far edge of its span grown by the clearance, so the
    # floor is the line lowered by 88 - 80 = 8 ft
    a, b = np.array([0.0, 0.0, 120.0]), np.array([600.0, 0.0, 60.0])
    floor = line_floor(a, b, np.array([shapely.box(200, 10, 300, 50)]), np.array([60.0]),
                       CLEARANCE_FT)
    assert abs(_floor_at(floor, [0, 0]) - 112.0) < 1e-9
    assert abs(_floor_at(floor, [320, 0]) - 80.0) < 1e-9
    # a roof the line passes lower over than the clearance: the floor is the line itself
    tight = line_floor(a, b, np.array([shapely.box(200, 10, 300, 50)]), np.array([75.0]),
                       CLEARANCE_FT)
    assert abs(_floor_at(tight, [0, 0]) - 120.0) < 1e-9 and abs(_floor_at(tight, [600, 0]) - 60.0) < 1e-9


def test_a_roof_beside_the_way_raises_the_floor_over_all_of_it_and_not_at_the_ends():
    # the line climbs from 100 ft (at 0, 0) to 130 ft (300 ft north); a 60 ft roof 40-140 ft
    # east of it, 0-100 ft north: the floor is >= 80 ft over the roof grown by 20 ft (20-160
    # ft east, -20-120 ft north), <= 100 ft at the start and <= 130 ft at the end. A plane
    # through the line (level across it) would hold 80 ft over the roof only along the
    # line's span; this one holds it behind the line's start too, where a corner is cut
    a, b = np.array([0.0, 0.0, 100.0]), np.array([300.0, 0.0, 130.0])
    roof = np.array([shapely.box(0, 40, 100, 140)])
    floor = roof_floor(a, b, roof, np.array([60.0]), CLEARANCE_FT)
    for n in (-20.0, 120.0):
        for e in (20.0, 160.0):
            assert _floor_at(floor, [n, e]) >= 80.0 - 1e-6
    assert _floor_at(floor, [0, 0]) <= 100.0 + 1e-6 and _floor_at(floor, [300, 0]) <= 130.0 + 1e-6
    # the lowest such plane in the corners' mean: level at 80 ft
    assert np.allclose(floor[0], [0.0, 0.0, -1.0], atol=1e-9) and floor[1] == pytest.approx(-80.0)
    # a roof reaching 5 ft from the line's start, 5 ft over it: the floor rises toward the
    # roof, 1 ft per ft east (the start at 100 ft, the roof's grown edge 5 ft east at 105 ft)
    near = roof_floor(a, b, np.array([shapely.box(-50, 25, 100, 125)]), np.array([85.0]), CLEARANCE_FT)
    assert _floor_at(near, [0, 0]) <= 100.0 + 1e-6 and _floor_at(near, [-70, 5]) >= 105.0 - 1e-6
    assert near[0][1] == pytest.approx(1.0)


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
    line = line_floor(a, b, np.array(parts), np.array(tops), CLEARANCE_FT)
    for part, top in zip(parts, tops):
        # every point within the clearance of a roof: over it by the clearance (or, where no
        # plane does that, the line floor's guarantee)
        for p in shapely.get_coordinates(part.buffer(CLEARANCE_FT)):
            if np.allclose(floor[0], line[0]) and floor[1] == line[1]:
                continue
            assert _floor_at(floor, p) >= top + CLEARANCE_FT - 1e-5
