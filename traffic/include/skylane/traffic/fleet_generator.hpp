#pragma once
// Seeded random fleets: N flight intents with origin and destination on free ground, trip
// length >= the minimum, departure times in the window (uniform or Poisson), cruise speed in the
// range. Rejection sampling with a bounded number of attempts; what cannot be drawn is reported,
// never dropped silently. Bit-identical for a seed on every build (RandomStream, no std
// distributions).
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/planner/result.hpp"
#include "skylane/traffic/traffic_spec.hpp"

namespace skylane::traffic {

struct FlightIntent {
  std::uint32_t index = 0;  // 0..count-1 in departure order (failures use the same numbering)
  Eigen::Vector2d origin_m{0, 0};       // ENU, on free ground
  Eigen::Vector2d destination_m{0, 0};  // ENU, on free ground, >= min_trip_m from the origin
  double departure_s = 0;
  double cruise_speed_mps = 0;
  // A moving destination: index into the scenario's `targets` (the destination above is then
  // replaced by the target's predicted position); < 0: the destination is fixed.
  std::int32_t target = -1;
};

enum class DrawFailure : std::uint8_t {
  kNoOrigin,       // no free origin found in the spawn region within the attempts
  kNoDestination,  // no free destination at >= min_trip_m found within the attempts
};

struct FleetFailure {
  std::uint32_t index = 0;
  DrawFailure reason = DrawFailure::kNoOrigin;
  std::string message;  // e.g. "flight 12: no free destination >= 500 m away in 1000 attempts"
};

struct FleetDraw {
  std::vector<FlightIntent> flights;  // the flights drawn, ascending index
  std::vector<FleetFailure> failures;
  std::uint64_t attempts = 0;  // point draws in total (origins and destinations)
};

// true when a UAV may take off or land at this ENU point (not in a building, zone or buffer;
// climb and descent columns free). Called many times: keep it cheap (a grid lookup).
using GroundFree = std::function<bool(const Eigen::Vector2d&)>;

struct FleetDrawOptions {
  int max_attempts = 1000;  // per point (origin, then destination) of each flight
};

// Draws spec.count flights. Empty regions mean the whole area. Departure times: kUniform draws
// each independently in [start, end] then sorts them; kPoisson builds exponential inter-departure
// gaps and scales their running sum to the window, i.e. a Poisson process conditioned on
// spec.count departures in the window (its gaps are exponential, its arrival times the same law
// as sorted uniforms). Each flight's points come from its own stream (seed, index), so a
// rejection in one flight does not shift the others. Bad spec: an Error naming the field.
Result<FleetDraw> generate_fleet(const FleetSpec& spec, const planner::Area& area,
                                 const GroundFree& ground_free, const FleetDrawOptions& opt = {});

}  // namespace skylane::traffic
