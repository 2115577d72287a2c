"""Local frame: lat/lon -> local feet -> lat/lon round trips, axes and scale."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ctgplan.missions.geodesy import LocalFrame


@settings(max_examples=40, deadline=None)
@given(lat0=st.floats(-80, 80), lon0=st.floats(-179, 179),
       north=st.floats(-20_000 * 3.2808, 20_000 * 3.2808),
       east=st.floats(-20_000 * 3.2808, 20_000 * 3.2808))
def test_round_trip_within_a_hundredth_of_a_foot_over_20_km(lat0, lon0, north, east):
    frame = LocalFrame(lat0, lon0)
    lat, lon = frame.to_geodetic(north, east)
    n2, e2 = frame.to_local(lat, lon)
    assert abs(n2 - north) < 0.01 and abs(e2 - east) < 0.01


def test_axes_are_north_and_east_in_international_feet():
    frame = LocalFrame(36.58, -84.17)
    n, e = frame.to_local([36.58, 36.59, 36.58], [-84.17, -84.17, -84.16])
    assert np.allclose([n[0], e[0]], 0.0, atol=1e-6)
    # 0.01 deg of latitude at 36.6 deg is 1,109.7 m (WGS84 meridian arc) = 3,640.8 ft
    assert abs(n[1] - 1109.74 / 0.3048) < 2.0 and abs(e[1]) < 1e-6
    # 0.01 deg of longitude is 1109.7 m * cos(36.58 deg) ~ 894 m = 2,933 ft
    assert 2920 < e[2] < 2945 and abs(n[2]) < 1.0


def test_frame_crs_is_azimuthal_equidistant_in_feet():
    crs = LocalFrame(34.6, -117.3).crs
    assert "Azimuthal Equidistant" in crs.coordinate_operation.method_name
    assert crs.axis_info[0].unit_name in ("foot", "international foot")
