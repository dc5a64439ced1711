#pragma once
// An exact oracle for the paper's clearance requirement, independent of the planner: the
// Euclidean shortest path in the plane that keeps >= r from every zone polygon, by visibility
// graph + Dijkstra; plus random zone layouts and a conservative rasteriser of the buffered zones
// into a single-layer planning grid. Shared by lining_oracle_test.cpp and the oracle bench.
//
// Oracle construction. The free space is {x : dist(x, P_i) >= r for all zones}; its boundary is
// made of offset edges and arcs of radius r around convex vertices, and a shortest path bends
// only on those arcs. Nodes: start, goal and points on every convex vertex's arc (the two edge
// normals exactly, and steps of at most dtheta between); nodes closer than r to a zone dropped.
// Edges: node pairs whose segment keeps >= r cos(dtheta / 2) from every zone (the chord between
// two arc neighbours dips to exactly that); from an arc node only segments within 2 dtheta of
// the tangent are tried (a taut path leaves an arc tangentially; sampling moves the tangent
// point by <= dtheta / 2).
// Error bound (r = 20 m, dtheta = 2 deg): the clearance used is short of r by
// eta = r (1 - cos(dtheta / 2)) = 3.0 mm, which can shorten the path by at most eta times its
// total turning angle (<= 2 pi per zone wrapped: <= 0.19 m for 10 zones); sampling the tangent
// points lengthens it by at most r dtheta^2 / 4 = 6.1 mm per tangency. So
// |oracle - exact| < 0.3 m on every layout here, far under the 15 m tolerance being tested.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <queue>
#include <random>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/planner/voxel_grid.hpp"

namespace skylane::test::oracle {

using V2 = Eigen::Vector2d;
using Ring = planner::Ring;

inline double cross(const V2& a, const V2& b) { return a.x() * b.y() - a.y() * b.x(); }

inline double point_segment_distance(const V2& p, const V2& a, const V2& b) {
  const V2 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

inline bool segments_cross(const V2& a, const V2& b, const V2& c, const V2& d) {
  const double d1 = cross(b - a, c - a), d2 = cross(b - a, d - a);
  const double d3 = cross(d - c, a - c), d4 = cross(d - c, b - c);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0)) && d1 != 0 && d2 != 0 && d3 != 0 &&
         d4 != 0;
}

inline double segment_segment_distance(const V2& a, const V2& b, const V2& c, const V2& d) {
  if (segments_cross(a, b, c, d)) return 0;
  return std::min({point_segment_distance(a, c, d), point_segment_distance(b, c, d),
                   point_segment_distance(c, a, b), point_segment_distance(d, a, b)});
}

inline bool inside(const Ring& ring, const V2& p) {
  bool in = false;
  for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
    const V2& a = ring[i];
    const V2& b = ring[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

// Distance from segment [a, b] to the polygon's area (0 when they meet).
inline double segment_polygon_distance(const V2& a, const V2& b, const Ring& ring) {
  if (inside(ring, a) || inside(ring, b)) return 0;
  double d = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < ring.size(); ++i)
    d = std::min(d, segment_segment_distance(a, b, ring[i], ring[(i + 1) % ring.size()]));
  return d;
}

inline double point_polygon_distance(const V2& p, const Ring& ring) {
  return segment_polygon_distance(p, p, ring);
}

struct Layout {
  std::vector<Ring> zones;  // counter-clockwise
  V2 start, goal;
};

// Uniform [0, 1) from 53 raw bits (bit-identical on every standard library).
inline double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1p-53; }
inline double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * uniform01(rng);
}

