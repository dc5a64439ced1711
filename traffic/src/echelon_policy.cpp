#include "skylane/traffic/echelon_policy.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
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

namespace {

// min |d + va t - vb u|^2 over 0 <= t <= ta, 0 <= u <= tb, lo <= t - u <= hi: a convex quadratic
// over a convex polygon (empty when the band misses the box). Its minimum is the unconstrained
// one (the two lines cross: 0) when that lies inside, else on one of the six boundary lines, each
// a quadratic in one parameter over the interval the other five constraints leave.
double min_dist2_window(const Eigen::Vector2d& d, const Eigen::Vector2d& va,
                        const Eigen::Vector2d& vb, double ta, double tb, double lo, double hi) {
  constexpr double kEps = 1e-9;
  auto inside = [&](double t, double u) {
    return t >= -kEps && t <= ta + kEps && u >= -kEps && u <= tb + kEps && t - u >= lo - kEps &&
           t - u <= hi + kEps;
  };
  double best = std::numeric_limits<double>::infinity();
  const double det = -va.x() * vb.y() + va.y() * vb.x();  // of [va, -vb]
  if (std::abs(det) > 1e-12) {
    // va t - vb u = -d by Cramer's rule.
    const double t = (-d.x() * -vb.y() - -vb.x() * -d.y()) / det;
    const double u = (va.x() * -d.y() - va.y() * -d.x()) / det;
    if (inside(t, u)) return 0.0;
  }
  // The constraints as g . (t, u) <= h.
  const double g[6][3] = {{-1, 0, 0}, {1, 0, ta},   {0, -1, 0},
                          {0, 1, tb}, {-1, 1, -lo}, {1, -1, hi}};
  // The boundary lines (t, u) = p + l q.
  const double line[6][4] = {{0, 0, 0, 1},  {ta, 0, 0, 1}, {0, 0, 1, 0},
                             {0, tb, 1, 0}, {lo, 0, 1, 1}, {hi, 0, 1, 1}};
  for (const auto& L : line) {
    double l0 = -std::numeric_limits<double>::infinity(), l1 = -l0;
    bool empty = false;
    for (const auto& c : g) {
      const double gp = c[0] * L[0] + c[1] * L[1], gq = c[0] * L[2] + c[1] * L[3];
      const double room = c[2] - gp;
      if (std::abs(gq) < 1e-15) {
        empty = empty || room < -kEps;  // parallel to it and outside
        continue;
      }
      if (gq > 0)
        l1 = std::min(l1, (room + kEps) / gq);
      else
        l0 = std::max(l0, (room + kEps) / gq);
    }
    if (empty || !(l0 <= l1)) continue;
    const Eigen::Vector2d e0 = d + va * L[0] - vb * L[1], e1 = va * L[2] - vb * L[3];
    const double a = e1.squaredNorm();
    const double l = a > 0 ? std::clamp(-e0.dot(e1) / a, l0, l1) : l0;
    best = std::min(best, (e0 + e1 * l).squaredNorm());
  }
  return best;
}

}  // namespace

bool predicted_conflict(const Trajectory4d& a, const Trajectory4d& b, double rpz_m,
                        double window_s) {
  if (!(window_s > 0)) return predicted_conflict(a, b, rpz_m);
  if (a.start_s() > b.end_s() + window_s || b.start_s() > a.end_s() + window_s) return false;
  if ((a.lo_m.array() - rpz_m > b.hi_m.array()).any() ||
      (b.lo_m.array() - rpz_m > a.hi_m.array()).any())
    return false;
  const double r2 = rpz_m * rpz_m;
  for (std::size_t i = 0; i + 1 < a.t_s.size(); ++i) {
    const double ta0 = a.t_s[i], ta1 = a.t_s[i + 1];
    const Eigen::Vector2d& pa0 = a.pos_m[i];
    const Eigen::Vector2d& pa1 = a.pos_m[i + 1];
    const Eigen::Vector2d alo = pa0.cwiseMin(pa1), ahi = pa0.cwiseMax(pa1);
    const Eigen::Vector2d va =
        ta1 > ta0 ? Eigen::Vector2d((pa1 - pa0) / (ta1 - ta0)) : Eigen::Vector2d::Zero();
    for (std::size_t j = 0; j + 1 < b.t_s.size(); ++j) {
      const double tb0 = b.t_s[j], tb1 = b.t_s[j + 1];
      if (tb0 > ta1 + window_s) break;  // later pieces start later still
      if (tb1 < ta0 - window_s) continue;
      const Eigen::Vector2d& pb0 = b.pos_m[j];
      const Eigen::Vector2d& pb1 = b.pos_m[j + 1];
      if ((alo.array() - rpz_m > pb0.cwiseMax(pb1).array()).any() ||
          (pb0.cwiseMin(pb1).array() - rpz_m > ahi.array()).any())
        continue;
      const Eigen::Vector2d vb =
          tb1 > tb0 ? Eigen::Vector2d((pb1 - pb0) / (tb1 - tb0)) : Eigen::Vector2d::Zero();
      // Local times t = time - ta0, u = time - tb0: |time_a - time_b| <= w becomes
      // -w - ta0 + tb0 <= t - u <= w - ta0 + tb0.
      if (min_dist2_window(pa0 - pb0, va, vb, ta1 - ta0, tb1 - tb0, -window_s - ta0 + tb0,
                           window_s - ta0 + tb0) < r2)
        return true;
    }
  }
  return false;
}

