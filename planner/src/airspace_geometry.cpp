#include "airspace_geometry.hpp"

#include "skylane/planner/polygon.hpp"

namespace skylane::planner::detail {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Distance from a closed rectangle to a polygon's boundary rings (no containment test).
double rect_ring_distance(const Ring& ring, const std::array<Eigen::Vector2d, 4>& r) {
  double best = kInf;
  const std::size_t n = ring.size();
  for (std::size_t i = 0; i < n && best > 0; ++i) {
    const auto& a = ring[i];
    const auto& b = ring[(i + 1) % n];
    for (int k = 0; k < 4; ++k)
      best = std::min(best, segment_segment_distance(a, b, r[k], r[(k + 1) % 4]));
  }
  return best;
}

bool in_rect(const Eigen::Vector2d& p, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  return p.x() >= lo.x() && p.x() <= hi.x() && p.y() >= lo.y() && p.y() <= hi.y();
}

double point_rect_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& lo,
                           const Eigen::Vector2d& hi) {
  const double dx = std::max({lo.x() - p.x(), 0.0, p.x() - hi.x()});
  const double dy = std::max({lo.y() - p.y(), 0.0, p.y() - hi.y()});
  return std::sqrt(dx * dx + dy * dy);
}

void bbox(const Ring& ring, Eigen::Vector2d& lo, Eigen::Vector2d& hi) {
  lo = Eigen::Vector2d::Constant(kInf);
  hi = Eigen::Vector2d::Constant(-kInf);
  for (const auto& v : ring) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
}

// Distance outside the vertical interval [a, b] (0 inside).
double outside(double z, double a, double b) { return std::max({a - z, 0.0, z - b}); }

}  // namespace

double point_segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                              const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

double segment_segment_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                const Eigen::Vector2d& c, const Eigen::Vector2d& d) {
  if (segments_intersect(a, b, c, d)) return 0.0;
  return std::min(std::min(point_segment_distance(a, c, d), point_segment_distance(b, c, d)),
                  std::min(point_segment_distance(c, a, b), point_segment_distance(d, a, b)));
}

Prism make_building(const Building& b, int index, double inflate_m) {
  Prism p;
  p.is_zone = false;
  p.index = index;
  p.poly = b.footprint;
  p.floor_m = 0;
  p.top_m = b.height_m;
  p.inflate_m = inflate_m;
  bbox(p.poly.outer, p.lo_m, p.hi_m);
  return p;
}

Prism make_zone(const NoFlyZone& z, int index, double buffer_m) {
  Prism p;
  p.is_zone = true;
  p.index = index;
  p.circle = z.shape == NoFlyZone::Shape::kCircle;
  p.floor_m = z.floor_m;
  p.top_m = z.ceiling_m;
  p.inflate_m = buffer_m;
  if (p.circle) {
    p.center_m = z.center_m;
    p.radius_m = z.radius_m;
    p.lo_m = z.center_m - Eigen::Vector2d::Constant(z.radius_m);
    p.hi_m = z.center_m + Eigen::Vector2d::Constant(z.radius_m);
  } else {
    p.poly = z.polygon;
    bbox(p.poly.outer, p.lo_m, p.hi_m);
  }
  return p;
}

double signed_hdist(const Prism& p, const Eigen::Vector2d& q) {
  if (p.circle) return (q - p.center_m).norm() - p.radius_m;
  double d = distance_to_ring(p.poly.outer, q);
  for (const auto& h : p.poly.holes) d = std::min(d, distance_to_ring(h, q));
  return point_in_polygon(p.poly, q) ? -d : d;
}

double rect_hdist(const Prism& p, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  if (p.circle) return std::max(0.0, point_rect_distance(p.center_m, lo, hi) - p.radius_m);
  const Eigen::Vector2d mid = 0.5 * (lo + hi);
  if (point_in_polygon(p.poly, mid)) return 0.0;  // the rectangle's centre is in the area
  // A ring lying wholly in the rectangle: its vertices are boundary points of the area.
  if (in_rect(p.poly.outer.front(), lo, hi)) return 0.0;
  for (const auto& h : p.poly.holes) {
    if (in_rect(h.front(), lo, hi)) return 0.0;
  }
  const std::array<Eigen::Vector2d, 4> r{lo, Eigen::Vector2d(hi.x(), lo.y()), hi,
                                         Eigen::Vector2d(lo.x(), hi.y())};
  // No containment either way: the distance is between the boundaries (0 when they cross).
  double best = rect_ring_distance(p.poly.outer, r);
  for (const auto& h : p.poly.holes) best = std::min(best, rect_ring_distance(h, r));
  return best;
}

