# An urban tour on flat ground: fast take-off, an urban transition waypoint
# (type 6, passed at speed, the next map computed on the way), a pop-up
# building dropped across the second leg as the vehicle passes E1, an urban
# hover waypoint (type 1) and a fast landing there.
name: city-tour
description: Fast take-off, urban waypoints of types 6 and 1, a pop-up building, wind front, stop/launch, fast landing.
origin: {lat: 34.6, lon: -117.3}
terrain: {flat_alt_ft: 0}
vehicle: renegade
start: {north_ft: 0, east_ft: 0, alt_ft: 0, alt_ref: agl}
takeoff: fast
buildings:
  - {name: A1, north_ft: 700, east_ft: 300, length_ft: 300, width_ft: 200, height_ft: 250, heading_deg: 10}
  - {name: A2, north_ft: 1300, east_ft: 1100, length_ft: 400, width_ft: 150, height_ft: 300, heading_deg: 60}
waypoints:
  - {name: E1, type: 6, north_ft: 1500, east_ft: 500, alt_ft: 80, alt_ref: agl}
  - {name: E2, type: 1, north_ft: 2600, east_ft: 2000, alt_ft: 80, alt_ref: agl}
landing: fast
events:
  # across the straight way from E1 to E2, dropped once the vehicle is past E1
  - {at_s: 46, add_building: {name: POP, north_ft: 2050, east_ft: 1250, length_ft: 500, width_ft: 120, height_ft: 400, heading_deg: 135}}
  # a wind front (the thesis's parameter re-init), then the operator stops the
  # planner (hover where it is) and launches it again
  - {at_s: 30, set_parameters: {simulation: {wind_speed_fps: 12, wind_from_deg: 90, gust_fps: 3}}}
  - {at_s: 60, stop_planner: true}
  - {at_s: 85, launch_planner: true}
