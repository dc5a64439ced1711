#pragma once
// The scenario's local East-North-Up frame, tangent to the WGS84 ellipsoid at the geodetic origin
// (GeographicLib LocalCartesian: exact, not a flat-earth approximation). Metres; degrees only in
// the geodetic arguments. alt_m is the height above the scenario's ground (the ellipsoidal height
// minus the origin's ground height), which is what the scenario and DDS call altitude.
#include <Eigen/Core>
#include <memory>

#include "skylane/planner/airspace_spec.hpp"

namespace skylane::planner {

struct Geodetic {
  double lat_deg = 0;
  double lon_deg = 0;
  double alt_m = 0;  // above the scenario ground
};

class LocalFrame {
 public:
  explicit LocalFrame(const GeoOrigin& origin);
  ~LocalFrame();
  LocalFrame(const LocalFrame&);
  LocalFrame& operator=(const LocalFrame&);

  const GeoOrigin& origin() const { return origin_; }
  // Geodetic (lat, lon in degrees; alt above ground in m) to ENU metres. Valid anywhere; within a
  // few km of the origin ENU z and alt differ by the earth's curvature (~d^2 / 2R: 0.3 m at 2 km).
  Eigen::Vector3d to_enu(double lat_deg, double lon_deg, double alt_m) const;
  Eigen::Vector3d to_enu(const Geodetic& g) const { return to_enu(g.lat_deg, g.lon_deg, g.alt_m); }
  // ENU metres to geodetic. Round trip error < 1e-9 m within 100 km.
  Geodetic to_geodetic(const Eigen::Vector3d& enu_m) const;

 private:
  struct Impl;
  GeoOrigin origin_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace skylane::planner
