# A coastal terrain mission on real topography and bathymetry: from the
# Olympic Peninsula near Port Angeles out over the Strait of Juan de Fuca and
# back (matplotlib's topobathy.npz written as a Web Mercator GeoTIFF by
# make_terrain.py). The file holds the sea floor, down to -160 ft MSL under W1:
# with the default sea_level_floor the ground over the sea is its surface at
# 0 ft MSL, so "200 ft AGL" over the water is 200 ft MSL, never 40 ft.
name: juan_de_fuca
description: Contour and terrain waypoints from the shore out over the Strait of Juan de Fuca (sea floor in the DEM, flown as the sea surface).
origin: {lat: 48.10, lon: -123.50}
terrain: {file: terrain/salish_sea.tif}
vehicle: renegade
start: {lat: 48.1000, lon: -123.5000, alt_ft: 0, alt_ref: agl}
takeoff: normal
waypoints:
  - {name: W1, type: 5, lat: 48.1576, lon: -123.4836, alt_ft: 200, alt_ref: agl}
  - {name: W2, type: 2, lat: 48.1521, lon: -123.4345, alt_ft: 150, alt_ref: agl}
  - {name: HOME, type: 4, lat: 48.1082, lon: -123.4509, alt_ft: 150, alt_ref: agl}
landing: normal
