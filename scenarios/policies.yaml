# policies: one traffic sample (60 flights, one seed) flown under every echelon policy and with
# avoidance off and on. The file itself is the conflict-aware / circular variant; the golden
# files golden/policies--<policy>--<avoidance>.json name the others through their "overrides"
# (echelon_policy = single | heading | length | conflict-aware, avoidance.mode = none | circular),
# so `skylane regress` runs all eight. Traffic is concentrated (departures within 2 minutes in
# a 1.2 km area) so the policies differ. Sweep it with
#   skylane sweep scenarios/policies.yaml --set echelon_policy=single,heading,length,conflict-aware
#     --set avoidance.mode=none,circular --seeds 3
# Expect: `single` has the most conflicts and LoS, layered policies fewer; avoidance on cuts LoS
# (at the cost of flight time); zero building collisions and zone intrusions in every variant.
name: policies
seed: 808
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [1200, 1200], max_alt_m: 120}
city:
  procedural: {block_m: 80, street_m: 20, height_min_m: 8, height_max_m: 45, height_median_m: 16}
resolution_m: 2
echelons: [[60, 72], [72, 84], [84, 96], [96, 108]]
fleet:
  count: 60
  departure_window_s: [0, 120]
  min_trip_m: 400
echelon_policy: conflict-aware
avoidance: {mode: circular}
sim: {dt_s: 0.1, duration_s: 500}
dds: {enabled: false}
