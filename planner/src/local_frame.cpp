#include "skylane/planner/local_frame.hpp"

#include <GeographicLib/LocalCartesian.hpp>

namespace skylane::planner {

struct LocalFrame::Impl {
  GeographicLib::LocalCartesian lc;
};

LocalFrame::LocalFrame(const GeoOrigin& origin)
    : origin_(origin),
      impl_(std::make_unique<Impl>(Impl{GeographicLib::LocalCartesian(
          origin.lat_deg, origin.lon_deg, origin.ground_height_m)})) {}
LocalFrame::~LocalFrame() = default;
LocalFrame::LocalFrame(const LocalFrame& o)
    : origin_(o.origin_), impl_(std::make_unique<Impl>(*o.impl_)) {}
LocalFrame& LocalFrame::operator=(const LocalFrame& o) {
  if (this != &o) {
    origin_ = o.origin_;
    impl_ = std::make_unique<Impl>(*o.impl_);
  }
  return *this;
}

Eigen::Vector3d LocalFrame::to_enu(double lat_deg, double lon_deg, double alt_m) const {
  double x, y, z;
  impl_->lc.Forward(lat_deg, lon_deg, origin_.ground_height_m + alt_m, x, y, z);
  return {x, y, z};
}

Geodetic LocalFrame::to_geodetic(const Eigen::Vector3d& enu_m) const {
  Geodetic g;
  double h;
  impl_->lc.Reverse(enu_m.x(), enu_m.y(), enu_m.z(), g.lat_deg, g.lon_deg, h);
  g.alt_m = h - origin_.ground_height_m;
  return g;
}

}  // namespace skylane::planner
