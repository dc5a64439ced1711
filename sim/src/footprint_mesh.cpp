#include "skylane/sim/footprint_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "skylane/planner/polygon.hpp"

namespace skylane::sim {

namespace {

using Vec2 = Eigen::Vector2d;

double cross(const Vec2& o, const Vec2& a, const Vec2& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Strictly inside or on the edges of the counter-clockwise triangle abc.
bool in_triangle(const Vec2& p, const Vec2& a, const Vec2& b, const Vec2& c) {
  return cross(a, b, p) >= 0 && cross(b, c, p) >= 0 && cross(c, a, p) >= 0;
}

// Merges hole `h` (clockwise, indices into verts) into `poly` (counter-clockwise) through a
// bridge from the hole's rightmost vertex to a visible vertex of poly (Eberly's construction).
void bridge_hole(std::vector<std::uint32_t>& poly, const std::vector<std::uint32_t>& hole,
                 const std::vector<Vec2>& v) {
  std::size_t mi = 0;
  for (std::size_t i = 1; i < hole.size(); ++i)
    if (v[hole[i]].x() > v[hole[mi]].x()) mi = i;
  const Vec2 m = v[hole[mi]];
  // Ray from m towards +x: nearest edge of poly it crosses.
  double best_x = std::numeric_limits<double>::infinity();
  std::size_t best_edge = poly.size();
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vec2& a = v[poly[i]];
    const Vec2& b = v[poly[(i + 1) % poly.size()]];
    if (a.y() == b.y()) continue;
    if (!((a.y() <= m.y() && m.y() <= b.y()) || (b.y() <= m.y() && m.y() <= a.y()))) continue;
    const double t = (m.y() - a.y()) / (b.y() - a.y());
    const double x = a.x() + t * (b.x() - a.x());
    if (x >= m.x() && x < best_x) {
      best_x = x;
      best_edge = i;
    }
  }
  std::size_t pick = 0;
  if (best_edge == poly.size()) {
    // No crossing (degenerate input): the nearest vertex of poly.
    double bd = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const double d = (v[poly[i]] - m).squaredNorm();
      if (d < bd) bd = d, pick = i;
    }
  } else {
    const std::size_t ia = best_edge, ib = (best_edge + 1) % poly.size();
    pick = v[poly[ia]].x() > v[poly[ib]].x() ? ia : ib;
    const Vec2 hit(best_x, m.y());
    const Vec2 p = v[poly[pick]];
    // Reflex vertices of poly inside triangle (m, hit, p) may hide p: take the one with the
    // smallest angle to the ray (ties: nearest).
    Vec2 ta = m, tb = hit, tc = p;
    if (cross(ta, tb, tc) < 0) std::swap(tb, tc);
    double best_angle = std::numeric_limits<double>::infinity(), best_d = best_angle;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Vec2& q = v[poly[i]];
      if (i == pick) continue;
      const Vec2& prev = v[poly[(i + poly.size() - 1) % poly.size()]];
      const Vec2& next = v[poly[(i + 1) % poly.size()]];
      if (cross(prev, q, next) > 0) continue;  // convex
      if (q.x() < m.x() || !in_triangle(q, ta, tb, tc)) continue;
      const Vec2 d = q - m;
      const double angle = std::abs(std::atan2(d.y(), d.x()));
      const double dist = d.squaredNorm();
      if (angle < best_angle || (angle == best_angle && dist < best_d)) {
        best_angle = angle, best_d = dist, pick = i;
      }
    }
  }
  std::vector<std::uint32_t> merged;
  merged.reserve(poly.size() + hole.size() + 2);
  merged.insert(merged.end(), poly.begin(), poly.begin() + static_cast<long>(pick) + 1);
  for (std::size_t k = 0; k <= hole.size(); ++k) merged.push_back(hole[(mi + k) % hole.size()]);
  merged.push_back(poly[pick]);
  merged.insert(merged.end(), poly.begin() + static_cast<long>(pick) + 1, poly.end());
  poly = std::move(merged);
}

}  // namespace

