# A real city: 446 OpenStreetMap buildings of central Helsinki (Kamppi, Kluuvi,
# Kruununhaka), polygon footprints with their courtyards. Heights come from
# the buildings' `height` and `building:levels` tags (10 ft a storey), and are
# 60 ft where OpenStreetMap has neither (292 of them: central Helsinki's blocks
# are mostly 5-8 storeys). The route threads between the blocks at 40 ft above
# the ground, below nearly every roof, so the cost-to-go map takes it along
# the streets. Data (c) OpenStreetMap contributors, ODbL 1.0 (osm/LICENSE.md),
# made from a real extract by make_helsinki.py.
name: helsinki
description: Urban waypoints through 446 real OpenStreetMap buildings of central Helsinki (polygons with courtyards).
origin: {lat: 60.1700, lon: 24.9440}
terrain: {flat_alt_ft: 30}      # no DEM of Helsinki ships offline: flat ground near sea level
vehicle: renegade
start: {north_ft: -950, east_ft: 180, alt_ft: 0, alt_ref: agl}
takeoff: normal
obstacle_files:
  - {file: osm/helsinki_buildings.geojson, kind: buildings, storey_height_ft: 10, default_height_ft: 60}
waypoints:
  - {name: KLUUVI, type: 6, north_ft: 100, east_ft: 840, alt_ft: 40, alt_ref: agl}
  - {name: KRUUNU, type: 1, north_ft: 1400, east_ft: 320, alt_ft: 40, alt_ref: agl}
  - {name: KAMPPI, type: 1, north_ft: -440, east_ft: -620, alt_ft: 40, alt_ref: agl}
landing: fast
planner:
  # keep low: the map's layers end 30 ft above the waypoints (70 ft above the
  # ground, too low to clear the 6-storey blocks), so the route goes along the
  # streets and over the low buildings only
  ctg: {urban: {vertical_margin_ft: 30}}
