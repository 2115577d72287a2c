# The city block of thesis §2.2 (Fig. 2-1): 800 m x 800 m (2625 ft x 2625 ft),
# five buildings. Three are too tall to fly over within the CTG layers (the
# fastest way is around them); two are low enough to fly over.
# Start: eq. (2.34), state0 = (750 m, 50 m, 7.5 m) -> (2460.6, 164.0, 24.6) ft.
# Flat ground at 0 ft MSL, as in the thesis's simulation.
name: city-block
description: Thesis Fig. 2-1 city block, start of eq. (2.34); the tall buildings are flown around.
origin: {lat: 34.6, lon: -117.3}
terrain: {flat_alt_ft: 0}
vehicle: renegade
start: {north_ft: 2460.6, east_ft: 164.0, alt_ft: 24.6, alt_ref: msl}
buildings:
  - {name: T1, north_ft: 1900, east_ft: 900, length_ft: 500, width_ft: 300, height_ft: 200, heading_deg: 30}
  - {name: T2, north_ft: 1600, east_ft: 1500, length_ft: 400, width_ft: 250, height_ft: 180, heading_deg: 0}
  - {name: T3, north_ft: 2200, east_ft: 1950, length_ft: 300, width_ft: 300, height_ft: 160, heading_deg: 45}
  - {name: L1, north_ft: 650, east_ft: 950, length_ft: 1400, width_ft: 150, height_ft: 35, heading_deg: 157}
  - {name: L2, north_ft: 800, east_ft: 1850, length_ft: 1000, width_ft: 150, height_ft: 40, heading_deg: 157}
waypoints:
  - {name: GOAL, type: 1, north_ft: 1150, east_ft: 2300, alt_ft: 32.8, alt_ref: msl}
