# downtown-dense: a tight downtown: 40 m blocks and 8 m streets, buildings 30-200 m around a
# 70 m median (about one in six is above the top echelon's 110 m ceiling; the tallest reach
# 200 m), so routes must weave between towers inside their layer instead of overflying them.
# 0.5 m UAVs need 1 m clearance on each side: the 8 m streets leave a 6 m corridor at 1 m
# resolution. 40 flights, three echelons between 80 and 110 m.
# Expect: most flights planned (a few may be unreachable: origins or destinations boxed in by
# towers are reported as unplanned, never dropped), every planned flight landed, zero building
# collisions, zero zone intrusions.
name: downtown-dense
seed: 404
origin: {lat_deg: 40.7128, lon_deg: -74.0060, ground_height_m: 10}
area: {size_m: [600, 600], max_alt_m: 220}
city:
  procedural:
    block_m: 40
    street_m: 8
    lots_per_side: 2
    setback_m: 1
    height_min_m: 30
    height_max_m: 200
    height_median_m: 70
    height_sigma: 0.5
    fill: 0.9
resolution_m: 1
echelons: [[80, 90], [90, 100], [100, 110]]
fleet:
  count: 40
  departure_window_s: [0, 120]
  min_trip_m: 250
  cruise_speed_mps: [6, 10]
echelon_policy: length
avoidance: {mode: circular}
sim: {dt_s: 0.1, duration_s: 600}
dds: {enabled: false}
