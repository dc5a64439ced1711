# random-fleet-small: the smoke test of the whole pipeline. A procedural 1 km x 1 km city (80 m
# blocks, 20 m streets, 10-80 m buildings), no zones, no moving obstacles, three echelons and 50
# random flights departing within 2 minutes, conflict-aware echelons, circular avoidance on.
# Expect: every flight planned and landed well within the 10-minute run, zero zone intrusions,
# zero building collisions, a handful of conflicts at most. Golden: golden/random-fleet-small.json.
name: random-fleet-small
seed: 101
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [1000, 1000], max_alt_m: 120}
city:
  procedural: {block_m: 80, street_m: 20, height_min_m: 10, height_max_m: 80, height_median_m: 22}
resolution_m: 2
echelons: [[60, 72], [72, 84], [84, 96]]
fleet:
  count: 50
  departure_window_s: [0, 120]
  min_trip_m: 300
echelon_policy: conflict-aware
avoidance: {mode: circular}
sim: {dt_s: 0.1, duration_s: 600}
dds: {enabled: false}
