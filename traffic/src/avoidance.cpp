#include "skylane/traffic/avoidance.hpp"

#include <algorithm>
#include <cmath>

#include "skylane/traffic/conflict_detector.hpp"

namespace skylane::traffic {
namespace {

constexpr double kPi = 3.141592653589793;

double wrap_pi(double a) {
  double w = std::remainder(a, 2 * kPi);  // [-pi, pi]
  return w == -kPi ? kPi : w;
}

Eigen::Vector2d rotate(const Eigen::Vector2d& v, double a) {
  const double c = std::cos(a), s = std::sin(a);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

double half_height(const UavKinematics& uav, const CircularObstacle& obs, double margin_m) {
  return obs.half_height_m + uav.radius_m + margin_m;
}

}  // namespace

double avoidance_radius(const UavKinematics& uav, const CircularObstacle& obs, double margin_m) {
  return obs.radius_m + uav.radius_m + margin_m;
}

ApproachPrediction predict_approach(const UavKinematics& uav, const CircularObstacle& obs,
                                    const AvoidanceParams& p) {
  const Eigen::Vector3d d = obs.center_m - uav.pos_m;
  const Eigen::Vector3d dv = obs.vel_mps - uav.vel_mps;
  ApproachPrediction out;
  const double a = dv.x() * dv.x() + dv.y() * dv.y();
  const double b = d.x() * dv.x() + d.y() * dv.y();
  out.tcpa_s = a > 0 ? std::clamp(-b / a, 0.0, p.lookahead_s) : 0.0;
  out.dcpa_m = std::hypot(d.x() + dv.x() * out.tcpa_s, d.y() + dv.y() * out.tcpa_s);
  const auto iv = intrusion_interval(d, dv, avoidance_radius(uav, obs, p.margin_m),
                                     half_height(uav, obs, p.margin_m));
  if (!iv) return out;
  out.t_in_s = iv->t_in_s;
  const bool closing = b < 0;
  out.needed = iv->t_in_s < p.lookahead_s && iv->t_out_s > 0 && (iv->t_in_s > 0 || closing);
  return out;
}

double direction_angle(const UavKinematics& uav, const Eigen::Vector3d& obstacle_center_m,
                       const Eigen::Vector3d& next_wp_m) {
  const double bearing =
      std::atan2(obstacle_center_m.y() - uav.pos_m.y(), obstacle_center_m.x() - uav.pos_m.x());
  const bool moving = std::hypot(uav.vel_mps.x(), uav.vel_mps.y()) > 1e-6;
  const double track =
      moving ? std::atan2(uav.vel_mps.y(), uav.vel_mps.x())
             : std::atan2(next_wp_m.y() - uav.pos_m.y(), next_wp_m.x() - uav.pos_m.x());
  return wrap_pi(bearing - track);
}

TurnDirection preferred_direction(double d_rad, double tie_tolerance_rad) {
  if (d_rad < -tie_tolerance_rad) return TurnDirection::kClockwise;
  return TurnDirection::kAnticlockwise;  // D > tolerance, and the head-on tie: keep right
}

Eigen::Vector3d circle_velocity(const Eigen::Vector3d& pos_m, const CircularObstacle& obs,
                                double r_a_m, double speed_mps, TurnDirection dir,
                                double max_speed_mps) {
  const double s = dir == TurnDirection::kClockwise ? -1.0 : 1.0;
  Eigen::Vector2d r(pos_m.x() - obs.center_m.x(), pos_m.y() - obs.center_m.y());
  const double d = r.norm();
  const Eigen::Vector2d rh = d > 1e-9 ? Eigen::Vector2d(r / d) : Eigen::Vector2d(1, 0);
  Eigen::Vector2d heading;
  if (d >= r_a_m) {
    // Towards the tangent point on the chosen side: -r rotated away from the centre by
    // asin(R / d) (clockwise for an anticlockwise pass).
    heading = rotate(-rh, -s * std::asin(std::min(1.0, r_a_m / d)));
  } else {
    // Inside: the Lyapunov guidance vector field (unit length), outward and along the tangent.
    const Eigen::Vector2d th(-s * rh.y(), s * rh.x());
    const double d2 = d * d, r2 = r_a_m * r_a_m;
    heading = (-(d2 - r2) * rh + 2 * d * r_a_m * th) / (d2 + r2);
  }
  Eigen::Vector2d v = obs.vel_mps.head<2>() + speed_mps * heading;
  const double n = v.norm();
  if (n > max_speed_mps && n > 0) v *= max_speed_mps / n;
  return {v.x(), v.y(), 0.0};
}

double omega_angle(const Eigen::Vector3d& pos_m, const Eigen::Vector3d& obstacle_center_m,
                   const Eigen::Vector3d& next_wp_m) {
  const Eigen::Vector2d to_obs = (obstacle_center_m - pos_m).head<2>();
  const Eigen::Vector2d to_wp = (next_wp_m - pos_m).head<2>();
  const double cross = to_obs.x() * to_wp.y() - to_obs.y() * to_wp.x();
  return std::atan2(std::abs(cross), to_obs.dot(to_wp));
}

ApproachPrediction predict_leg_approach(const UavKinematics& uav, const CircularObstacle& obs,
                                        const Eigen::Vector3d& next_wp_m, double cruise_speed_mps,
                                        const AvoidanceParams& p) {
  const Eigen::Vector3d to_wp = next_wp_m - uav.pos_m;
  const double n = to_wp.norm();
  const Eigen::Vector3d v_leg =
      n > 0 ? Eigen::Vector3d(to_wp * (cruise_speed_mps / n)) : Eigen::Vector3d::Zero();
  return predict_turn_approach(uav, obs, v_leg, p);
}

ApproachPrediction predict_turn_approach(const UavKinematics& uav, const CircularObstacle& obs,
                                         const Eigen::Vector3d& v_leg, const AvoidanceParams& p) {
  const Eigen::Vector3d dv = v_leg - uav.vel_mps;
  const double turn_s =
      p.turn_accel_mps2 > 0 ? std::min(dv.norm() / p.turn_accel_mps2, p.lookahead_s) : 0.0;
  const Eigen::Vector3d acc = turn_s > 0 ? Eigen::Vector3d(dv / turn_s) : Eigen::Vector3d::Zero();
  const double r_a = avoidance_radius(uav, obs, p.margin_m);
  const double h = half_height(uav, obs, p.margin_m);
  // The turn, sampled: relative position obstacle - UAV at t.
  auto rel = [&](double t) -> Eigen::Vector3d {
    return obs.center_m + obs.vel_mps * t - (uav.pos_m + uav.vel_mps * t + 0.5 * acc * t * t);
  };
  const int steps = static_cast<int>(std::ceil(turn_s / 0.1));
  double prev_h = rel(0).head<2>().norm();
  for (int k = 1; k <= steps; ++k) {
    const double t = turn_s * k / steps;
    const Eigen::Vector3d d = rel(t);
    const double dh = d.head<2>().norm();
    if (dh < r_a && std::abs(d.z()) < h && dh < prev_h) {
      ApproachPrediction out;
      out.needed = true;
      out.t_in_s = t - turn_s / steps;
      out.tcpa_s = t;
      out.dcpa_m = dh;
      return out;
    }
    prev_h = dh;
  }
  // The straight part: the leg's velocity from the end of the turn.
  UavKinematics leg = uav;
  leg.pos_m = uav.pos_m + uav.vel_mps * turn_s + 0.5 * acc * turn_s * turn_s;
  leg.vel_mps = v_leg;
  CircularObstacle o = obs;
  o.center_m = obs.center_m + obs.vel_mps * turn_s;
  AvoidanceParams rest = p;
  rest.lookahead_s = p.lookahead_s - turn_s;
  ApproachPrediction out = predict_approach(leg, o, rest);
  out.t_in_s += turn_s;
  out.tcpa_s += turn_s;
  return out;
}

bool should_resume(const UavKinematics& uav, const CircularObstacle& obs,
                   const Eigen::Vector3d& next_wp_m, double cruise_speed_mps,
                   const AvoidanceParams& p) {
  if (!(omega_angle(uav.pos_m, obs.center_m, next_wp_m) > kPi / 2)) return false;
  return !predict_leg_approach(uav, obs, next_wp_m, cruise_speed_mps, p).needed;
}

namespace {

// Algorithm 2's decision with the first direction to try given.
AvoidanceDecision decide_from(const UavKinematics& uav, const CircularObstacle& obs,
                              const AvoidanceParams& p, const ArcBlocked& blocked,
                              AvoidanceDecision out, TurnDirection first) {
  const auto arc = [&](TurnDirection d) {
    return AvoidanceArc{
        {obs.center_m.x(), obs.center_m.y(), uav.pos_m.z()},
        avoidance_radius(uav, obs, p.margin_m),
        std::atan2(uav.pos_m.y() - obs.center_m.y(), uav.pos_m.x() - obs.center_m.x()),
        static_cast<double>(d) * p.arc_sweep_rad};
  };
  out.action = AvoidanceAction::kCircle;
  out.direction = first;
  if (!blocked || !blocked(arc(first))) return out;
  out.preferred_blocked = true;
  out.direction = opposite(first);
  if (!blocked(arc(out.direction))) return out;
  out.action = AvoidanceAction::kHold;
  return out;
}

AvoidanceDecision assess(const UavKinematics& uav, const CircularObstacle& obs,
                         const Eigen::Vector3d& next_wp_m, const AvoidanceParams& p) {
  AvoidanceDecision out;
  out.approach = predict_approach(uav, obs, p);
  out.d_rad = direction_angle(uav, obs.center_m, next_wp_m);
  return out;
}

}  // namespace

AvoidanceDecision decide_avoidance(const UavKinematics& uav, const CircularObstacle& obs,
                                   const Eigen::Vector3d& next_wp_m, const AvoidanceParams& p,
                                   const ArcBlocked& blocked) {
  AvoidanceDecision out = assess(uav, obs, next_wp_m, p);
  if (!out.approach.needed) return out;
  return decide_from(uav, obs, p, blocked, out,
                     preferred_direction(out.d_rad, p.tie_tolerance_rad));
}

AvoidanceDecision decide_avoidance(const UavKinematics& uav, const CircularObstacle& obs,
                                   const Eigen::Vector3d& next_wp_m, const AvoidanceParams& p,
                                   const ArcBlocked& blocked, TurnDirection forced) {
  AvoidanceDecision out = assess(uav, obs, next_wp_m, p);
  if (!out.approach.needed) return out;
  return decide_from(uav, obs, p, blocked, out, forced);
}

PairDirections pair_directions(const UavKinematics& a, const Eigen::Vector3d& next_wp_a_m,
                               double cruise_a_mps, const UavKinematics& b,
                               const Eigen::Vector3d& next_wp_b_m, double cruise_b_mps,
                               double obstacle_radius_m, double half_height_m,
                               const AvoidanceParams& p) {
  const CircularObstacle obs_b{b.pos_m, b.vel_mps, obstacle_radius_m, half_height_m};
  const CircularObstacle obs_a{a.pos_m, a.vel_mps, obstacle_radius_m, half_height_m};
  PairDirections out{
      preferred_direction(direction_angle(a, b.pos_m, next_wp_a_m), p.tie_tolerance_rad),
      preferred_direction(direction_angle(b, a.pos_m, next_wp_b_m), p.tie_tolerance_rad)};
  // Lateral (perpendicular to a->b) velocity changes of the two manoeuvres: they separate the
  // pair when they have opposite signs, and cancel when they share one.
  const Eigen::Vector2d r = (b.pos_m - a.pos_m).head<2>();
  const Eigen::Vector2d n(-r.y(), r.x());
  const Eigen::Vector3d dva =
      circle_velocity(a.pos_m, obs_b, avoidance_radius(a, obs_b, p.margin_m), cruise_a_mps, out.a,
                      p.max_speed_mps) -
      a.vel_mps;
  const Eigen::Vector3d dvb =
      circle_velocity(b.pos_m, obs_a, avoidance_radius(b, obs_a, p.margin_m), cruise_b_mps, out.b,
                      p.max_speed_mps) -
      b.vel_mps;
  const double ca = dva.head<2>().dot(n), cb = dvb.head<2>().dot(n);
  if (ca * cb > 0) {
    if (b.id >= a.id) {
      out.b = opposite(out.b);
    } else {
      out.a = opposite(out.a);
    }
  }
  return out;
}

Eigen::Vector3d obstacle_position(const MovingObstacleSpec& m, double t_s) {
  Eigen::Vector3d p = m.start_m + m.velocity_mps * t_s;
  if (m.circle_radius_m > 0) {
    const double th = m.angular_rate_rps * t_s;
    p += Eigen::Vector3d(m.circle_radius_m * std::cos(th), m.circle_radius_m * std::sin(th), 0);
  }
  return p;
}

Eigen::Vector3d obstacle_velocity(const MovingObstacleSpec& m, double t_s) {
  Eigen::Vector3d v = m.velocity_mps;
  if (m.circle_radius_m > 0) {
    const double th = m.angular_rate_rps * t_s, w = m.angular_rate_rps * m.circle_radius_m;
    v += Eigen::Vector3d(-w * std::sin(th), w * std::cos(th), 0);
  }
  return v;
}

CircularObstacle obstacle_at(const MovingObstacleSpec& m, double t_s) {
  return {obstacle_position(m, t_s), obstacle_velocity(m, t_s), m.radius_m, m.radius_m};
}

}  // namespace skylane::traffic
