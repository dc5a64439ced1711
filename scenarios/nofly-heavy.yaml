# nofly-heavy: routing around many no-fly zones: twelve zones over a 1.2 km city (circles,
# rectangles, a concave L, a concave U whose mouth opens towards traffic, a star-like concave
# polygon, a zone capped below the echelons that flights may overfly), three of them switching on
# during the run (active from 60 s, 120 s and 180 s) and one switching off at 150 s. 60 flights
# departing over 4 minutes, so some are planned before a zone switches on and fly across its
# footprint afterwards unless the planner honours the time window.
# Expect: flights planned around the zones (an origin or destination inside a zone is never
# drawn), every planned flight landed, zero zone intrusions (the invariant), zero building
# collisions.
name: nofly-heavy
seed: 505
origin: {lat_deg: 60.1699, lon_deg: 24.9384, ground_height_m: 20}
area: {size_m: [1200, 1200], max_alt_m: 130}
city:
  procedural: {block_m: 80, street_m: 20, height_min_m: 8, height_max_m: 50, height_median_m: 18, fill: 0.6}
zone_buffer_m: 10
resolution_m: 2
echelons: [[60, 75], [75, 90], [90, 105]]
zones:
  - {id: c-west, center_m: [-420, 0], radius_m: 70}
  - {id: c-north, center_m: [0, 430], radius_m: 60}
  - {id: c-south-east, center_m: [380, -380], radius_m: 90}
  - {id: rect-centre, polygon_m: [[-60, -60], [60, -60], [60, 60], [-60, 60]]}
  - id: L-east
    polygon_m: [[200, 100], [420, 100], [420, 160], [260, 160], [260, 320], [200, 320]]
  - id: U-west
    polygon_m: [[-400, 200], [-220, 200], [-220, 380], [-270, 380], [-270, 250], [-350, 250], [-350, 380], [-400, 380]]
  - id: star-south
    polygon_m: [[0, -420], [30, -330], [120, -330], [50, -280], [80, -190], [0, -240], [-80, -190], [-50, -280], [-120, -330], [-30, -330]]
  - id: low-cap
    polygon_m: [[-300, -300], [-150, -300], [-150, -150], [-300, -150]]
    ceiling_m: 40        # below the lowest echelon: overflown in cruise, avoided on climb/descent
  - id: pop-up-east
    center_m: [300, -100]
    radius_m: 60
    active: {start_s: 60}
  - id: pop-up-north
    polygon_m: [[-150, 250], [50, 250], [50, 300], [-150, 300]]
    active: {start_s: 120, end_s: 400}
  - id: pop-up-west-corridor
    polygon_m: [[-560, -120], [-480, -120], [-480, 120], [-560, 120]]
    active: {start_s: 180}
  - id: closes-early
    center_m: [150, 400]
    radius_m: 50
    active: {start_s: 0, end_s: 150}
fleet:
  count: 60
  departure_window_s: [0, 240]
  min_trip_m: 400
echelon_policy: heading
avoidance: {mode: circular}
sim: {dt_s: 0.1, duration_s: 700}
dds: {enabled: false}
