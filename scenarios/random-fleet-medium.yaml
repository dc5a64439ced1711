# random-fleet-medium: 1,000 random flights over a procedural 2 km x 2 km city in five echelons,
# departures spread over 10 minutes (about 1.7 departures per second), conflict-aware echelons
# and circular avoidance. The CI's load test: dense enough that conflicts, losses of separation
# and avoidance manoeuvres happen by the hundreds, short enough to run in CI.
# Expect: nearly every flight planned and landed, conflicts and LoS in the hundreds (the golden
# pins the exact counts), zero zone intrusions, zero building collisions.
name: random-fleet-medium
seed: 202
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [2000, 2000], max_alt_m: 150}
city:
  procedural: {block_m: 80, street_m: 20, height_min_m: 10, height_max_m: 100, height_median_m: 25}
resolution_m: 2
echelons: [[60, 72], [72, 84], [84, 96], [96, 108], [108, 120]]
fleet:
  count: 1000
  departure_window_s: [0, 600]
  min_trip_m: 500
echelon_policy: conflict-aware
avoidance: {mode: circular}
sim: {dt_s: 0.1, duration_s: 1200}
dds: {enabled: false}