double segment_hdist(const Prism& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  if (p.circle) return std::max(0.0, point_segment_distance(p.center_m, a, b) - p.radius_m);
  if (point_in_polygon(p.poly, a) || point_in_polygon(p.poly, b)) return 0.0;
  // Neither end inside: the segment meets the area only by crossing the boundary.
  double best = kInf;
  auto ring_dist = [&](const Ring& ring) {
    const std::size_t n = ring.size();
    for (std::size_t i = 0; i < n && best > 0; ++i) {
      best = std::min(best, segment_segment_distance(a, b, ring[i], ring[(i + 1) % n]));
    }
  };
  ring_dist(p.poly.outer);
  for (const auto& h : p.poly.holes) ring_dist(h);
  return best;
}

bool contains(const Prism& p, const Eigen::Vector3d& q) {
  const Eigen::Vector2d q2 = q.head<2>();
  if (p.is_zone) {
    if (q.z() < p.floor_m || q.z() > p.top_m) return false;
    // Cheap reject on the bounding box grown by the buffer.
    if (point_rect_distance(q2, p.lo_m, p.hi_m) > p.inflate_m) return false;
    return signed_hdist(p, q2) <= p.inflate_m;
  }
  const double dv = outside(q.z(), p.floor_m, p.top_m);
  if (dv > p.inflate_m) return false;
  if (point_rect_distance(q2, p.lo_m, p.hi_m) > p.inflate_m) return false;
  const double dh = std::max(0.0, signed_hdist(p, q2));
  return dh * dh + dv * dv <= p.inflate_m * p.inflate_m;
}

double margin(const Prism& p, const Eigen::Vector3d& q) {
  const double dh = std::max(0.0, signed_hdist(p, q.head<2>()));
  if (p.is_zone) {
    if (q.z() < p.floor_m || q.z() > p.top_m) return kInf;
    return dh - p.inflate_m;
  }
  const double dv = outside(q.z(), p.floor_m, p.top_m);
  return std::sqrt(dh * dh + dv * dv) - p.inflate_m;
}

Overlap classify(const Prism& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const Eigen::Vector2d lo2 = lo.head<2>(), hi2 = hi.head<2>();
  // Horizontal bounds over the rectangle from the centre's signed distance (1-Lipschitz).
  const double gap = [&] {
    const double dx = std::max({p.lo_m.x() - hi2.x(), 0.0, lo2.x() - p.hi_m.x()});
    const double dy = std::max({p.lo_m.y() - hi2.y(), 0.0, lo2.y() - p.hi_m.y()});
    return std::sqrt(dx * dx + dy * dy);
  }();
  const double r = p.inflate_m;
  if (gap > r) return Overlap::kOut;
  const Eigen::Vector2d mid = 0.5 * (lo2 + hi2);
  const double half_diag = 0.5 * (hi2 - lo2).norm();
  const double sd = signed_hdist(p, mid);
  const double dh_min = std::max(0.0, sd - half_diag);
  const double dh_max = std::max(0.0, sd + half_diag);
  if (p.is_zone) {
    if (hi.z() < p.floor_m || lo.z() > p.top_m || dh_min > r) return Overlap::kOut;
    if (lo.z() >= p.floor_m && hi.z() <= p.top_m && dh_max <= r) return Overlap::kIn;
    return Overlap::kPartial;
  }
  const double dv_min = std::max({p.floor_m - hi.z(), 0.0, lo.z() - p.top_m});
  const double dv_max = std::max({p.floor_m - lo.z(), 0.0, hi.z() - p.top_m});
  if (dh_min * dh_min + dv_min * dv_min > r * r) return Overlap::kOut;
  if (dh_max * dh_max + dv_max * dv_max <= r * r) return Overlap::kIn;
  return Overlap::kPartial;
}

bool box_touches(const Prism& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  const Eigen::Vector2d lo2 = lo.head<2>(), hi2 = hi.head<2>();
  const double r = p.inflate_m;
  const double dx = std::max({p.lo_m.x() - hi2.x(), 0.0, lo2.x() - p.hi_m.x()});
  const double dy = std::max({p.lo_m.y() - hi2.y(), 0.0, lo2.y() - p.hi_m.y()});
  if (std::sqrt(dx * dx + dy * dy) > r) return false;
  if (p.is_zone) {
    if (hi.z() < p.floor_m || lo.z() > p.top_m) return false;
    return rect_hdist(p, lo2, hi2) <= r;
  }
  const double dv = std::max({p.floor_m - hi.z(), 0.0, lo.z() - p.top_m});
  if (dv > r) return false;
  const double dh = rect_hdist(p, lo2, hi2);
  // The nearest horizontal and vertical points can be taken together: the box is a product of a
  // rectangle and an interval, the prism a product of a footprint and an interval.
  return dh * dh + dv * dv <= r * r;
}

}  // namespace skylane::planner::detail
