#pragma once
// Private to skylane_sim: the seam between the simulation side (simulation.hpp / world.hpp) and
// the DDS side (messages.hpp / dds_bridge.hpp). Both headers define skylane::sim::Phase and
// skylane::sim::CommandKind (the engine's and the wire's), so no translation unit may include
// both; this header includes neither and speaks ENU metres, radians and plain codes. Only
// dds_wire.cpp converts these to the messages (geodetic degrees) and back.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/planner/result.hpp"

namespace skylane::sim::wire {

// Phase codes: the engine's Phase (0..7) as is, then the wire-only ones.
inline constexpr std::uint8_t kPhaseLost = 8;
inline constexpr std::uint8_t kPhaseExternal = 9;
inline constexpr std::uint8_t kNoEchelon = 255;

struct State {
  std::uint32_t id = 0;
  Eigen::Vector3d pos_m{0, 0, 0};    // ENU
  Eigen::Vector3d vel_mps{0, 0, 0};  // ENU
  double roll_rate_rps = 0;
  std::uint8_t echelon = kNoEchelon;
  std::uint8_t phase = 0;
  std::uint32_t waypoint_index = 0;
  std::uint32_t waypoint_count = 0;
};

// Event kinds, in the order of messages.hpp EventKind.
enum class EventCode : std::uint8_t { kConflict, kLoS, kCollision, kIntrusion, kLost };

struct Event {
  std::uint64_t event_id = 0;
  EventCode kind = EventCode::kConflict;
  std::uint32_t uav_a = 0;
  std::uint32_t uav_b = 0xFFFFFFFFu;
  std::string other_id;
  double start_s = 0;
  double end_s = -1;
  bool ongoing = true;
  double min_distance_m = 0, min_horizontal_m = 0, min_vertical_m = 0;
  Eigen::Vector3d where_m{0, 0, 0};
};

struct Status {
  double wall_time_s = 0, real_time_factor = 0, target_rate = 0;
  bool paused = false;
  std::uint32_t uavs_total = 0, waiting = 0, airborne = 0, landed = 0, aborted = 0, crashed = 0,
                external_uavs = 0, lost = 0, conflicts = 0, losses_of_separation = 0,
                collisions = 0, intrusions = 0, replans = 0, zones = 0, commands_accepted = 0,
                commands_rejected = 0;
};

// A well-formed command (command_problem() passed), converted to the local frame.
enum class RequestKind : std::uint8_t {
  kSpawn,
  kCancel,
  kZoneAdd,
  kZoneRemove,
  kPause,
  kResume,
  kStep,
  kSetRate,
  kShutdown,
};
const char* request_kind_name(RequestKind k);  // "spawn", "zone-add", ... (the CLI's names)

struct Request {
  std::uint64_t request_id = 0;
  std::string client;
  RequestKind kind = RequestKind::kPause;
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
  bool publish_status(std::uint64_t tick, double t_s, const Status& status);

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