Trajectory4d make_column(const Eigen::Vector2d& at_m, double t0_s, double t1_s) {
  Trajectory4d out;
  out.t_s = {t0_s, std::max(t0_s, t1_s)};
  out.pos_m = {at_m, at_m};
  out.lo_m = out.hi_m = at_m;
  return out;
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
      std::vector<Trajectory4d> base(m);
      for (std::size_t f = 0; f < m; ++f) base[f] = make_trajectory(flights[f]);
      std::vector<double> dep(m);
      for (std::size_t f = 0; f < m; ++f) dep[f] = base[f].start_s();
      const auto order = order_by(dep);
      const bool layered = opt.layers.size() == static_cast<std::size_t>(n);
      const double w = std::max(0.0, opt.window_s);
      auto mid = [&](int l) {
        const auto& e = opt.layers[static_cast<std::size_t>(l)];
        return 0.5 * (e.floor_m + e.ceiling_m);
      };
      const double climb = std::max(opt.climb_mps, 1e-3), descent = std::max(opt.descent_mps, 1e-3);
      // What a flight in layer L puts in the air, as (layer, trajectory) pieces: its cruise in L
      // (after the climb) and, when layered, its climb and descent columns in every layer below.
      using Piece = std::pair<int, Trajectory4d>;
      auto plan = [&](std::size_t f, int L, std::vector<Piece>& pieces) {
        pieces.clear();
        pieces.emplace_back(L, base[f]);
        if (!layered) return;
        Trajectory4d& cruise = pieces.back().second;
        const double top = mid(L);
        for (double& t : cruise.t_s) t += top / climb;
        const double land_s = cruise.end_s();
        const Eigen::Vector2d o = flights[f].origin_m.head<2>();
        const Eigen::Vector2d d = flights[f].destination_m.head<2>();
        for (int l = 0; l < L; ++l) {
          // The heights within hpz of layer l's middle, on the way up and on the way down.
          const double z0 = std::max(0.0, mid(l) - opt.hpz_m);
          const double z1 = std::min(top, mid(l) + opt.hpz_m);
          pieces.emplace_back(l, make_column(o, dep[f] + z0 / climb, dep[f] + z1 / climb));
          pieces.emplace_back(
              l, make_column(d, land_s + (top - z1) / descent, land_s + (top - z0) / descent));
        }
      };
      // Per layer, what is assigned there (cruises, and the columns of flights above) and may
      // still meet a later departure: entries that ended more than w before the current
      // departure can be dropped for good (later flights depart no earlier).
      std::vector<Trajectory4d> pool;
      std::vector<std::vector<std::size_t>> occupants(static_cast<std::size_t>(n));
      std::vector<Piece> pieces;
      for (std::size_t f : order) {
        for (auto& list : occupants)
          list.erase(std::remove_if(list.begin(), list.end(),
                                    [&](std::size_t k) { return pool[k].end_s() < dep[f] - w; }),
                     list.end());
        // The cost of a layer: (same-instant conflicts, conflicts within the window), compared
        // in that order; the window's count only parts layers the instant count ties.
        int best = 0;
        std::pair<std::size_t, std::size_t> best_cost{SIZE_MAX, SIZE_MAX};
        for (int L = 0; L < n; ++L) {
          plan(f, L, pieces);
          std::pair<std::size_t, std::size_t> cost{0, 0};
          for (const auto& [l, tr] : pieces)
            for (std::size_t g : occupants[static_cast<std::size_t>(l)]) {
              if (w > 0 && !predicted_conflict(tr, pool[g], opt.rpz_m, w)) continue;
              const bool now = predicted_conflict(tr, pool[g], opt.rpz_m);
              cost.first += now;
              cost.second += w > 0 || now;
            }
          if (cost < best_cost) {  // strict: ties stay with the lower layer
            best_cost = cost;
            best = L;
          }
        }
        out[f] = best;
        plan(f, best, pieces);
        for (auto& [l, tr] : pieces) {
          occupants[static_cast<std::size_t>(l)].push_back(pool.size());
          pool.push_back(std::move(tr));
        }
      }
      break;
    }
  }
  return out;
}

}  // namespace skylane::traffic
