# A straight simple leg into a steady 20 ft/s headwind: the speed limit is an airspeed
# limit, so the ground speed stays near 131 - 20 ft/s (tests/fly/test_physics.py).
name: headwind
description: A straight simple leg into a 20 ft/s headwind.
origin: {lat: 36.58, lon: -84.17}
vehicle: renegade
start: {north_ft: 0, east_ft: 0, alt_ft: 200}
takeoff: none
waypoints:
  - {name: UPWIND, type: 0, north_ft: 5000, east_ft: 0, alt_ft: 200}
landing: none
planner:
  simulation: {wind_speed_fps: 20, wind_from_deg: 0}
