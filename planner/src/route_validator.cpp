#include "skylane/planner/route_validator.hpp"

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "airspace_impl.hpp"

namespace skylane::planner {
namespace {

std::string fmt_point(const Eigen::Vector3d& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f, %.2f)", p.x(), p.y(), p.z());
  return buf;
}

// The parameter range [s0, s1] of a + s (b - a), s in [0, 1], where z lies in [z0, z1].
bool clip_z(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double z0, double z1, double& s0,
            double& s1) {
  const double dz = b.z() - a.z();
  if (dz == 0) {
    if (a.z() < z0 || a.z() > z1) return false;
    s0 = 0;
    s1 = 1;
    return true;
  }
  double ta = (z0 - a.z()) / dz, tb = (z1 - a.z()) / dz;
  if (ta > tb) std::swap(ta, tb);
  s0 = std::max(0.0, ta);
  s1 = std::min(1.0, tb);
  return s0 <= s1;
}

// Does the segment meet the box [lo, hi] (Liang-Barsky)?
bool segment_meets_box(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                       const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  double t0 = 0, t1 = 1;
  for (int k = 0; k < 3; ++k) {
    const double d = b[k] - a[k];
    if (d == 0) {
      if (a[k] < lo[k] || a[k] > hi[k]) return false;
      continue;
    }
    double ta = (lo[k] - a[k]) / d, tb = (hi[k] - a[k]) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

struct RouteValidator::Impl {
  const Airspace* airspace = nullptr;
  RouteCheckOptions options;
  double sample_step_m = 0.25;

  // A point of [a + s0 (b - a), a + s1 (b - a)] inside the prism, searched every sample_step_m;
  // when the exact test found contact on a sliver thinner than the step, the nearest sample.
  Eigen::Vector3d witness(const detail::Prism& p, const Eigen::Vector3d& a,
                          const Eigen::Vector3d& b, double s0, double s1) const {
    const double len = (b - a).norm() * (s1 - s0);
    const int n = std::max(1, static_cast<int>(std::ceil(len / sample_step_m)));
    Eigen::Vector3d best = a + s0 * (b - a);
    double best_margin = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector3d q = a + (s0 + (s1 - s0) * i / n) * (b - a);
      const double m = detail::margin(p, q);
      if (m <= 0) return q;
      if (m < best_margin) {
        best_margin = m;
        best = q;
      }
    }
    return best;
  }

  // Exact (closed form) leg test against one prism; the point of contact through `hit`.
  bool leg_hits(const detail::Prism& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                Eigen::Vector3d& hit) const {
    const double r = p.inflate_m;
    const double cap = p.is_zone ? 0.0 : r;  // buildings: rounded cap up to r over the roof
    const Eigen::Vector3d lo(p.lo_m.x() - r, p.lo_m.y() - r, p.floor_m - cap);
    const Eigen::Vector3d hi(p.hi_m.x() + r, p.hi_m.y() + r, p.top_m + cap);
    if (!segment_meets_box(a, b, lo, hi)) return false;
    auto at = [&](double s) -> Eigen::Vector2d { return (a + s * (b - a)).head<2>(); };
    double s0, s1;
    // Inside the prism's own vertical extent the volume is the footprint grown by r.
    if (clip_z(a, b, p.floor_m, p.top_m, s0, s1) && detail::segment_hdist(p, at(s0), at(s1)) <= r) {
      hit = witness(p, a, b, s0, s1);
      return true;
    }
    if (p.is_zone || r <= 0) return false;
    // Over the roof, within r: the rounded cap (the floor is the ground, never below a leg).
    if (!clip_z(a, b, p.top_m, p.top_m + r, s0, s1)) return false;
    const Eigen::Vector3d c0 = a + s0 * (b - a), c1 = a + s1 * (b - a);
    if (c0.z() == c1.z()) {  // level leg: constant height over the roof
      const double dv = c0.z() - p.top_m;
      if (detail::segment_hdist(p, c0.head<2>(), c1.head<2>()) <= std::sqrt(r * r - dv * dv)) {
        hit = witness(p, a, b, s0, s1);
        return true;
      }
      return false;
    }
    if ((c1.head<2>() - c0.head<2>()).norm() == 0) {  // vertical leg: nearest at its lowest point
      const Eigen::Vector3d q = c0.z() < c1.z() ? c0 : c1;
      if (detail::contains(p, q)) {
        hit = q;
        return true;
      }
      return false;
    }
    const double step = std::min(sample_step_m, r / 4);
    const int n = std::max(1, static_cast<int>(std::ceil((c1 - c0).norm() / step)));
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector3d q = c0 + (c1 - c0) * (static_cast<double>(i) / n);
      if (detail::contains(p, q)) {
        hit = q;
        return true;
      }
    }
    return false;
  }
};

RouteValidator::RouteValidator(const Airspace& airspace, RouteCheckOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->airspace = &airspace;
  impl_->options = options;
  const double res = airspace.spec().resolution_m;
  if (impl_->options.fcl_step_m <= 0) impl_->options.fcl_step_m = 0.5 * res;
  impl_->sample_step_m = res / 8;
}

RouteValidator::RouteValidator(RouteValidator&&) noexcept = default;
RouteValidator::~RouteValidator() = default;

std::optional<RouteViolation> RouteValidator::check(const std::vector<Eigen::Vector3d>& w,
                                                    double t_s) const {
  const Impl& m = *impl_;
  const Airspace& air = *m.airspace;
  const Airspace::Impl& a = air.impl();
  if (w.empty()) return std::nullopt;
  if (w.size() == 1) {
    const Occupant o = air.occupant(w[0], t_s);
    if (o.free()) return std::nullopt;
    RouteViolation v;
    v.kind = o.kind == Occupant::Kind::kOutside    ? RouteViolation::Kind::kOutside
             : o.kind == Occupant::Kind::kBuilding ? RouteViolation::Kind::kBuilding
                                                   : RouteViolation::Kind::kZone;
    v.point_m = w[0];
    v.index = o.index;
    v.what = "the single waypoint " + fmt_point(w[0]) + " is not free";
    return v;
  }
  const Area& area = a.spec.area;
  auto in_area = [&](const Eigen::Vector3d& p) {
    return p.x() >= area.min_e_m && p.x() <= area.max_e_m && p.y() >= area.min_n_m &&
           p.y() <= area.max_n_m && p.z() >= 0 && p.z() <= area.max_alt_m;
  };
  // The octree as it stands; it may hold zones inactive at t_s (or lack zones added since it
  // was built, which the exact check covers), so an FCL hit counts only when an obstacle active
  // at t_s owns a voxel the probe touches.
  const std::shared_ptr<const octomap::OcTree> tree = a.snapshot();
  std::unique_ptr<fcl::CollisionObjectd> tree_object;
  if (m.options.fcl && tree && tree->getRoot() != nullptr) {
    tree_object = std::make_unique<fcl::CollisionObjectd>(std::make_shared<fcl::OcTreed>(tree));
  }
  const double res = a.spec.resolution_m;
  auto owned = [&](const Eigen::Vector3d& q) {
    const double e = m.options.probe_radius_m;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner =
          q + e * Eigen::Vector3d(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1);
      const Eigen::Vector3d c = res * ((corner / res).array().floor() + 0.5).matrix();
      if (a.owns_centre(c, t_s)) return true;
    }
    return false;
  };
  auto sphere = std::make_shared<fcl::Sphered>(m.options.probe_radius_m);
  fcl::CollisionObjectd probe(sphere);
  fcl::CollisionRequestd request;
  for (std::size_t leg = 0; leg + 1 < w.size(); ++leg) {
    const Eigen::Vector3d& p0 = w[leg];
    const Eigen::Vector3d& p1 = w[leg + 1];
    const std::string name = "leg " + std::to_string(leg);
    RouteViolation v;
    v.leg = static_cast<int>(leg);
    for (const auto* p : {&p0, &p1}) {
      if (!in_area(*p)) {
        v.kind = RouteViolation::Kind::kOutside;
        v.point_m = *p;
        v.what = name + " leaves the area at " + fmt_point(*p);
        return v;
      }
    }
    // Buildings (prisms [0, n_buildings)), then the zones active at t_s.
    Eigen::Vector3d hit;
    const int n_prisms = m.options.exact ? static_cast<int>(a.prisms.size()) : 0;
    for (int k = 0; k < n_prisms; ++k) {
      const detail::Prism& pr = a.prisms[static_cast<std::size_t>(k)];
      if (pr.is_zone && !a.zone_active(pr.index, t_s)) continue;
      if (!m.leg_hits(pr, p0, p1, hit)) continue;
      v.kind = pr.is_zone ? RouteViolation::Kind::kZone : RouteViolation::Kind::kBuilding;
      v.point_m = hit;
      v.index = pr.index;
      const std::string& id = pr.is_zone ? a.spec.zones[static_cast<std::size_t>(pr.index)].id
                                         : a.spec.buildings[static_cast<std::size_t>(pr.index)].id;
      v.what = name + (pr.is_zone ? " enters no-fly zone " : " enters building ") +
               std::to_string(pr.index) + " '" + id + "' (" +
               (pr.is_zone ? "buffer " : "inflated by ") + std::to_string(pr.inflate_m) +
               " m) at " + fmt_point(hit);
      return v;
    }
    if (tree_object) {
      const double len = (p1 - p0).norm();
      const int n = std::max(1, static_cast<int>(std::ceil(len / m.options.fcl_step_m)));
      for (int i = 0; i <= n; ++i) {
        const Eigen::Vector3d q = p0 + (p1 - p0) * (static_cast<double>(i) / n);
        probe.setTranslation(q);
        probe.computeAABB();
        fcl::CollisionResultd result;
        if (fcl::collide(&probe, tree_object.get(), request, result) > 0 && owned(q)) {
          v.kind = RouteViolation::Kind::kOctree;
          v.point_m = q;
          v.what = name + " meets an occupied OctoMap voxel (FCL) at " + fmt_point(q);
          return v;
        }
      }
    }
  }
  return std::nullopt;
}

}  // namespace skylane::planner
