#include "skylane/planner/polygon.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace skylane::planner {
namespace {

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

bool on_segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
  return std::min(a.x(), b.x()) <= p.x() && p.x() <= std::max(a.x(), b.x()) &&
         std::min(a.y(), b.y()) <= p.y() && p.y() <= std::max(a.y(), b.y());
}

int sign(double v) { return (v > 0) - (v < 0); }

double point_segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                              const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (a + t * ab - p).norm();
}

}  // namespace

double signed_area(const Ring& ring) {
  double twice = 0;
  const std::size_t n = ring.size();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& a = ring[i];
    const auto& b = ring[(i + 1) % n];
    twice += a.x() * b.y() - b.x() * a.y();
  }
  return 0.5 * twice;
}

bool point_in_ring(const Ring& ring, const Eigen::Vector2d& p) {
  const std::size_t n = ring.size();
  bool inside = false;
  for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
    const auto& a = ring[i];
    const auto& b = ring[j];
    if (sign(cross(a, b, p)) == 0 && on_segment(a, b, p)) return true;
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

bool point_in_polygon(const Polygon& poly, const Eigen::Vector2d& p) {
  if (!point_in_ring(poly.outer, p)) return false;
  for (const auto& h : poly.holes) {
    if (point_in_ring(h, p) && distance_to_ring(h, p) > 0) return false;
  }
  return true;
}

double distance_to_ring(const Ring& ring, const Eigen::Vector2d& p) {
  double best = std::numeric_limits<double>::infinity();
  const std::size_t n = ring.size();
  for (std::size_t i = 0; i < n; ++i) {
    best = std::min(best, point_segment_distance(p, ring[i], ring[(i + 1) % n]));
  }
  return best;
}

double distance_to_polygon(const Polygon& poly, const Eigen::Vector2d& p) {
  if (point_in_polygon(poly, p)) return 0.0;
  double best = distance_to_ring(poly.outer, p);
  for (const auto& h : poly.holes) best = std::min(best, distance_to_ring(h, p));
  return best;
}

bool segments_intersect(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                        const Eigen::Vector2d& c, const Eigen::Vector2d& d) {
  const int d1 = sign(cross(c, d, a));
  const int d2 = sign(cross(c, d, b));
  const int d3 = sign(cross(a, b, c));
  const int d4 = sign(cross(a, b, d));
  if (d1 != d2 && d3 != d4) return true;
  if (d1 == 0 && on_segment(c, d, a)) return true;
  if (d2 == 0 && on_segment(c, d, b)) return true;
  if (d3 == 0 && on_segment(a, b, c)) return true;
  if (d4 == 0 && on_segment(a, b, d)) return true;
  return false;
}

std::optional<std::string> ring_problem(const Ring& ring) {
  const std::size_t n = ring.size();
  if (n < 3) return "a polygon ring needs at least 3 vertices, got " + std::to_string(n);
  for (const auto& v : ring) {
    if (!std::isfinite(v.x()) || !std::isfinite(v.y())) return "a vertex is not a finite number";
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      if (ring[i] == ring[j]) {
        return "vertices " + std::to_string(i) + " and " + std::to_string(j) +
               " are the same point";
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      const bool adjacent = j == i + 1 || (i == 0 && j == n - 1);
      if (adjacent) continue;
      if (segments_intersect(ring[i], ring[(i + 1) % n], ring[j], ring[(j + 1) % n])) {
        return "edges " + std::to_string(i) + " and " + std::to_string(j) +
               " cross (self-intersecting polygon)";
      }
    }
  }
  if (std::abs(signed_area(ring)) <= 0) return "the ring has zero area";
  return std::nullopt;
}

}  // namespace skylane::planner
