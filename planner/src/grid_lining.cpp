// Any-angle post-processing: line-of-sight pruning, corner tightening and arc rounding. Every
// segment is accepted only after segment_free and the pitch limit, so the output keeps
// whatever clearance the inflated grid encodes.
#include "skylane/planner/grid_lining.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "skylane/planner/line_of_sight.hpp"

namespace skylane::planner {
namespace {

constexpr double kGravity_mps2 = 9.80665;

struct Visible {
  const VoxelGrid& grid;
  double max_pitch_rad;
  bool operator()(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
    return segment_pitch_rad(a, b) <= max_pitch_rad + 1e-12 && segment_free(grid, a, b);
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

namespace {

// Samples the arc of centre c and radius r from angle th0 to th1 (th1 > th0, counter-clockwise
// in the plane basis (e1, e2)) into out, every <= step metres of arc; the start point is not
// appended, the end point is.
void sample_arc(const Eigen::Vector3d& c, double r, const Eigen::Vector3d& e1,
                const Eigen::Vector3d& e2, double th0, double th1, double step,
                std::vector<Eigen::Vector3d>& out) {
  const int k = std::max(1, static_cast<int>(std::ceil(r * (th1 - th0) / step)));
  for (int j = 1; j <= k; ++j) {
    const double th = th0 + (th1 - th0) * j / k;
    out.push_back(c + r * (std::cos(th) * e1 + std::sin(th) * e2));
  }
}

// Tangent point on the circle (centre c, radius r; plane basis e1, e2, counter-clockwise travel)
// of the line through the outside point p: the one where travel from p joins the circle
// (arrive = true) or where travel leaves it towards p (arrive = false). Returns the angle of the
// tangent point; false when p is not outside the circle.
bool tangent_angle(const Eigen::Vector2d& p, double r, bool arrive, double& th) {
  const double d = p.norm();
  if (d <= r * (1 + 1e-9)) return false;
  const double alpha = std::acos(r / d);  // angle at the centre between p and the tangent point
  const double base = std::atan2(p.y(), p.x());
  // At angle t the counter-clockwise velocity is (-sin t, cos t): travel from p reaches the
  // circle tangentially at base + alpha, and leaves it towards p at base - alpha.
  th = arrive ? base + alpha : base - alpha;
  return true;
}

}  // namespace

std::vector<Eigen::Vector3d> round_corners(const VoxelGrid& grid,
                                           const std::vector<Eigen::Vector3d>& pts,
                                           const SmoothingSpec& spec, double max_pitch_rad,
                                           double* min_radius_used_m, RoundingStats* stats) {
  double min_used = std::numeric_limits<double>::infinity();
  double detour_left = spec.max_detour_m;
  if (stats) *stats = RoundingStats{pts.size() > 2 ? pts.size() - 2 : 0, 0};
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
      if (stats && phi < 1e-9) --stats->corners;  // not a corner
      out.push_back(v);
      continue;
    }
    // Tangent length available on each leg: all of an end leg, half of a shared one, and never
    // behind the previous arc's end point.
    const double avail1 = std::min(i == 1 ? l1 : 0.5 * l1, (v - out.back()).norm());
    const double avail2 = i + 2 == pts.size() ? l2 : 0.5 * l2;
    const double tan_half = std::tan(0.5 * phi);
    // The fillet must fit the legs; the arc through the corner only needs the neighbours
    // outside its circle, so it may start from the full turn radius.
    const double fillet_max_m = std::min(avail1, avail2) / tan_half;
    double radius = spec.turn_radius_m;
    Eigen::Vector3d n = u2 - u2.dot(u1) * u1;  // towards the inside of the turn
    n.normalize();
    std::vector<Eigen::Vector3d> arc;
    bool done = false;
    for (; radius >= spec.min_radius_m && !done; radius *= 0.5) {
      // 1. The fillet: tangent to both legs, inside the corner (shortens the path).
      bool ok = false;
      if (radius <= fillet_max_m) {
        const double tl = radius * tan_half;
        const Eigen::Vector3d t1 = v - tl * u1;
        const Eigen::Vector3d centre = t1 + radius * n;
        const int k = std::max(1, static_cast<int>(std::ceil(radius * phi / step)));
        arc.clear();
        arc.push_back(t1);
        ok = vis(out.back(), t1);
        for (int j = 1; j <= k && ok; ++j) {
          const double th = phi * j / k;
          const Eigen::Vector3d pt = j == k ? Eigen::Vector3d(v + tl * u2)
                                            : Eigen::Vector3d(centre - radius * std::cos(th) * n +
                                                              radius * std::sin(th) * u1);
          ok = vis(arc.back(), pt);
          arc.push_back(pt);
        }
      }
      if (ok) {
        done = true;
        break;
      }
      // 2. The arc through the corner: same radius, its apex at v (centre on the inner
      // bisector), joined by tangents from the previous path point and from the next vertex.
      // It runs outside both legs near v, where a taut path touches the inflated obstacles, so
      // it is usually clear where the fillet is not; it lengthens the path, within the budget.
      if (detour_left <= 0) continue;
      const Eigen::Vector3d w = (u2 - u1).normalized();  // inner bisector
      const Eigen::Vector3d c = v + radius * w;
      // Plane basis: e1 from the centre to the apex v, e2 = the travel direction at v.
      const Eigen::Vector3d e1 = -w;
      const Eigen::Vector3d e2 = (u1 + u2).normalized();
      const Eigen::Vector3d& from = out.back();
      const Eigen::Vector2d pf((from - c).dot(e1), (from - c).dot(e2));
      const Eigen::Vector2d pq((q - c).dot(e1), (q - c).dot(e2));
      double th_in = 0, th_out = 0;
      if (!tangent_angle(pf, radius, true, th_in) || !tangent_angle(pq, radius, false, th_out))
        continue;
      // Travel is counter-clockwise in (e1, e2) (e2 is the velocity at angle 0): the arc runs
      // from th_in < 0 through the apex (0) to th_out > 0.
      th_in = std::remainder(th_in, 2 * M_PI);
      th_out = std::remainder(th_out, 2 * M_PI);
      if (!(th_in < 0 && th_out > 0)) continue;
      const Eigen::Vector3d a_in = c + radius * (std::cos(th_in) * e1 + std::sin(th_in) * e2);
      arc.clear();
      arc.push_back(a_in);
      sample_arc(c, radius, e1, e2, th_in, 0.0, step, arc);
      arc.back() = v;  // the apex exactly
      sample_arc(c, radius, e1, e2, 0.0, th_out, step, arc);
      const double added = (a_in - from).norm() + radius * (th_out - th_in) +
                           (q - arc.back()).norm() - (v - from).norm() - l2;
      if (added > detour_left) continue;
      ok = vis(from, a_in);
      for (std::size_t j = 1; j < arc.size() && ok; ++j) ok = vis(arc[j - 1], arc[j]);
      ok = ok && vis(arc.back(), q);
      if (ok) {
        detour_left -= std::max(0.0, added);
        done = true;
        break;
      }
    }
    if (done) {
      out.insert(out.end(), arc.begin(), arc.end());
      min_used = std::min(min_used, radius);
      if (stats) ++stats->rounded;
    } else {
      out.push_back(v);
    }
  }
  out.push_back(pts.back());
  if (min_radius_used_m) *min_radius_used_m = min_used;
  return out;
}

}  // namespace skylane::planner
