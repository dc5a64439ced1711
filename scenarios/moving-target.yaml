# moving-target: the paper's landing on a moving target. Six vehicles drive on the free ground of
# a procedural 1 km city (80 m blocks, 20 m streets centred on x, y = 100 k m): four on straight
# streets at 3-6 m/s (each parks at the end of its street) and two on 8 m roundabouts at
# street crossings. 24 flights, four per vehicle, take off from anywhere in the city, cruise in
# three echelons above every roof towards the vehicle's predicted position (replanned every 10 s,
# or sooner once the prediction moves 15 m from the route's end), switch to the final approach
# within the turn radius (cruise^2 / max_accel), track the vehicle and descend onto it; LANDED
# only within the 1.5 m acceptance radius of the moving vehicle. The report's target_landings
# give each flight's miss distance and replans.
# Expect: every planned flight landed on its vehicle (miss < 1.5 m), conflicts and some LoS
# where flights converge on the same vehicle, zero building collisions, zero zone intrusions.
name: moving-target
seed: 707
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [1000, 1000], max_alt_m: 120}
city:
  procedural: {block_m: 80, street_m: 20, height_min_m: 8, height_max_m: 40, height_median_m: 15, fill: 0.5}
resolution_m: 2
echelons: [[60, 72], [72, 84], [84, 96]]
targets:
  - {id: van-north, start_m: [0, -400], velocity_mps: [0, 5], stop_s: 160}     # x = 0 street
  - {id: van-west, start_m: [400, 100], velocity_mps: [-4, 0], stop_s: 200}    # y = 100 street
  - {id: bus-east, start_m: [-400, -200], velocity_mps: [3, 0], stop_s: 260}   # y = -200 street
  - {id: truck-south, start_m: [-200, 400], velocity_mps: [0, -6], stop_s: 130}  # x = -200
  - {id: roundabout-a, start_m: [100, 200], circle_radius_m: 8, angular_rate_dps: 20}
  - {id: roundabout-b, start_m: [-300, -100], circle_radius_m: 8, angular_rate_dps: -25, phase_deg: 90}
target_tracking: {replan_interval_s: 10, replan_distance_m: 15, clearance_m: 4}
fleet:
  count: 24
  destination_targets: [van-north, van-west, bus-east, truck-south, roundabout-a, roundabout-b]
  departure_window_s: [0, 240]
  min_trip_m: 300
echelon_policy: length
avoidance: {mode: circular}
sim: {dt_s: 0.1, duration_s: 600}
dds: {enabled: false}
