"""Polygon buildings and zones in mission files, and GeoJSON obstacle files (OSM heights)."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest
import shapely

from ctgplan.missions import MissionError, parse_mission
from ctgplan.missions.geodesy import FT_PER_M
from ctgplan.missions.geojson import parse_length_ft
from ctgplan.missions.model import AddBuilding
from ctgplan.missions.outlines import outline_geometry

HEAD = textwrap.dedent("""\
    name: polygons
    origin: {lat: 60.1699, lon: 24.9384}
    start: {north_ft: 0, east_ft: 0, alt_ft: 0}
    waypoints:
      - {name: A, type: 1, north_ft: 1000, east_ft: 0, alt_ft: 100}
""")


def mission(extra: str, tmp_path: Path | None = None):
    return parse_mission(HEAD + textwrap.dedent(extra), file=Path("m.yaml"),
                         base_dir=tmp_path or Path.cwd())


def problems(extra: str, tmp_path: Path | None = None) -> list[str]:
    with pytest.raises(MissionError) as info:
        mission(extra, tmp_path)
    return info.value.report().splitlines()


def test_an_outline_in_feet_with_a_hole_and_one_in_lat_lon():
    m = mission("""\
        buildings:
          - name: courtyard
            height_ft: 90
            outline_ft: [[0, 0], [0, 400], [400, 400], [400, 0]]
            holes: [[[100, 100], [100, 300], [300, 300], [300, 100]]]
          - name: tower
            height_ft: 300
            outline_latlon: [[60.1710, 24.9384], [60.1710, 24.9390], [60.1714, 24.9387]]
        no_fly_zones:
          - {name: Z, outline_ft: [[2000, 0], [2000, 500], [2500, 250]]}
        events:
          - {at_s: 5, add_building: {name: pop, height_ft: 50, outline_ft: [[0, 900], [0, 950], [50, 925]]}}
    """)
    court, tower = m.buildings
    assert outline_geometry(court.outline).area == pytest.approx(400 * 400 - 200 * 200)
    assert not shapely.Point(200, 200).within(outline_geometry(court.outline))
    g = outline_geometry(tower.outline)
    assert 390 < g.bounds[0] < 410                 # 0.0011 deg north: about 401 ft
    assert m.no_fly_zones[0].outline is not None and m.no_fly_zones[0].radius_ft > 250
    assert isinstance(m.events[0].action, AddBuilding) and m.events[0].action.building.outline


@pytest.mark.parametrize("item, expected", [
    ("{name: X, height_ft: 9, outline_ft: [[0, 0], [0, 100], [100, 100]], north_ft: 5, east_ft: 5}",
     "drop north_ft, east_ft"),
    ("{name: X, height_ft: 9, north_ft: 0, east_ft: 0}", "a rectangle (length_ft and width_ft) or a polygon"),
    ("{name: X, height_ft: 9, outline_ft: [[0, 0], [100, 100], [0, 100], [100, 0]]}",
     "outline_ft: not a valid polygon: self-intersection at north 50.0 ft, east 50.0 ft"),
    ("{name: X, height_ft: 9, outline_ft: [[0, 0], [0, 100]]}", "outline_ft: expected at least 3 items, got 2"),
    ("{name: X, height_ft: 9, length_ft: 5, width_ft: 5, north_ft: 0, east_ft: 0, holes: [[[0, 0], [0, 1], [1, 1]]]}",
     "holes go with outline_ft or outline_latlon"),
])
def test_bad_polygon_buildings_name_item_and_field(item, expected):
    found = problems(f"buildings:\n  - {item}\n")
    assert any("buildings[0] (X)" in p and expected.lower() in p.lower() for p in found), found


def feature(geom, props=None, fid=None):
    out = {"type": "Feature", "geometry": geom, "properties": props or {}}
    if fid is not None:
        out["id"] = fid
    return out


def square(lon, lat, d=0.0003):
    return [[lon, lat], [lon + d, lat], [lon + d, lat + d], [lon, lat + d], [lon, lat]]


def write(tmp_path: Path, name: str, features) -> None:
    (tmp_path / name).write_text(json.dumps({"type": "FeatureCollection", "features": features}))


def test_geojson_buildings_take_osm_heights_and_count_the_defaults(tmp_path):
    write(tmp_path, "b.geojson", [
        feature({"type": "Polygon", "coordinates": [square(24.94, 60.171)]}, {"height": "12.5"}, "way/1"),
        feature({"type": "Polygon", "coordinates": [square(24.942, 60.171)]},
                {"height": "40 ft", "building:levels": "9"}, "way/2"),
        feature({"type": "MultiPolygon", "coordinates": [[square(24.944, 60.171)], [square(24.946, 60.171)]]},
                {"building:levels": "4"}, "relation/3"),
        feature({"type": "Polygon", "coordinates": [square(24.948, 60.171), square(24.9481, 60.1711, 0.0001)[::-1]]},
                {"building": "yes"}),
    ])
    m = mission("obstacle_files:\n  - {file: b.geojson, kind: buildings, storey_height_ft: 11}\n", tmp_path)
    heights = {b.name: b.height_ft for b in m.buildings}
    assert heights == pytest.approx({"way/1": 12.5 * FT_PER_M, "way/2": 40.0, "relation/3": 44.0,
                                     "b[3]": 30.0})
    assert len(outline_geometry(m.buildings[2].outline).geoms) == 2          # one building, two parts
    assert len(outline_geometry(m.buildings[3].outline).interiors) == 1     # a courtyard
    assert m.notes == ("b.geojson: 1 of 4 buildings have no height or building:levels; "
                       "they are 30 ft tall",)


def test_geojson_zones_are_polygons_or_points_with_a_radius(tmp_path):
    write(tmp_path, "z.geojson", [
        feature({"type": "Polygon", "coordinates": [square(24.94, 60.175, 0.003)]}, {"name": "park"}),
        feature({"type": "Point", "coordinates": [24.95, 60.18]}, {"radius": 100}, "heliport"),
    ])
    m = mission("obstacle_files:\n  - {file: z.geojson, kind: no_fly_zones}\n", tmp_path)
    park, heli = m.no_fly_zones
    assert park.name == "park" and park.outline is not None
    assert heli.name == "heliport" and heli.outline is None
    assert heli.radius_ft == pytest.approx(100 * FT_PER_M)


@pytest.mark.parametrize("geom, props, expected", [
    ({"type": "Point", "coordinates": [24.94, 60.17]}, {}, "a Point is not an obstacle"),
    ({"type": "LineString", "coordinates": [[24.94, 60.17], [24.95, 60.17]]}, {}, "a LineString is not"),
    ({"type": "MultiPoint", "coordinates": [[24.94, 60.17]]}, {}, "a MultiPoint is not"),
    ({"type": "MultiLineString", "coordinates": [[[24.94, 60.17], [24.95, 60.17]]]}, {},
     "a MultiLineString is not"),
    ({"type": "GeometryCollection", "geometries": []}, {}, "a GeometryCollection is not"),
    ({"type": "Polygon", "coordinates": [[[24.94, 60.17], [24.95, 60.171], [24.95, 60.17],
                                          [24.94, 60.171], [24.94, 60.17]]]}, {}, "self-intersection"),
    ({"type": "Polygon", "coordinates": [square(24.94, 60.17)]}, {"height": "12 storeys"},
     "unknown units 'storeys'"),
    ({"type": "Polygon", "coordinates": [square(24.94, 60.17)]}, {"building:levels": "4m"},
     "expected a number of levels"),
    ({"type": "Polygon", "coordinates": [square(60.17, 124.94)]}, {}, "latitude -90..90"),
    (None, {}, "no geometry"),
])
def test_bad_geojson_features_name_the_file_and_the_feature(tmp_path, geom, props, expected):
    write(tmp_path, "bad.geojson", [
        feature({"type": "Polygon", "coordinates": [square(24.93, 60.17)]}, {}, "way/7"),
        feature(geom, props, "way/8")])
    found = problems("obstacle_files:\n  - {file: bad.geojson, kind: buildings}\n", tmp_path)
    assert len(found) == 1
    assert "obstacle_files[0].file: bad.geojson feature 1 (id way/8): " in found[0]
    assert expected in found[0], found


def test_geojson_files_that_are_not_usable(tmp_path):
    (tmp_path / "notjson.geojson").write_text("{nope")
    (tmp_path / "list.geojson").write_text("[1, 2]")
    (tmp_path / "deep.geojson").write_text("[" * 100_000 + "]" * 100_000)
    for name, expected in (("notjson", "is not JSON"), ("list", "expected a GeoJSON"),
                           ("deep", "is not JSON"), ("missing", "GeoJSON file not found")):
        found = problems(f"obstacle_files:\n  - {{file: {name}.geojson, kind: buildings}}\n", tmp_path)
        assert expected in found[0], found


def test_geojson_names_may_not_clash_with_the_mission_file(tmp_path):
    write(tmp_path, "b.geojson", [feature({"type": "Polygon", "coordinates": [square(24.94, 60.171)]},
                                          {}, "B1")])
    found = problems("""\
        buildings: [{name: B1, north_ft: 0, east_ft: 500, length_ft: 9, width_ft: 9, height_ft: 9}]
        obstacle_files: [{file: b.geojson, kind: buildings}]
    """, tmp_path)
    assert "obstacle 'B1' is already named in this file" in found[0]


@pytest.mark.parametrize("value, feet", [
    ("12", 12 * FT_PER_M), (12, 12 * FT_PER_M), ("12 m", 12 * FT_PER_M), ("12m", 12 * FT_PER_M),
    ("40 ft", 40.0), ("40'", 40.0), ('12\'6"', 12.5), ("7,5", 7.5 * FT_PER_M)])
def test_osm_length_values(value, feet):
    assert parse_length_ft(value, "height") == pytest.approx(feet)
