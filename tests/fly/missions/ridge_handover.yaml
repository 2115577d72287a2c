# A terrain transition (type 7) passed at speed into a contour leg (type 4) that begins
# with a climb of 270 ft in 1,000 ft up the Jacksboro ridge, on the real DEM (the 34 km
# benchmark route's R05 -> R06): the contour leg's speed bound acts only once the vehicle
# is past the transition, so without the handover speed it met the ridge at 100 ft/s
# and passed 12 ft above the ground (tests/fly/test_physics.py).
name: ridge_handover
description: A terrain transition into a contour leg up the Jacksboro ridge.
origin: {lat: 36.6435, lon: -84.2005}
terrain: {file: ../../../missions/examples/terrain/jacksboro_n36_w085.dt1}
vehicle: renegade
start: {lat: 36.6435, lon: -84.2005, alt_ft: 0, alt_ref: agl}
takeoff: fast
waypoints:
  - {name: R05, type: 7, lat: 36.640, lon: -84.190, alt_ft: 150, alt_ref: agl}
  - {name: R06, type: 4, lat: 36.615, lon: -84.165, alt_ft: 150, alt_ref: agl}
landing: none
