#include "skylane/traffic/echelon_policy.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace skylane::traffic {
namespace {

constexpr double kTwoPi = 6.283185307179586;

std::vector<Eigen::Vector2d> track_of(const EchelonInput& f) {
  if (f.track_m.size() >= 2) return f.track_m;
  return {f.origin_m.head<2>(), f.destination_m.head<2>()};
}

// Minimum over t in [0, dt] of |d + dv t|^2.
double min_dist2(const Eigen::Vector2d& d, const Eigen::Vector2d& dv, double dt) {
  const double a = dv.squaredNorm();
  const double t = a > 0 ? std::clamp(-d.dot(dv) / a, 0.0, dt) : 0.0;
  return (d + dv * t).squaredNorm();
}

// Position and velocity of a trajectory on the segment containing time t (clamped).
struct Seg {
  Eigen::Vector2d p, v;
};
Seg seg_at(const Trajectory4d& tr, std::size_t k, double t) {
  const double dt = tr.t_s[k + 1] - tr.t_s[k];
  const Eigen::Vector2d v =
      dt > 0 ? Eigen::Vector2d((tr.pos_m[k + 1] - tr.pos_m[k]) / dt) : Eigen::Vector2d::Zero();
  return {tr.pos_m[k] + v * (t - tr.t_s[k]), v};
}

// Flight indices sorted by key, ties by index (a total, deterministic order).
std::vector<std::size_t> order_by(const std::vector<double>& key) {
  std::vector<std::size_t> order(key.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return key[x] != key[y] ? key[x] < key[y] : x < y;
  });
  return order;
}

}  // namespace

double track_angle_rad(const EchelonInput& f) {
  const Eigen::Vector2d d = (f.destination_m - f.origin_m).head<2>();
  if (d.squaredNorm() == 0) return 0.0;
  const double a = std::atan2(d.x(), d.y());  // east over north: clockwise from north
  return a < 0 ? a + kTwoPi : a;
}

double trip_length_m(const EchelonInput& f) {
  const auto tr = track_of(f);
  double len = 0;
  for (std::size_t k = 1; k < tr.size(); ++k) len += (tr[k] - tr[k - 1]).norm();
  return len;
}

Trajectory4d make_trajectory(const EchelonInput& f) {
  Trajectory4d out;
  const auto tr = track_of(f);
  double t = f.departure_s;
  out.lo_m = out.hi_m = tr.front();
  out.t_s.push_back(t);
  out.pos_m.push_back(tr.front());
  for (std::size_t k = 1; k < tr.size(); ++k) {
    const double len = (tr[k] - tr[k - 1]).norm();
    if (len == 0) continue;
    t += len / f.speed_mps;
    out.t_s.push_back(t);
    out.pos_m.push_back(tr[k]);
    out.lo_m = out.lo_m.cwiseMin(tr[k]);
    out.hi_m = out.hi_m.cwiseMax(tr[k]);
  }
  if (out.t_s.size() == 1) {  // zero-length trip: a point at the departure time
    out.t_s.push_back(t);
    out.pos_m.push_back(tr.front());
  }
  return out;
}

bool predicted_conflict(const Trajectory4d& a, const Trajectory4d& b, double rpz_m) {
  const double t0 = std::max(a.start_s(), b.start_s()), t1 = std::min(a.end_s(), b.end_s());
  if (t0 > t1) return false;
  if ((a.lo_m.array() - rpz_m > b.hi_m.array()).any() ||
      (b.lo_m.array() - rpz_m > a.hi_m.array()).any())
    return false;
  const double r2 = rpz_m * rpz_m;
  // Walk the merged breakpoints; on each piece both motions are linear.
  std::size_t i = 0, j = 0;
  while (i + 2 < a.t_s.size() && a.t_s[i + 1] <= t0) ++i;
  while (j + 2 < b.t_s.size() && b.t_s[j + 1] <= t0) ++j;
  double t = t0;
  for (;;) {
    const double next = std::min({a.t_s[i + 1], b.t_s[j + 1], t1});
    const Seg sa = seg_at(a, i, t), sb = seg_at(b, j, t);
    if (min_dist2(sb.p - sa.p, sb.v - sa.v, std::max(0.0, next - t)) < r2) return true;
    if (next >= t1) return false;
    if (a.t_s[i + 1] <= next && i + 2 < a.t_s.size()) ++i;
    if (b.t_s[j + 1] <= next && j + 2 < b.t_s.size()) ++j;
    t = next;
  }
}

std::vector<int> assign_echelons(EchelonPolicy policy, std::span<const EchelonInput> flights,
                                 int n_echelons, const EchelonOptions& opt) {
  const int n = std::max(1, n_echelons);
  const std::size_t m = flights.size();
  std::vector<int> out(m, 0);
  switch (policy) {
    case EchelonPolicy::kSingle:
      std::fill(out.begin(), out.end(), std::clamp(opt.single_layer, 0, n - 1));
      break;
    case EchelonPolicy::kHeading:
      for (std::size_t f = 0; f < m; ++f) {
        const int s = static_cast<int>(std::floor(track_angle_rad(flights[f]) / (kTwoPi / n)));
        out[f] = std::clamp(s, 0, n - 1);
      }
      break;
    case EchelonPolicy::kLength: {
      std::vector<double> len(m);
      for (std::size_t f = 0; f < m; ++f) len[f] = trip_length_m(flights[f]);
      const auto order = order_by(len);
      for (std::size_t r = 0; r < m; ++r)
        out[order[r]] = static_cast<int>(r * static_cast<std::size_t>(n) / m);
      break;
    }
    case EchelonPolicy::kConflictAware: {
      std::vector<Trajectory4d> traj(m);
      for (std::size_t f = 0; f < m; ++f) traj[f] = make_trajectory(flights[f]);
      std::vector<double> dep(m);
      for (std::size_t f = 0; f < m; ++f) dep[f] = traj[f].start_s();
      const auto order = order_by(dep);
      // Per layer, the assigned flights still airborne at the current departure time (later
      // flights depart no earlier, so a flight that has landed can be dropped for good).
      std::vector<std::vector<std::size_t>> airborne(static_cast<std::size_t>(n));
      for (std::size_t f : order) {
        const double dep = traj[f].start_s();
        int best = 0;
        std::size_t best_count = SIZE_MAX;
        for (int l = 0; l < n; ++l) {
          auto& list = airborne[static_cast<std::size_t>(l)];
          list.erase(std::remove_if(list.begin(), list.end(),
                                    [&](std::size_t g) { return traj[g].end_s() < dep; }),
                     list.end());
          std::size_t count = 0;
          for (std::size_t g : list) count += predicted_conflict(traj[f], traj[g], opt.rpz_m);
          if (count < best_count) {  // strict: ties stay with the lower layer
            best_count = count;
            best = l;
          }
        }
        out[f] = best;
        airborne[static_cast<std::size_t>(best)].push_back(f);
      }
      break;
    }
  }
  return out;
}

}  // namespace skylane::traffic
