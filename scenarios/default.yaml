# default: what `make run` runs. A procedural 2 km x 2 km city (80 m blocks, 20 m streets, heights
# 10-100 m around a 25 m median), three no-fly zones (a concave L-shaped polygon, a circle, and a
# zone that switches on ten minutes into the run), five echelons between 60 and 120 m and 200
# random flights in a 10-minute departure window. Needs no data file.
# Expect: every flight planned and landed, zero zone intrusions, zero building collisions.
# Units are SI (metres, seconds, m/s); angles are in degrees. The full reference is
# docs/scenario-format.md.

name: default            # string; shown in reports (default: the file name without .yaml)
seed: 42                 # integer >= 0; every random stream (city, fleet, GPS) derives from it

origin:                  # the geodetic origin of the local ENU frame (x east, y north, z up)
  lat_deg: 52.0116       # WGS84 latitude, [-90, 90]
  lon_deg: 4.3571        # WGS84 longitude, [-180, 180]
  ground_height_m: 45    # ellipsoidal height of the ground at the origin (m)

area:                    # the simulated rectangle in ENU metres
  size_m: [2000, 2000]   # [east-west, north-south] extent centred on the origin (m), > 0
  max_alt_m: 150         # top of the map (m above ground), > 0

city:                    # exactly one of `procedural` or `geojson`
  procedural:
    seed: 7              # city stream (default: derived from the scenario seed)
    block_m: 80          # block edge (m)
    street_m: 20         # street width between blocks (m)
    lots_per_side: 2     # each block holds lots_per_side^2 square lots, [1, 16]
    setback_m: 2         # free margin around each building inside its lot (m)
    height_min_m: 10     # building heights: lognormal with this median and log-space sigma,
    height_max_m: 100    #   clipped to [height_min_m, height_max_m] (m)
    height_median_m: 25
    height_sigma: 0.5
    fill: 0.8            # probability that a lot is built up, [0, 1]

zones:                   # inline no-fly zones; each is a polygon or a circle
  - id: campus-L         # unique id (default zone-<index>)
    polygon_m:           # ENU vertices [east, north] (m), any winding, not closed; concave is fine
      - [300, 300]
      - [600, 300]
      - [600, 400]
      - [400, 400]
      - [400, 600]
      - [300, 600]
    floor_m: 0           # bottom of the zone (m above ground), >= 0
    ceiling_m: 150       # top of the zone (m above ground), > floor_m
  - id: hospital-pad
    center_m: [-500, 450]  # circle centre [east, north] (m); or center_lat_lon_deg: [lat, lon]
    radius_m: 120        # circle radius (m), > 0
    floor_m: 0
    ceiling_m: 150
  - id: event-stadium
    polygon_lat_lon_deg:   # vertices as [lat, lon] in degrees, converted to ENU
      - [52.0035, 4.3490]
      - [52.0035, 4.3550]
      - [52.0070, 4.3550]
      - [52.0070, 4.3490]
    floor_m: 0
    ceiling_m: 120
    active:              # optional time window [start_s, end_s) in sim seconds
      start_s: 600
      end_s: 1500

zone_buffer_m: 20        # horizontal clearance kept from every zone (m), >= 0
resolution_m: 2          # OctoMap / planning grid voxel edge (m), (0, 50]
echelons:                # altitude layers [floor_m, ceiling_m] above ground, lowest first
  - [60, 72]
  - [72, 84]
  - [84, 96]
  - [96, 108]
  - [108, 120]

fleet:                   # the random flights
  count: 200             # number of flights, [0, 10000000]
  seed: 11               # fleet stream (default: derived from the scenario seed)
  spawn_region:          # origins drawn here (ENU rectangle, m; default: the whole area)
    min_e_m: -1000
    min_n_m: -1000
    max_e_m: 1000
    max_n_m: 1000
  destination_region:    # destinations drawn here (default: the whole area)
    min_e_m: -1000
    min_n_m: -1000
    max_e_m: 1000
    max_n_m: 1000
  departure_window_s: [0, 600]  # departures in [start, end] (s)
  departures: uniform    # uniform | poisson (exponential gaps with the same mean rate)
  cruise_speed_mps: [8, 15]     # cruise speed drawn from [min, max] (m/s), max <= uav.max_speed_mps
  min_trip_m: 500        # minimum straight-line origin-destination distance (m)
  planner: lining-smoothed      # astar | improved | bidirectional | lining | lining-smoothed | weighted

uav:                     # the UAV model, shared by all flights
  radius_m: 0.5          # body radius (m): buildings are inflated by it
  mass_kg: 2.0           # mass (kg)
  max_speed_mps: 20      # horizontal speed limit (m/s)
  max_accel_mps2: 4      # acceleration limit (m/s^2)
  max_climb_mps: 5       # climb rate limit (m/s)
  max_descent_mps: 3     # descent rate limit (m/s)
  max_path_pitch_deg: 30 # steepest planned path segment (degrees), (0, 90]
  acceptance_radius_m: 1.5      # a waypoint is reached within this (m), [1, 2]

separation:              # the protected zone and conflict detection (BlueSky state-based)
  rpz_m: 32              # horizontal protected radius (m)
  hpz_m: 7.62            # vertical protected half-height (m), 25 ft
  lookahead_s: 20        # conflict look-ahead (s)
  interval_s: 0          # detection interval (s); 0 = every tick
  hysteresis_s: 5        # a re-onset within this continues the same event (s)

echelon_policy: conflict-aware  # single | heading | length | conflict-aware

avoidance:
  mode: circular         # none | circular (the paper's Algorithm 2)
  margin_m: 5            # added to R_obstacle + R_uav (m)

obstacles:               # moving obstacles: a straight track (velocity) or a circle
  - id: helicopter
    radius_m: 15         # obstacle radius (m)
    start_m: [-900, -300, 90]   # ENU position at t = 0 (m); the centre for a circular track
    velocity_mps: [12, 4, 0]    # straight-line velocity (m/s)
    active: {start_s: 120, end_s: 300}  # optional window; absent = always
  - id: crane
    radius_m: 6
    start_m: [200, -600, 70]    # circle centre
    circle_radius_m: 25  # > 0 gives a circular track around start_m (m)
    angular_rate_dps: 3  # degrees per second, counter-clockwise > 0

sim:
  dt_s: 0.1              # fixed time step (s), (0, 10]
  duration_s: 1800       # simulated time (s)
  gps_sigma_h_m: 0       # GPS error (1 sigma) on the position the controller sees (m); 0 = off
  gps_sigma_v_m: 0
  gps_seed: 5            # GPS error stream (default: derived from the scenario seed)
  wind_mps: [0, 0, 0]    # constant wind, ENU (m/s)

outputs:                 # relative output paths are relative to the working directory
  report: skylane-report.json   # the run report (JSON, written atomically)
  trajectories: ""       # CSV of UAV states; "" = none
  trajectory_every_ticks: 10    # trajectory sampling (ticks), >= 1
  geojson: ""            # GeoJSON of routes and zones; "" = none

dds:
  enabled: true          # publish over Cyclone DDS (`run --no-dds` turns it off)
  domain: 0              # DDS domain id, [0, 232]
  interface: ""          # "" = loopback only; a network interface name opens it up
  state_every_ticks: 1   # in `run`, publish UAV states every N ticks
