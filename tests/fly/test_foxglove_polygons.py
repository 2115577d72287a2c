"""Polygon buildings in the Foxglove scene: extruded triangle lists (roof with its holes,
walls), and their outlines in the report's figures."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from foxglove_schemas_protobuf.Color_pb2 import Color

from ctgplan.missions.geodesy import FT_PER_M
from ctgplan.reports.log.foxglove import prism


def test_a_courtyard_prism_has_the_roof_area_and_every_wall():
    ring = [(0, 0), (0, 300), (300, 300), (300, 0)]
    hole = [(100, 100), (100, 200), (200, 200), (200, 100)]
    geom = shapely.Polygon(ring, [hole])
    tri = prism(geom, 10.0, 90.0, Color(r=1, g=1, b=1, a=1))
    pts = np.array([[p.x, p.y, p.z] for p in tri.points]) * FT_PER_M      # back to feet
    assert len(pts) % 3 == 0
    t = pts.reshape(-1, 3, 3)
    roof = t[np.all(np.isclose(t[:, :, 2], 90.0), axis=1)]
    walls = t[~np.all(np.isclose(t[:, :, 2], 90.0), axis=1)]
    u, v = roof[:, 1, :2] - roof[:, 0, :2], roof[:, 2, :2] - roof[:, 0, :2]
    area = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum()
    assert area == pytest.approx(300 * 300 - 100 * 100, rel=1e-9)       # the courtyard left open
    assert len(walls) == 2 * (4 + 4)                                    # two triangles per edge
    assert set(np.round(walls[:, :, 2].ravel(), 6)) == {10.0, 90.0}
    # ENU: x is east, y is north
    assert pts[:, 0].max() == pytest.approx(300.0) and pts[:, 1].max() == pytest.approx(300.0)
