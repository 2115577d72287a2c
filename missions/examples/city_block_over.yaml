# The city block of thesis §2.2 with the second start, eq. (2.35):
# state0 = (100 m, 100 m, 10 m) -> (328.1, 328.1, 32.8) ft, next to the low
# buildings L1 and L2, so that the fastest way is over them (thesis Fig. 2-9).
name: city-block-over
description: Thesis Fig. 2-1 city block, start of eq. (2.35); the low buildings are flown over.
origin: {lat: 34.6, lon: -117.3}
terrain: {flat_alt_ft: 0}
vehicle: renegade
start: {north_ft: 328.1, east_ft: 328.1, alt_ft: 32.8, alt_ref: msl}
buildings:
  - {name: T1, north_ft: 1900, east_ft: 900, length_ft: 500, width_ft: 300, height_ft: 200, heading_deg: 30}
  - {name: T2, north_ft: 1600, east_ft: 1500, length_ft: 400, width_ft: 250, height_ft: 180, heading_deg: 0}
  - {name: T3, north_ft: 2200, east_ft: 1950, length_ft: 300, width_ft: 300, height_ft: 160, heading_deg: 45}
  - {name: L1, north_ft: 650, east_ft: 950, length_ft: 1400, width_ft: 150, height_ft: 35, heading_deg: 157}
  - {name: L2, north_ft: 800, east_ft: 1850, length_ft: 1000, width_ft: 150, height_ft: 40, heading_deg: 157}
waypoints:
  - {name: GOAL, type: 1, north_ft: 1150, east_ft: 2300, alt_ft: 32.8, alt_ref: msl}
