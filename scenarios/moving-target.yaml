# moving-target: landing on a target, the paper's final use case, as far as skylane goes today.
# 30 flights from the whole 1 km area to one small landing pad (20 m x 20 m around [250, 150])
# where the target is; final approaches converge on the pad from every direction, so the
# separation and the landing sequence near the target are what this scenario exercises.
# NOT YET A MOVING TARGET: the scenario format and the engine have no moving destination (no
# `fleet.destination` track, no retargeting of a flying UAV, no replanning towards a moving
# point, no approach constrained by the turn radius). The pad is static. When the engine gains
# moving destinations, give the pad a straight or circular track here and regenerate the golden.
# Expect: every planned flight landed on the pad, conflicts and LoS near the pad, zero building
# collisions, zero zone intrusions.
name: moving-target
seed: 707
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [1000, 1000], max_alt_m: 120}
city:
  procedural: {block_m: 80, street_m: 20, height_min_m: 8, height_max_m: 40, height_median_m: 15, fill: 0.5}
resolution_m: 2
echelons: [[60, 72], [72, 84], [84, 96]]
fleet:
  count: 30
  destination_region: {min_e_m: 240, min_n_m: 140, max_e_m: 260, max_n_m: 160}
  departure_window_s: [0, 300]
  min_trip_m: 300
echelon_policy: length
avoidance: {mode: circular}
sim: {dt_s: 0.1, duration_s: 600}
dds: {enabled: false}