// 1-10 zones, convex (vertices on a circle) or concave (star-shaped, radii 35-100 %), 3-12
// vertices (simple: star-shaped around their centre), radius 40-300 m, placed along a trip of
// trip_min_m..trip_max_m; start and goal keep
// >= r + 10 m from every zone.
inline Layout random_layout(std::mt19937_64& rng, double trip_min_m, double trip_max_m,
                            double r_m) {
  Layout l;
  const double len = uniform(rng, trip_min_m, trip_max_m), dir = uniform(rng, 0, 2 * M_PI);
  l.start = V2(0, 0);
  l.goal = len * V2(std::cos(dir), std::sin(dir));
  const V2 u = l.goal.normalized(), n(-u.y(), u.x());
  const int zones = 1 + static_cast<int>(rng() % 10);
  while (static_cast<int>(l.zones.size()) < zones) {
    const double radius = uniform(rng, 40, std::min(300.0, 0.25 * len));
    const V2 c =
        l.start + uniform(rng, 0.15, 0.85) * len * u + uniform(rng, -0.6, 0.6) * radius * n;
    const int m = 3 + static_cast<int>(rng() % 10);
    const bool convex = rng() % 2 == 0;
    std::vector<double> ang(m);
    for (auto& a : ang) a = uniform(rng, 0, 2 * M_PI);
    std::sort(ang.begin(), ang.end());
    // Every angular gap < pi keeps c in the kernel: each edge then lies in its own wedge around
    // c and the ring is simple (a gap > pi lets the closing edge cross the others).
    double max_gap = 2 * M_PI - (ang.back() - ang.front());
    for (int i = 1; i < m; ++i) max_gap = std::max(max_gap, ang[i] - ang[i - 1]);
    if (max_gap >= 0.95 * M_PI) continue;
    Ring ring;
    for (int i = 0; i < m; ++i) {
      const double rr = convex ? radius : radius * uniform(rng, 0.35, 1.0);
      ring.push_back(c + rr * V2(std::cos(ang[i]), std::sin(ang[i])));
    }
    double area = 0;
    for (int i = 0; i < m; ++i) area += cross(ring[i], ring[(i + 1) % m]);
    if (area < 100.0 || point_polygon_distance(l.start, ring) < r_m + 10 ||
        point_polygon_distance(l.goal, ring) < r_m + 10)
      continue;
    l.zones.push_back(ring);
  }
  return l;
}

// Shortest path length (m) from start to goal keeping r from every zone; +inf when none.
inline double shortest_path(const Layout& l, double r_m, double dtheta_rad = 2.0 * M_PI / 180) {
  struct Node {
    V2 p;
    V2 c;  // arc centre (the zone vertex); unused for start / goal
    bool arc;
  };
  std::vector<Node> nodes{{l.start, V2::Zero(), false}, {l.goal, V2::Zero(), false}};
  for (const Ring& ring : l.zones) {
    const std::size_t m = ring.size();
    for (std::size_t i = 0; i < m; ++i) {
      const V2& v = ring[i];
      const V2 d0 = (v - ring[(i + m - 1) % m]).normalized(),
               d1 = (ring[(i + 1) % m] - v).normalized();
      const double turn = std::atan2(cross(d0, d1), d0.dot(d1));  // > 0: convex (CCW ring)
      if (turn <= 0) continue;
      const double a0 = std::atan2(-d0.x(), d0.y());  // outward normal of the incoming edge
      const int k = static_cast<int>(std::ceil(turn / dtheta_rad));
      for (int j = 0; j <= k; ++j) {
        const double a = a0 + turn * j / k;
        const V2 p = v + r_m * V2(std::cos(a), std::sin(a));
        bool ok = true;
        for (const Ring& z : l.zones) ok = ok && point_polygon_distance(p, z) >= r_m - 1e-6;
        if (ok) nodes.push_back({p, v, true});
      }
    }
  }
  const double clear = r_m * std::cos(0.5 * dtheta_rad) - 1e-9;
  const double tangent_tol = r_m * std::sin(2 * dtheta_rad);
  const double inward_tol = r_m * std::sin(0.5 * dtheta_rad) + 1e-9;
  auto leaves_ok = [&](const Node& a, const V2& to) {
    if (!a.arc) return true;
    const double s = (a.p - a.c).dot((to - a.p).normalized());
    return s >= -inward_tol && s <= tangent_tol;
  };
  const std::size_t n = nodes.size();
  std::vector<std::vector<std::pair<std::size_t, double>>> adj(n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      if (!leaves_ok(nodes[i], nodes[j].p) || !leaves_ok(nodes[j], nodes[i].p)) continue;
      bool ok = true;
      for (const Ring& z : l.zones)
        if (segment_polygon_distance(nodes[i].p, nodes[j].p, z) < clear) {
          ok = false;
          break;
        }
      if (!ok) continue;
      const double w = (nodes[i].p - nodes[j].p).norm();
      adj[i].push_back({j, w});
      adj[j].push_back({i, w});
    }
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  using Item = std::pair<double, std::size_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> pq;
  dist[0] = 0;
  pq.push({0, 0});
  while (!pq.empty()) {
    auto [d, i] = pq.top();
    pq.pop();
    if (d > dist[i]) continue;
    if (i == 1) return d;
    for (auto [j, w] : adj[i])
      if (d + w < dist[j]) {
        dist[j] = d + w;
        pq.push({d + w, j});
      }
  }
  return std::numeric_limits<double>::infinity();
}

