#include "skylane/traffic/moving_target.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace skylane::traffic {

Eigen::Vector2d MovingTargetSpec::position(double t_s) const {
  const double t = std::min(std::max(t_s, 0.0), stop_s);
  if (circular()) {
    const double a = phase_rad + angular_rate_rps * t;
    return start_m + circle_radius_m * Eigen::Vector2d(std::cos(a), std::sin(a));
  }
  return start_m + velocity_mps * t;
}

Eigen::Vector2d MovingTargetSpec::velocity(double t_s) const {
  if (t_s >= stop_s) return Eigen::Vector2d::Zero();
  if (circular()) {
    const double a = phase_rad + angular_rate_rps * std::max(t_s, 0.0);
    return circle_radius_m * angular_rate_rps * Eigen::Vector2d(-std::sin(a), std::cos(a));
  }
  return velocity_mps;
}

double intercept_time(const MovingTargetSpec& target, const Eigen::Vector2d& from_m, double t_s,
                      double speed_mps, double delay_s, double horizon_s) {
  // gap(T) > 0 while the UAV, flying T seconds, has not yet covered the distance to where the
  // target is then; the first sign change is the interception.
  auto gap = [&](double T) {
    return (target.position(t_s + delay_s + T) - from_m).norm() - speed_mps * T;
  };
  if (!(speed_mps > 0) || gap(0) <= 0) return 0;
  const double step = 1.0;  // s; a target cannot cross the UAV's reach twice within a second
  double lo = 0;
  for (double hi = step; lo < horizon_s; lo = hi, hi += step) {
    hi = std::min(hi, horizon_s);
    if (gap(hi) <= 0) {
      for (int i = 0; i < 60 && hi - lo > 1e-6; ++i) {
        const double mid = 0.5 * (lo + hi);
        (gap(mid) <= 0 ? hi : lo) = mid;
      }
      return hi;
    }
  }
  return horizon_s;
}

namespace {

constexpr double kCloseGain = 0.6;  // 1/s; well below the velocity loop's 2/s: no overshoot

// Horizontal guidance onto a point moving with the target: the target's velocity at t_s + lag_s
// plus a closing velocity towards `goal_m` (kCloseGain times the distance, braking at half the
// max acceleration to zero relative speed on it), within max_speed.
Eigen::Vector2d track_point(const Eigen::Vector3d& pos_m, const Eigen::Vector2d& goal_m,
                            const MovingTargetSpec& target, double t_s, const ApproachParams& p) {
  const Eigen::Vector2d rel = goal_m - pos_m.head<2>();
  const double e = rel.norm();
  const double brake = 0.5 * p.max_accel_mps2;
  Eigen::Vector2d v = target.velocity(t_s + p.lag_s);
  if (e > 1e-9) v += rel / e * std::min(kCloseGain * e, std::sqrt(2 * brake * e));
  const double vh = v.norm();
  if (vh > p.max_speed_mps) v *= p.max_speed_mps / vh;
  return v;
}

double to_height(double z_m, double hold_alt_m, const ApproachParams& p) {
  return std::clamp(kCloseGain * (hold_alt_m - z_m), -p.max_descent_mps, p.max_descent_mps);
}

}  // namespace

Eigen::Vector3d approach_velocity(const Eigen::Vector3d& pos_m, const MovingTargetSpec& target,
                                  double t_s, double hold_alt_m, double ground_alt_m,
                                  const ApproachParams& p) {
  const Eigen::Vector2d v = track_point(pos_m, target.position(t_s), target, t_s, p);
  const double e = (target.position(t_s) - pos_m.head<2>()).norm();
  double vz;
  if (e > 4 * p.acceptance_radius_m) {
    vz = to_height(pos_m.z(), hold_alt_m, p);
  } else if (e > 2 * p.acceptance_radius_m) {
    vz = 0;  // slipped off the target mid-descent: hover at this height until back over it
  } else {
    const double h = std::max(0.0, pos_m.z() - ground_alt_m);
    const double brake = 0.5 * p.max_accel_mps2;
    vz = -std::min(p.max_descent_mps, std::sqrt(2 * brake * h));
  }
  return {v.x(), v.y(), vz};
}

Eigen::Vector3d standoff_velocity(const Eigen::Vector3d& pos_m, const MovingTargetSpec& target,
                                  double t_s, double hold_alt_m, double standoff_m,
                                  const ApproachParams& p) {
  const Eigen::Vector2d tp = target.position(t_s);
  const Eigen::Vector2d rel = pos_m.head<2>() - tp;
  const double d = rel.norm();
  const Eigen::Vector2d side = d > 1e-9 ? Eigen::Vector2d(rel / d) : Eigen::Vector2d(1, 0);
  const Eigen::Vector2d v = track_point(pos_m, tp + side * standoff_m, target, t_s, p);
  return {v.x(), v.y(), to_height(pos_m.z(), hold_alt_m, p)};
}

std::vector<RingSlot> ring_slots(std::span<const double> bearings_rad, double ring_m,
                                 double spacing_m) {
  constexpr double kPi = std::numbers::pi;
  constexpr double kStep = kPi / 180;
  auto gap = [](double a, double b) {  // angular distance, [0, pi]
    return std::abs(std::remainder(a - b, 2 * kPi));
  };
  std::vector<RingSlot> out;
  out.reserve(bearings_rad.size());
  for (const double own : bearings_rad) {
    bool placed = false;
    for (int ring = 1; !placed; ++ring) {
      const double r = ring * ring_m;
      // The angle a chord of spacing_m spans on this ring (a little slack for rounding).
      const double need = 2 * std::asin(std::min(1.0, spacing_m / (2 * r))) - 1e-9;
      for (int k = 0; k <= 180 && !placed; ++k)
        for (const int sign : {1, -1}) {
          if (k == 0 && sign < 0) continue;
          const double a = std::remainder(own + sign * k * kStep, 2 * kPi);
          const bool free = std::all_of(out.begin(), out.end(), [&](const RingSlot& o) {
            return std::abs(o.radius_m - r) > 1e-9 || gap(o.bearing_rad, a) >= need;
          });
          if (!free) continue;
          out.push_back({r, a});
          placed = true;
          break;
        }
    }
  }
  return out;
}

Eigen::Vector3d ring_velocity(const Eigen::Vector3d& pos_m, const MovingTargetSpec& target,
                              double t_s, double hold_alt_m, const RingSlot& slot,
                              const ApproachParams& p) {
  const Eigen::Vector2d tp = target.position(t_s);
  const Eigen::Vector2d rel = pos_m.head<2>() - tp;
  const double own = rel.norm() > 1e-9 ? std::atan2(rel.y(), rel.x()) : 0.0;
  const double turn = std::clamp(std::remainder(slot.bearing_rad - own, 2 * std::numbers::pi),
                                 -kRingStepRad, kRingStepRad);
  const Eigen::Vector2d goal =
      tp + slot.radius_m * Eigen::Vector2d(std::cos(own + turn), std::sin(own + turn));
  const Eigen::Vector2d v = track_point(pos_m, goal, target, t_s, p);
  return {v.x(), v.y(), to_height(pos_m.z(), hold_alt_m, p)};
}

}  // namespace skylane::traffic
