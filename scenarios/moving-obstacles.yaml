# moving-obstacles: the paper's dynamic circular avoidance against obstacles that are not UAVs:
# a helicopter (radius 20 m) that climbs from 50 m to 130 m while crossing the area west to east,
# so it cuts through all three echelons; two hot-air balloons (radius 12 m) drifting with the
# 3 m/s west-south-west wind (their velocity is the wind: the scenario format gives obstacles a
# velocity, not a drag model); a crane jib turning on a circle. 50 flights across its track,
# avoidance on. Obstacles are avoided, not planned around: the planner does not see them.
# Expect: every planned flight landed, avoidance time > 0, zero UAV-obstacle crashes
# (collisions 0), zero building collisions, zero zone intrusions.
name: moving-obstacles
seed: 606
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [1200, 1200], max_alt_m: 150}
city:
  procedural: {block_m: 80, street_m: 20, height_min_m: 8, height_max_m: 50, height_median_m: 18}
resolution_m: 2
echelons: [[60, 75], [75, 90], [90, 105]]
fleet:
  count: 50
  departure_window_s: [0, 180]
  min_trip_m: 500
echelon_policy: length
avoidance: {mode: circular, margin_m: 5}
obstacles:
  - id: helicopter
    radius_m: 20
    start_m: [-600, -100, 50]
    velocity_mps: [12, 2, 0.8]    # 12 m/s east, climbing 0.8 m/s: 50 m -> 130 m over 100 s
    active: {start_s: 30, end_s: 130}
  - id: balloon-1
    radius_m: 12
    start_m: [300, 200, 80]
    velocity_mps: [-2.8, -1.0, 0]  # the wind below
  - id: balloon-2
    radius_m: 12
    start_m: [100, -250, 95]
    velocity_mps: [-2.8, -1.0, 0]
  - id: crane
    radius_m: 8
    start_m: [-150, 300, 70]
    circle_radius_m: 30
    angular_rate_dps: 2
sim: {dt_s: 0.1, duration_s: 600, wind_mps: [-2.8, -1.0, 0]}
dds: {enabled: false}
