# geojson-city: a small hand-made city imported from GeoJSON (scenarios/data/, project-owned):
# seven footprints in lon/lat around Helsinki's centre with `height`, `building:levels` or neither
# (then city.default_height_m), a concave L-shaped hall, a courtyard block (polygon with a hole),
# a two-part MultiPolygon and one footprint 7 km away that the loader drops (it says so in a log
# line). Zones come from a GeoJSON file too (per-feature floor_m / ceiling_m), plus one inline.
# Expect: 7 buildings (the MultiPolygon gives two, the far one is dropped), 3 zones, 20 short
# flights all landed, zero intrusions.
name: geojson-city
seed: 3
origin: {lat_deg: 60.1699, lon_deg: 24.9384, ground_height_m: 20}
area: {min_e_m: -400, min_n_m: -400, max_e_m: 400, max_n_m: 400, max_alt_m: 130}
city:
  geojson: data/geojson-city-buildings.geojson   # relative to this file's folder
  default_height_m: 12   # footprints with neither height nor building:levels
  level_height_m: 3      # metres per building:levels
zone_files:
  - file: data/geojson-city-zones.geojson
    format: geojson      # geojson | ed269
    floor_m: 0           # defaults for features without floor_m / ceiling_m properties
    ceiling_m: 130
zones:
  - id: ferry-terminal
    center_lat_lon_deg: [60.1668, 24.9440]
    radius_m: 40
    ceiling_m: 130
echelons: [[60, 75], [75, 90], [90, 105], [105, 120]]
fleet:
  count: 20
  departure_window_s: [0, 120]
  min_trip_m: 200
sim: {dt_s: 0.1, duration_s: 600}
dds: {enabled: false}
