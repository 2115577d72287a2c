# A goal behind a U-shaped building whose opening faces the start: a planner
# that heads straight for the goal flies into the pocket and is stuck there;
# the cost-to-go map leads around the building. Too tall to fly over.
name: u-trap
description: Goal behind a U-shaped building (opening toward the start); tall walls.
origin: {lat: 34.6, lon: -117.3}
terrain: {flat_alt_ft: 0}
vehicle: renegade
start: {north_ft: 0, east_ft: 0, alt_ft: 60, alt_ref: msl}
buildings:
  # the base of the U, across the way to the goal
  - {name: BASE, north_ft: 1200, east_ft: 0, length_ft: 80, width_ft: 700, height_ft: 400, heading_deg: 0}
  # the two arms, reaching back toward the start
  - {name: ARM-W, north_ft: 950, east_ft: -310, length_ft: 500, width_ft: 80, height_ft: 400, heading_deg: 0}
  - {name: ARM-E, north_ft: 950, east_ft: 310, length_ft: 500, width_ft: 80, height_ft: 400, heading_deg: 0}
waypoints:
  - {name: GOAL, type: 1, north_ft: 1600, east_ft: 0, alt_ft: 60, alt_ref: msl}
