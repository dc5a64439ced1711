#pragma once
// Private to skylane_sim: the frame seam between the simulation side (ENU metres, radians) and
// the messages (messages.hpp: geodetic degrees). The enums are the messages' own (msg::Phase,
// msg::EventKind, msg::CommandKind: one definition each); only dds_wire.cpp converts positions,
// velocities and zones between the scenario's local frame and WGS84, and owns the bridge.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/planner/result.hpp"
#include "skylane/sim/messages.hpp"

namespace skylane::sim::wire {

struct State {
  std::uint32_t id = 0;
  Eigen::Vector3d pos_m{0, 0, 0};    // ENU
  Eigen::Vector3d vel_mps{0, 0, 0};  // ENU
  double roll_rate_rps = 0;
  std::uint8_t echelon = msg::kNoEchelon;
  msg::Phase phase = msg::Phase::kWaiting;
  std::uint32_t waypoint_index = 0;
  std::uint32_t waypoint_count = 0;
};

struct Event {
  std::uint64_t event_id = 0;
  msg::EventKind kind = msg::EventKind::kConflict;
  std::uint32_t uav_a = 0;
  std::uint32_t uav_b = msg::kNoUav;
  std::string other_id;
  double start_s = 0;
  double end_s = -1;
  bool ongoing = true;
  double min_distance_m = 0, min_horizontal_m = 0, min_vertical_m = 0;
  Eigen::Vector3d where_m{0, 0, 0};
};

// A well-formed command (command_problem() passed), converted to the local frame.
struct Request {
  std::uint64_t request_id = 0;
  std::string client;
  msg::CommandKind kind = msg::CommandKind::kPause;
  std::uint32_t uav_id = 0;
  Eigen::Vector2d origin_m{0, 0}, destination_m{0, 0};  // kSpawn, ENU on the ground
  double departure_s = -1;
  int echelon = -1;
  double speed_mps = 0;
  bool external = false;
  planner::NoFlyZone zone;   // kZoneAdd (ENU)
  double zone_buffer_m = 0;  // kZoneAdd: the buffer the sender asked for
  std::string zone_id;       // kZoneRemove
  std::uint32_t step_ticks = 0;
  double rate = 0;
};

struct Telemetry {
  std::uint32_t uav_id = 0;
  double time_s = 0;
  Eigen::Vector3d pos_m{0, 0, 0};    // ENU
  Eigen::Vector3d vel_mps{0, 0, 0};  // ENU, from azimuth, ground and vertical speed
};

struct LinkOptions {
  int domain = 0;
  std::string interface;
  std::string partition;
  bool server_endpoints = true;  // false: publishing only (skylane run)
};

// Owns the bridge and the frame; reuses its message buffers across ticks.
class Link {
 public:
  static Result<std::unique_ptr<Link>> open(const LinkOptions& options,
                                            const planner::GeoOrigin& origin);
  ~Link();

  bool publish_states(std::uint64_t tick, double t_s, std::span<const State> states);
  bool publish_route(std::uint32_t id, std::uint32_t revision, std::uint64_t tick, double t_s,
                     const std::string& planner, double length_m, std::uint8_t echelon,
                     std::span<const Eigen::Vector3d> waypoints_m);
  bool remove_route(std::uint32_t id);
  bool publish_event(std::uint64_t tick, const Event& event);
  bool publish_zone(const planner::NoFlyZone& zone, double buffer_m);
  bool remove_zone(const std::string& zone_id);
  bool publish_status(const msg::StatusMsg& status);

  // Commands received since the last call. Malformed ones (command_problem) are answered here
  // with a rejection and counted in *rejected; the rest are returned, oldest first.
  void poll_requests(std::vector<Request>& out, std::uint32_t* rejected, std::uint64_t tick);
  bool reply(const Request& request, bool accepted, const std::string& reason, std::uint32_t uav_id,
             std::uint64_t tick);
  void poll_telemetry(std::vector<Telemetry>& out);

  std::uint64_t error_count() const;
  const std::string& last_error() const;

  struct Impl;

 private:
  explicit Link(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace skylane::sim::wire
