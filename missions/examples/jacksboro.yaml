# A terrain mission on real USGS 3" elevation data near Jacksboro, Tennessee
# (matplotlib's jacksboro_fault_dem.npz written as a DTED level 1 tile by
# make_terrain.py). It takes off in the valley, visits terrain, contour and
# simple waypoints around two buildings and a no-fly zone, meets a pop-up
# no-fly zone and a moved waypoint, and lands back near the start.
name: jacksboro
description: Terrain, contour and simple waypoints over the Jacksboro fault valley, DTED level 1.
origin: {lat: 36.58, lon: -84.17}
terrain: {file: terrain/jacksboro_n36_w085.dt1}
vehicle: renegade
start: {lat: 36.5800, lon: -84.1700, alt_ft: 0, alt_ref: agl}
takeoff: normal
buildings:
  - {name: B1, lat: 36.5885, lon: -84.1555, length_ft: 200, width_ft: 120, height_ft: 60, heading_deg: 20}
  - {name: B2, lat: 36.5905, lon: -84.1530, length_ft: 150, width_ft: 150, height_ft: 90, heading_deg: 0}
no_fly_zones:
  - {name: Z1, lat: 36.5985, lon: -84.1420, radius_ft: 600}
waypoints:
  - {name: W1, type: 2, lat: 36.5920, lon: -84.1500, alt_ft: 150, alt_ref: agl}
  - {name: W2, type: 7, lat: 36.6050, lon: -84.1350, alt_ft: 200, alt_ref: agl}
  - {name: W3, type: 5, lat: 36.5950, lon: -84.1150, alt_ft: 150, alt_ref: agl}
  - {name: W4, type: 4, lat: 36.5750, lon: -84.1200, alt_ft: 150, alt_ref: agl}
  - {name: W5, type: 3, lat: 36.5720, lon: -84.1500, alt_ft: 300, alt_ref: agl}
  - {name: HOME, type: 0, lat: 36.5790, lon: -84.1680, alt_ft: 200, alt_ref: agl}
landing: normal
events:
  - {at_s: 170, add_no_fly_zone: {name: Z2, lat: 36.6018, lon: -84.1386, radius_ft: 400}}
  - {at_s: 150, move_waypoint: {name: W4, lat: 36.5760, lon: -84.1220, alt_ft: 150, alt_ref: agl}}
