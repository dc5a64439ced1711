#pragma once
// What the airspace is made of, as plain data in the scenario's local ENU frame (metres, x = east,
// y = north, z = up above the scenario's ground). Filled by the scenario loader (sim/) and read by
// the airspace builder (planner/). Degrees appear only in GeoOrigin, the geodetic edge.
#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace skylane::planner {

// A simple polygon ring in ENU metres; not closed (first vertex is not repeated), any winding.
using Ring = std::vector<Eigen::Vector2d>;

struct Polygon {
  Ring outer;
  std::vector<Ring> holes;
};

struct GeoOrigin {
  double lat_deg = 0.0;        // WGS84 geodetic latitude of the ENU origin, [-90, 90]
  double lon_deg = 0.0;        // WGS84 longitude, [-180, 180]
  double ground_height_m = 0;  // ellipsoidal height of the ground at the origin
};

// Axis-aligned rectangle of the simulated area in ENU metres.
struct Area {
  double min_e_m = -1000, min_n_m = -1000, max_e_m = 1000, max_n_m = 1000;
  double max_alt_m = 150;  // top of the map (the planning volume is [0, max_alt_m])
};

struct Building {
  std::string id;
  Polygon footprint;
  double height_m = 0;  // roof height above ground, > 0
};

// Half-open activity window [start_s, end_s) in simulation seconds.
struct TimeWindow {
  double start_s = 0;
  double end_s = std::numeric_limits<double>::infinity();
  bool contains(double t_s) const { return t_s >= start_s && t_s < end_s; }
};

struct NoFlyZone {
  enum class Shape : std::uint8_t { kPolygon, kCircle };
  std::string id;
  Shape shape = Shape::kPolygon;
  Polygon polygon;                   // kPolygon
  Eigen::Vector2d center_m{0, 0};    // kCircle
  double radius_m = 0;               // kCircle, > 0
  double floor_m = 0;                // above ground
  double ceiling_m = 1e4;            // above ground, > floor_m
  std::optional<TimeWindow> active;  // absent: always active
};

// An altitude layer of the airspace, [floor_m, ceiling_m] above ground; cruise stays inside it.
struct Echelon {
  double floor_m = 0;
  double ceiling_m = 0;
};

struct AirspaceSpec {
  GeoOrigin origin;
  Area area;
  std::vector<Building> buildings;
  std::vector<NoFlyZone> zones;
  std::vector<Echelon> echelons;  // ordered from lowest to highest
  double zone_buffer_m = 20.0;    // horizontal clearance kept from every no-fly zone
  // Tracking margin (m, >= 0): zones are planned against (their volumes are) the buffer grown by
  // this much more, so a route that hugs a buffer leaves room for the controller's tracking error
  // (corner overshoot, the swing back onto a route after a manoeuvre); what is counted as an
  // intrusion stays the buffer alone (the safety monitor).
  double zone_margin_m = 0.0;
  double resolution_m = 2.0;  // OctoMap / planning grid voxel edge
  double uav_radius_m = 0.5;  // buildings are inflated by this
  // Building margin (m, >= 0): buildings are planned against (their volumes are) the footprint
  // inflated by uav_radius_m plus this much more, over the walls and the roof, so a route that
  // runs beside a wall leaves room for the controller's tracking error (corner cuts, the swing
  // back onto a route after a manoeuvre). The building's Bullet shape (what counts as a
  // collision) stays the real footprint.
  double building_margin_m = 0.0;

  // What a building's volume is inflated by: the UAV's radius and the margin.
  double building_inflate_m() const { return uav_radius_m + building_margin_m; }
};

}  // namespace skylane::planner
