# random-fleet-large: the benchmark fleet, 10,000 random flights over a procedural 5 km x 5 km
# city in eight echelons, departures over 30 minutes (about 5.6 per second), conflict-aware
# echelons, circular avoidance. Benchmark only: it has no golden file, so `skylane regress` (and
# CI) skips it; time it with `skylane run scenarios/random-fleet-large.yaml --no-dds`.
# Expect: most flights planned and landed, thousands of conflicts, zero zone intrusions, zero
# building collisions; wall time and real-time factor are the figures of interest.
# Planner xdp-shortcut with a 1.5 m building margin: lining-smoothed (the paper's planner, used
# by the other scenarios) needs 80-90 min here to plan 10,000 routes; xdp-shortcut plans them in
# about 16 s. Session 8's full run: 9,956 of 10,000 landed, 0 building collisions, 0 zone and
# buffer intrusions, 2 UAV collisions, 1.8x real time (docs/scenarios.md).
name: random-fleet-large
seed: 303
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [5000, 5000], max_alt_m: 150}
city:
  procedural: {block_m: 80, street_m: 20, height_min_m: 10, height_max_m: 100, height_median_m: 25}
resolution_m: 2
building_margin_m: 1.5   # buildings planned 2 m out (UAV radius 0.5 + 1.5): room for tracking
echelons: [[40, 50], [50, 60], [60, 70], [70, 80], [80, 90], [90, 100], [100, 110], [110, 120]]
fleet:
  count: 10000
  departure_window_s: [0, 1800]
  min_trip_m: 800
  cruise_speed_mps: [10, 18]
  planner: xdp-shortcut
echelon_policy: conflict-aware
avoidance: {mode: circular}
sim: {dt_s: 0.1, duration_s: 2700}
dds: {enabled: false}
