#include "skylane/planner/local_frame.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/Geodesic.hpp>
#include <cmath>

using skylane::planner::GeoOrigin;
using skylane::planner::LocalFrame;

// Independent truth: a point 1000 m due north/east along the geodesic is ~1000 m away in ENU
// (the chord differs from the arc by s^3 / 24R^2, ~1e-6 m at 1 km).
TEST(LocalFrame, GeodesicOffsetsMatchEnuDistances) {
  // Ground at the ellipsoid: a ground height h would scale horizontal distances by (1 + h/R).
  const GeoOrigin o{48.8566, 2.3522, 0.0};
  LocalFrame f(o);
  const auto& g = GeographicLib::Geodesic::WGS84();
  for (double azi : {0.0, 90.0, 180.0, 270.0, 33.0}) {
    double lat2, lon2;
    g.Direct(o.lat_deg, o.lon_deg, azi, 1000.0, lat2, lon2);
    const auto enu = f.to_enu(lat2, lon2, 0.0);
    EXPECT_NEAR(std::hypot(enu.x(), enu.y()), 1000.0, 1e-3) << azi;
    const double bearing = std::atan2(enu.x(), enu.y()) * 180 / M_PI;
    EXPECT_NEAR(std::remainder(bearing - azi, 360.0), 0.0, 0.01);
    // The curvature drop at 1 km: z ~ -s^2 / 2R ~ -0.078 m.
    EXPECT_NEAR(enu.z(), -0.0785, 0.002);
  }
}

TEST(LocalFrame, RoundTrip) {
  LocalFrame f(GeoOrigin{-33.86, 151.21, 10.0});
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2500, -1800, 120),
                                   Eigen::Vector3d(-40000, 35000, 5)}) {
    const auto g = f.to_geodetic(p);
    EXPECT_LT((f.to_enu(g) - p).norm(), 1e-8);
  }
  EXPECT_NEAR(f.to_geodetic({0, 0, 50}).alt_m, 50.0, 1e-9);
}
