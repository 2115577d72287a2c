# A terrain leg (type 2, 150 ft AGL) up the Jacksboro ridge on the real DEM: a local waypoint
# in sight whose straight line clears the slope, while the plan, covering the ground faster
# than it can climb, would not (tests/fly/test_physics.py).
name: ridge_climb
description: One terrain leg up the Jacksboro ridge at 150 ft AGL.
origin: {lat: 36.58, lon: -84.315}
terrain: {file: ../../../missions/examples/terrain/jacksboro_n36_w085.dt1}
vehicle: renegade
start: {lat: 36.5800, lon: -84.3150, alt_ft: 0, alt_ref: agl}
takeoff: normal
waypoints:
  - {name: R01, type: 2, lat: 36.585, lon: -84.300, alt_ft: 150, alt_ref: agl}
landing: normal
