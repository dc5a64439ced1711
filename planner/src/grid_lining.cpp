// Any-angle post-processing: line-of-sight pruning, corner tightening and arc rounding. Every
// segment is accepted only after segment_free_in_grid and the pitch limit, so the output keeps
// whatever clearance the inflated grid encodes.
#include "skylane/planner/grid_lining.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "skylane/planner/grid_line_of_sight.hpp"

namespace skylane::planner {
namespace {

constexpr double kGravity_mps2 = 9.80665;

struct Visible {
  const VoxelGrid& grid;
  double max_pitch_rad;
  bool operator()(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
    return segment_pitch_rad(a, b) <= max_pitch_rad + 1e-12 && segment_free_in_grid(grid, a, b);
  }
};

// Greedy pruning: from each anchor, the farthest later vertex found by galloping then
// bisection on the index among visible ones (visibility along a path is not monotone, so this
// is "a far visible vertex", always a valid shortcut).
std::vector<Eigen::Vector3d> prune(const Visible& vis, const std::vector<Eigen::Vector3d>& pts) {
  std::vector<Eigen::Vector3d> out{pts.front()};
  const std::size_t n = pts.size();
  std::size_t a = 0;
  while (a + 1 < n) {
    std::size_t good = a + 1, step = 1;
    std::size_t bad = n;  // first index known not visible (n: none known)
    while (good + step < n) {
      if (vis(pts[a], pts[good + step])) {
        good += step;
        step *= 2;
      } else {
        bad = good + step;
        break;
      }
    }
    if (bad == n && good + 1 < n && vis(pts[a], pts[n - 1])) good = n - 1;
    if (bad == n) bad = good + 1 < n ? n - 1 : n;
    while (bad != n && bad > good + 1) {
      const std::size_t mid = good + (bad - good) / 2;
      if (vis(pts[a], pts[mid]))
        good = mid;
      else
        bad = mid;
    }
    out.push_back(pts[good]);
    a = good;
  }
  return out;
}

// Removes every vertex whose neighbours see each other.
void drop_redundant(const Visible& vis, std::vector<Eigen::Vector3d>& pts) {
  std::size_t i = 1;
  while (i + 1 < pts.size()) {
    if (vis(pts[i - 1], pts[i + 1]))
      pts.erase(pts.begin() + static_cast<std::ptrdiff_t>(i));
    else
      ++i;
  }
}

}  // namespace

double turn_radius_m(double speed_mps, double bank_rad) {
  return speed_mps * speed_mps / (kGravity_mps2 * std::tan(bank_rad));
}

double segment_pitch_rad(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  if (d.squaredNorm() == 0) return 0;
  return std::atan2(std::abs(d.z()), std::hypot(d.x(), d.y()));
}

double polyline_length_m(const std::vector<Eigen::Vector3d>& pts) {
  double s = 0;
  for (std::size_t i = 1; i < pts.size(); ++i) s += (pts[i] - pts[i - 1]).norm();
  return s;
}

std::vector<Eigen::Vector3d> line_path(const VoxelGrid& grid,
                                       const std::vector<Eigen::Vector3d>& pts,
                                       double max_pitch_rad) {
  if (pts.size() < 3) return pts;
  const Visible vis{grid, max_pitch_rad};
  std::vector<Eigen::Vector3d> path = prune(vis, pts);
  drop_redundant(vis, path);
  // Corner tightening: replace corner v by two points on its legs, as far from v as a free
  // chord allows (bisection on t in (0, 1]); stop when a pass gains less than 1 mm.
  const double min_gain_m = 1e-3;
  for (int pass = 0; pass < 40 && path.size() > 2; ++pass) {
    const double before = polyline_length_m(path);
    std::vector<Eigen::Vector3d> next{path.front()};
    for (std::size_t i = 1; i + 1 < path.size(); ++i) {
      const Eigen::Vector3d& a = next.back();
      const Eigen::Vector3d& v = path[i];
      const Eigen::Vector3d& c = path[i + 1];
      double lo = 0, hi = 1;
      if (vis(a, c)) {
        continue;  // v is redundant
      }
      for (int it = 0; it < 30 && (hi - lo) * ((a - v).norm() + (c - v).norm()) > 1e-4; ++it) {
        const double t = 0.5 * (lo + hi);
        if (vis(v + t * (a - v), v + t * (c - v)))
          lo = t;
        else
          hi = t;
      }
      const Eigen::Vector3d p1 = v + lo * (a - v), p2 = v + lo * (c - v);
      const double gain = (p1 - v).norm() + (p2 - v).norm() - (p2 - p1).norm();
      if (lo > 0 && gain > 1e-6 && vis(a, p1) && vis(p2, c)) {
        next.push_back(p1);
        next.push_back(p2);
      } else {
        next.push_back(v);
      }
    }
    next.push_back(path.back());
    drop_redundant(vis, next);
    const double after = polyline_length_m(next);
    if (after >= before) break;
    path = std::move(next);
    if (before - after < min_gain_m) break;
  }
  return path;
}

std::vector<Eigen::Vector3d> round_corners(const VoxelGrid& grid,
                                           const std::vector<Eigen::Vector3d>& pts,
                                           const SmoothingSpec& spec, double max_pitch_rad,
                                           double* min_radius_used_m) {
  double min_used = std::numeric_limits<double>::infinity();
  if (pts.size() < 3 || spec.turn_radius_m <= 0) {
    if (min_radius_used_m) *min_radius_used_m = min_used;
    return pts;
  }
  const Visible vis{grid, max_pitch_rad};
  const double step = spec.sample_step_m > 0 ? spec.sample_step_m : 2.0;
  std::vector<Eigen::Vector3d> out{pts.front()};
  for (std::size_t i = 1; i + 1 < pts.size(); ++i) {
    const Eigen::Vector3d& p = pts[i - 1];
    const Eigen::Vector3d& v = pts[i];
    const Eigen::Vector3d& q = pts[i + 1];
    const double l1 = (v - p).norm(), l2 = (q - v).norm();
    const Eigen::Vector3d u1 = (v - p) / l1, u2 = (q - v) / l2;
    const double phi = std::acos(std::clamp(u1.dot(u2), -1.0, 1.0));  // turn angle
    if (phi < 1e-9 || phi > M_PI - 1e-6) {
      out.push_back(v);
      continue;
    }
    // Tangent length available on each leg: all of an end leg, half of a shared one, and never
    // behind the previous arc's end point.
    const double avail1 = std::min(i == 1 ? l1 : 0.5 * l1, (v - out.back()).norm());
    const double avail2 = i + 2 == pts.size() ? l2 : 0.5 * l2;
    const double tan_half = std::tan(0.5 * phi);
    double radius = std::min(spec.turn_radius_m, std::min(avail1, avail2) / tan_half);
    Eigen::Vector3d n = u2 - u2.dot(u1) * u1;  // towards the inside of the turn
    n.normalize();
    std::vector<Eigen::Vector3d> arc;
    for (; radius >= spec.min_radius_m; radius *= 0.5) {
      const double tl = radius * tan_half;
      const Eigen::Vector3d t1 = v - tl * u1;
      const Eigen::Vector3d centre = t1 + radius * n;
      const int k = std::max(1, static_cast<int>(std::ceil(radius * phi / step)));
      arc.clear();
      arc.push_back(t1);
      bool ok = vis(out.back(), t1);
      for (int j = 1; j <= k && ok; ++j) {
        const double th = phi * j / k;
        const Eigen::Vector3d pt =
            j == k
                ? Eigen::Vector3d(v + tl * u2)
                : Eigen::Vector3d(centre - radius * std::cos(th) * n + radius * std::sin(th) * u1);
        ok = vis(arc.back(), pt);
        arc.push_back(pt);
      }
      if (ok) break;
    }
    if (radius >= spec.min_radius_m) {
      out.insert(out.end(), arc.begin(), arc.end());
      min_used = std::min(min_used, radius);
    } else {
      out.push_back(v);
    }
  }
  out.push_back(pts.back());
  if (min_radius_used_m) *min_radius_used_m = min_used;
  return out;
}

}  // namespace skylane::planner
