#include "skylane/sim/world.hpp"

#include <utility>

namespace skylane::sim {

namespace {
// The one list of per-slot arrays: add, remove and reserve all go through it, so a new field
// cannot be forgotten in one of them.
template <class W, class F>
void for_each_array(W& w, F&& f) {
  f(w.id);
  f(w.pos_m);
  f(w.vel_mps);
  f(w.seen_m);
  f(w.cmd_vel_mps);
  f(w.accel_cmd_mps2);
  f(w.disturbance_mps2);
  f(w.last_vel_mps);
  f(w.gps_error_m);
  f(w.thrust_N);
  f(w.track_mps);
  f(w.track_count);
  f(w.phase);
  f(w.waypoint);
  f(w.echelon);
  f(w.departure_s);
  f(w.cruise_speed_mps);
  f(w.flown_m);
  f(w.flags);
}
}  // namespace

std::string_view to_string(Phase p) {
  switch (p) {
    case Phase::kWaiting:
      return "waiting";
    case Phase::kTakeoff:
      return "takeoff";
    case Phase::kCruise:
      return "cruise";
    case Phase::kAvoiding:
      return "avoiding";
    case Phase::kLanding:
      return "landing";
    case Phase::kLanded:
      return "landed";
    case Phase::kAborted:
      return "aborted";
    case Phase::kCrashed:
      return "crashed";
  }
  return "unknown";
}

std::string_view to_string(AbortReason r) {
  switch (r) {
    case AbortReason::kNone:
      return "none";
    case AbortReason::kCommanded:
      return "commanded";
    case AbortReason::kNoRoute:
      return "no-route";
    case AbortReason::kTimeout:
      return "timeout";
    case AbortReason::kLeftArea:
      return "left-area";
    case AbortReason::kHoldLimit:
      return "hold-limit";
  }
  return "unknown";
}

std::uint32_t World::add(UavId uid) {
  if (uid >= slot_of_id.size()) slot_of_id.resize(std::size_t{uid} + 1, kNoSlot);
  const auto s = static_cast<std::uint32_t>(size());
  for_each_array(*this, [](auto& a) { a.emplace_back(); });
  id[s] = uid;
  pos_m[s].setZero();
  vel_mps[s].setZero();
  seen_m[s].setZero();
  cmd_vel_mps[s].setZero();
  accel_cmd_mps2[s].setZero();
  disturbance_mps2[s].setZero();
  last_vel_mps[s].setZero();
  gps_error_m[s].setZero();
  thrust_N[s].setZero();
  track_mps[s].fill(Eigen::Vector2d::Zero());
  track_count[s] = 0;
  phase[s] = Phase::kTakeoff;
  waypoint[s] = 0;
  echelon[s] = -1;
  departure_s[s] = cruise_speed_mps[s] = flown_m[s] = 0;
  flags[s] = 0;
  slot_of_id[uid] = s;
  return s;
}

UavId World::remove(std::uint32_t s) {
  const std::size_t last = size() - 1;
  const UavId gone = id[s];
  const UavId moved = id[last];
  if (s != last) {
    for_each_array(*this, [&](auto& a) { a[s] = std::move(a[last]); });
    slot_of_id[moved] = s;
  }
  for_each_array(*this, [](auto& a) { a.pop_back(); });
  slot_of_id[gone] = kNoSlot;
  return moved;
}

void World::reserve(std::size_t n) {
  for_each_array(*this, [&](auto& a) { a.reserve(n); });
}

}  // namespace skylane::sim