struct Raster {
  planner::VoxelGrid grid;  // one layer, 8-connected planning
  int sx = 0, sy = 0, gx = 0, gy = 0;
  V2 start, goal;  // the cell centres of the start and goal cells (the oracle's endpoints)
};

// A cell is blocked iff its closed square comes within < r of a zone: exact (square-polygon
// distance) in the band r <= dist(centre) < r + half diagonal, where the centre test decides.
inline Raster rasterise(const Layout& l, double r_m, double res_m) {
  V2 lo = l.start.cwiseMin(l.goal), hi = l.start.cwiseMax(l.goal);
  for (const Ring& z : l.zones)
    for (const V2& p : z) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  lo -= V2::Constant(r_m + 8 * res_m);
  hi += V2::Constant(r_m + 8 * res_m);
  // The start is a cell centre: origin = start - (k + 0.5) res.
  const V2 k0 = ((l.start - lo) / res_m).array().floor();
  const V2 origin = l.start - res_m * (k0 + V2::Constant(0.5));
  Raster out;
  const int nx = static_cast<int>(std::ceil((hi.x() - origin.x()) / res_m));
  const int ny = static_cast<int>(std::ceil((hi.y() - origin.y()) / res_m));
  out.grid = planner::VoxelGrid(nx, ny, 1, res_m, Eigen::Vector3d(origin.x(), origin.y(), 0));
  out.sx = static_cast<int>(k0.x());
  out.sy = static_cast<int>(k0.y());
  out.gx = static_cast<int>(std::floor((l.goal.x() - origin.x()) / res_m));
  out.gy = static_cast<int>(std::floor((l.goal.y() - origin.y()) / res_m));
  out.start = l.start;
  out.goal = origin + res_m * V2(out.gx + 0.5, out.gy + 0.5);
  const double hd = res_m * std::sqrt(0.5);
  for (const Ring& z : l.zones) {
    V2 zlo = z[0], zhi = z[0];
    for (const V2& p : z) zlo = zlo.cwiseMin(p), zhi = zhi.cwiseMax(p);
    const int x0 =
        std::max(0, static_cast<int>(std::floor((zlo.x() - r_m - origin.x()) / res_m)) - 1);
    const int x1 =
        std::min(nx - 1, static_cast<int>(std::floor((zhi.x() + r_m - origin.x()) / res_m)) + 1);
    const int y0 =
        std::max(0, static_cast<int>(std::floor((zlo.y() - r_m - origin.y()) / res_m)) - 1);
    const int y1 =
        std::min(ny - 1, static_cast<int>(std::floor((zhi.y() + r_m - origin.y()) / res_m)) + 1);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        if (out.grid.is_blocked(x, y, 0)) continue;
        const V2 c0 = origin + res_m * V2(x, y);
        const V2 centre = c0 + V2::Constant(0.5 * res_m);
        const double dc = point_polygon_distance(centre, z);
        bool blocked = dc < r_m;
        if (!blocked && dc < r_m + hd) {
          const V2 sq[4] = {c0, c0 + V2(res_m, 0), c0 + V2(res_m, res_m), c0 + V2(0, res_m)};
          double ds = std::numeric_limits<double>::infinity();
          for (const V2& p : z)
            if (p.x() >= c0.x() && p.x() <= c0.x() + res_m && p.y() >= c0.y() &&
                p.y() <= c0.y() + res_m)
              ds = 0;
          for (int e = 0; e < 4 && ds >= r_m; ++e)
            for (std::size_t i = 0; i < z.size(); ++i)
              ds = std::min(ds, segment_segment_distance(sq[e], sq[(e + 1) % 4], z[i],
                                                         z[(i + 1) % z.size()]));
          blocked = ds < r_m;
        }
        if (blocked) out.grid.set_blocked(x, y, 0);
      }
  }
  return out;
}

}  // namespace skylane::test::oracle