Triangulation triangulate(const planner::Polygon& footprint) {
  Triangulation out;
  auto& v = out.vertices_m;
  auto add_ring = [&](const planner::Ring& r, bool want_ccw) {
    std::vector<std::uint32_t> idx;
    const auto base = static_cast<std::uint32_t>(v.size());
    v.insert(v.end(), r.begin(), r.end());
    for (std::uint32_t i = 0; i < r.size(); ++i) idx.push_back(base + i);
    if ((planner::signed_area(r) > 0) != want_ccw) std::reverse(idx.begin(), idx.end());
    return idx;
  };
  if (footprint.outer.size() < 3) return out;
  std::vector<std::uint32_t> poly = add_ring(footprint.outer, true);
  std::vector<std::vector<std::uint32_t>> holes;
  for (const auto& h : footprint.holes)
    if (h.size() >= 3) holes.push_back(add_ring(h, false));
  // Holes with the rightmost vertex first, so each bridge sees the holes already merged.
  auto max_x = [&](const std::vector<std::uint32_t>& h) {
    double x = -std::numeric_limits<double>::infinity();
    for (auto i : h) x = std::max(x, v[i].x());
    return x;
  };
  std::stable_sort(holes.begin(), holes.end(),
                   [&](const auto& a, const auto& b) { return max_x(a) > max_x(b); });
  for (const auto& h : holes) bridge_hole(poly, h, v);

  // Ear clipping on the weakly simple merged ring (bridge vertices appear twice).
  while (poly.size() > 3) {
    const std::size_t n = poly.size();
    std::size_t ear = n;
    double fallback_area = -std::numeric_limits<double>::infinity();
    std::size_t fallback = 0;
    for (std::size_t i = 0; i < n && ear == n; ++i) {
      const std::uint32_t ia = poly[(i + n - 1) % n], ib = poly[i], ic = poly[(i + 1) % n];
      const Vec2 &a = v[ia], &b = v[ib], &c = v[ic];
      const double area = cross(a, b, c);
      if (area > fallback_area) fallback_area = area, fallback = i;
      if (area <= 0) continue;
      bool empty = true;
      for (std::size_t k = 0; k < n && empty; ++k) {
        const std::uint32_t iq = poly[k];
        const Vec2& q = v[iq];
        // Duplicated bridge vertices coincide with a corner: they do not block the ear.
        if (q == a || q == b || q == c) continue;
        if (in_triangle(q, a, b, c)) empty = false;
      }
      if (empty) ear = i;
    }
    if (ear == n) ear = fallback;
    const std::size_t i = ear;
    if (fallback_area > 0 || ear != fallback)
      out.triangles.push_back({poly[(i + n - 1) % n], poly[i], poly[(i + 1) % n]});
    poly.erase(poly.begin() + static_cast<long>(i));
  }
  if (poly.size() == 3 && cross(v[poly[0]], v[poly[1]], v[poly[2]]) > 0)
    out.triangles.push_back({poly[0], poly[1], poly[2]});
  return out;
}

PrismMesh extrude(const planner::Polygon& footprint, double floor_m, double top_m) {
  const Triangulation t = triangulate(footprint);
  PrismMesh m;
  const auto n = static_cast<std::uint32_t>(t.vertices_m.size());
  m.vertices_m.reserve(2 * n);
  for (const auto& p : t.vertices_m) m.vertices_m.emplace_back(p.x(), p.y(), floor_m);
  for (const auto& p : t.vertices_m) m.vertices_m.emplace_back(p.x(), p.y(), top_m);
  for (const auto& tri : t.triangles) {
    m.triangles.push_back({tri[0], tri[2], tri[1]});              // bottom, facing down
    m.triangles.push_back({tri[0] + n, tri[1] + n, tri[2] + n});  // top, facing up
  }
  // Walls: one quad per edge of every ring (rings are stored back to back in input order).
  std::uint32_t base = 0;
  // Outward normals: along a counter-clockwise outer ring (clockwise hole) the solid is on the
  // left.
  auto walls = [&](const planner::Ring& r, bool outer) {
    if (r.size() < 3) return;  // not added by triangulate() either
    const auto k = static_cast<std::uint32_t>(r.size());
    const bool flip = (planner::signed_area(r) > 0) != outer;
    for (std::uint32_t i = 0; i < k; ++i) {
      std::uint32_t a = base + i, b = base + (i + 1) % k;
      if (flip) std::swap(a, b);
      m.triangles.push_back({a, b, b + n});
      m.triangles.push_back({a, b + n, a + n});
    }
    base += k;
  };
  if (footprint.outer.size() < 3) return m;
  walls(footprint.outer, true);
  for (const auto& h : footprint.holes) walls(h, false);
  return m;
}

}  // namespace skylane::sim
