# Jacksboro's contour leg to W3 in wind: from W2 (at rest, 200 ft above the ground) to
# the contour transition W3 of missions/examples/jacksboro.yaml, on the real DEM, in a
# 15 ft/s wind from 30 degrees with 3 ft/s gusts. The contour plane's plan took the
# whole acceleration circle, the damping across the plane got none, and the crosswind
# carried the vehicle off the plane's terrain profile: 104 ft into the ground with the
# thesis's model (planner.milp.disturbance_gain: 0; the whole example was trapped there
# in three winds, once with 142 incursions). With the push estimated and the damping
# given the share it needs, it completes (tests/fly/test_physics.py).
name: contour_wind
description: Jacksboro's contour leg to W3 in wind.
origin: {lat: 36.58, lon: -84.17}
terrain: {file: ../../../missions/examples/terrain/jacksboro_n36_w085.dt1}
vehicle: renegade
start: {lat: 36.6050, lon: -84.1350, alt_ft: 200, alt_ref: agl}
takeoff: none
waypoints:
  - {name: W3, type: 5, lat: 36.5950, lon: -84.1150, alt_ft: 150, alt_ref: agl}
landing: none
planner:
  simulation: {wind_speed_fps: 15, wind_from_deg: 30, gust_fps: 3}
