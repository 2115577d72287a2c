# The issue-16 speed benchmark's long terrain route: 11 waypoints on a 34 km loop over the
# real Jacksboro DEM (types 2/7/5/4: terrain and contour, hover and transition), no
# obstacles, every waypoint 150 ft AGL (a contour leg entered far above its band stalls: see
# docs/benchmarks.md); flown by tests/bench/speed.py for its real-time factor and peak memory.
name: jacksboro_route
description: A 34 km terrain and contour route over the Jacksboro fault valley (benchmark).
origin: {lat: 36.58, lon: -84.315}
terrain: {file: ../../../missions/examples/terrain/jacksboro_n36_w085.dt1}
vehicle: renegade
start: {lat: 36.5800, lon: -84.3150, alt_ft: 0, alt_ref: agl}
takeoff: normal
waypoints:
  - {name: R01, type: 2, lat: 36.585, lon: -84.300, alt_ft: 250, alt_ref: agl}
  - {name: R02, type: 7, lat: 36.605, lon: -84.270, alt_ft: 250, alt_ref: agl}
  - {name: R03, type: 5, lat: 36.630, lon: -84.250, alt_ft: 150, alt_ref: agl}
  - {name: R04, type: 4, lat: 36.650, lon: -84.220, alt_ft: 250, alt_ref: agl}
  - {name: R05, type: 7, lat: 36.640, lon: -84.190, alt_ft: 250, alt_ref: agl}
  - {name: R06, type: 5, lat: 36.615, lon: -84.165, alt_ft: 250, alt_ref: agl}
  - {name: R07, type: 2, lat: 36.590, lon: -84.150, alt_ft: 250, alt_ref: agl}
  - {name: R08, type: 7, lat: 36.565, lon: -84.170, alt_ft: 250, alt_ref: agl}
  - {name: R09, type: 5, lat: 36.545, lon: -84.200, alt_ft: 250, alt_ref: agl}
  - {name: R10, type: 4, lat: 36.550, lon: -84.235, alt_ft: 250, alt_ref: agl}
  - {name: R11, type: 2, lat: 36.565, lon: -84.265, alt_ft: 250, alt_ref: agl}
landing: normal
