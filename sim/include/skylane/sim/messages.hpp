#pragma once
// The messages skylane exchanges with the outside world, as plain core structs. They mirror
// idl/skylane.idl field for field; only the DDS bridge (dds_bridge.cpp) converts them to and
// from the idlc-generated types, so the core never sees a DDS type.
//
// These live at the geodetic edge: angles in degrees (WGS84), altitudes in metres above the
// scenario's ground, times in simulation seconds unless named otherwise.
#include <cstdint>
#include <string>
#include <vector>

// Namespace msg: the wire's enums (Phase has the wire-only LOST and EXTERNAL, CommandKind the
// ground station's requests) are not the engine's sim::Phase and sim::CommandKind (world.hpp,
// simulation.hpp); both can be seen from one translation unit.
namespace skylane::sim::msg {

// Where a UAV is in its flight (skylane::Phase). Values match the IDL enumerators' order.
enum class Phase : std::uint32_t {
  kWaiting,
  kTakeoff,
  kCruise,
  kAvoiding,
  kLanding,
  kLanded,
  kAborted,
  kCrashed,
  kLost,
  kExternal,
};
inline constexpr std::uint32_t kPhaseCount = 10;

inline constexpr std::uint8_t kNoEchelon = 255;       // echelon field when none is assigned
inline constexpr std::uint32_t kNoUav = 0xFFFFFFFFu;  // EventMsg::uav_b when there is no pair

// skylane/uav_state, keyed by uav_id.
struct StateMsg {
  std::uint32_t uav_id = 0;
  std::uint64_t tick = 0;
  double sim_time_s = 0;
  double lat_deg = 0;
  double lon_deg = 0;
  double alt_m = 0;
  float heading_deg = 0;  // course over ground, clockwise from true north, [0, 360)
  float ground_speed_mps = 0;
  float vertical_speed_mps = 0;  // positive up
  float roll_rate_dps = 0;
  std::uint8_t echelon = kNoEchelon;
  Phase phase = Phase::kWaiting;
  std::uint32_t waypoint_index = 0;
  std::uint32_t waypoint_count = 0;
};

struct WaypointMsg {
  double lat_deg = 0;
  double lon_deg = 0;
  double alt_m = 0;
};

// skylane/route, keyed by uav_id; transient-local (late joiners get every flight's current one).
struct RouteMsg {
  std::uint32_t uav_id = 0;
  std::uint32_t revision = 0;  // 0 for the first plan, +1 for every replan
  std::uint64_t tick = 0;
  double sim_time_s = 0;
  std::string planner;
  double length_m = 0;
  std::uint8_t echelon = kNoEchelon;
  std::vector<WaypointMsg> waypoints;
};

enum class EventKind : std::uint32_t {
  kConflict,
  kLossOfSeparation,
  kCollision,
  kIntrusion,
  kLost,
};
inline constexpr std::uint32_t kEventKindCount = 5;

// skylane/event, keyed by event_id: one instance per event, updated from onset to clearance.
struct EventMsg {
  std::uint64_t event_id = 0;
  EventKind kind = EventKind::kConflict;
  std::uint32_t uav_a = 0;
  std::uint32_t uav_b = kNoUav;
  std::string other_id;  // building or zone id (collision with a building, intrusion)
  std::uint64_t tick = 0;
  double start_time_s = 0;
  double end_time_s = -1;  // negative while ongoing
  bool ongoing = true;
  double min_distance_m = 0;
  double min_horizontal_m = 0;
  double min_vertical_m = 0;
  double lat_deg = 0;
  double lon_deg = 0;
  double alt_m = 0;
};

enum class ZoneShape : std::uint32_t { kPolygon, kCircle };
inline constexpr std::uint32_t kZoneShapeCount = 2;

struct LatLonMsg {
  double lat_deg = 0;
  double lon_deg = 0;
};

// skylane/zone, keyed by zone_id; transient-local. A removed zone is a disposed instance: the
// bridge delivers it as a ZoneMsg with removed = true and only zone_id set.
struct ZoneMsg {
  std::string zone_id;
  ZoneShape shape = ZoneShape::kPolygon;
  std::vector<LatLonMsg> vertices;  // kPolygon: simple ring, not closed, any winding
  double center_lat_deg = 0;        // kCircle
  double center_lon_deg = 0;
  double radius_m = 0;  // kCircle
  double floor_m = 0;
  double ceiling_m = 0;
  double buffer_m = 0;
  bool has_window = false;  // false: always active
  double start_s = 0;       // [start_s, end_s) when has_window
  double end_s = 0;
  bool removed = false;  // not on the wire: set by the bridge when the instance was disposed
};

// skylane/status, a single instance; transient-local.
struct StatusMsg {
  std::uint64_t tick = 0;
  double sim_time_s = 0;
  double wall_time_s = 0;
  double real_time_factor = 0;  // measured sim seconds per wall second
  double target_rate = 0;       // requested real-time factor, 0 = as fast as possible
  bool paused = false;
  std::uint32_t uavs_total = 0;
  std::uint32_t waiting = 0;
  std::uint32_t airborne = 0;
  std::uint32_t landed = 0;
  std::uint32_t aborted = 0;
  std::uint32_t crashed = 0;
  std::uint32_t external_uavs = 0;
  std::uint32_t lost = 0;
  std::uint32_t conflicts = 0;
  std::uint32_t losses_of_separation = 0;
  std::uint32_t collisions = 0;
  std::uint32_t intrusions = 0;
  std::uint32_t replans = 0;
  std::uint32_t zones = 0;
  std::uint32_t commands_accepted = 0;
  std::uint32_t commands_rejected = 0;
};

enum class CommandKind : std::uint32_t {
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
inline constexpr std::uint32_t kCommandKindCount = 9;

// skylane/command. Only the fields of its kind are read. A kind received from outside may be out
// of range (another vendor's writer): validate_command() rejects it.
struct CommandMsg {
  std::uint64_t request_id = 0;
  std::string client;
  CommandKind kind = CommandKind::kPause;
  std::uint32_t uav_id = 0;   // kCancel target; kSpawn requested id (0: the server picks)
  double origin_lat_deg = 0;  // kSpawn
  double origin_lon_deg = 0;
  double dest_lat_deg = 0;
  double dest_lon_deg = 0;
  double departure_s = -1;       // kSpawn; negative: at the next tick
  std::int16_t echelon = -1;     // kSpawn; -1: the server's echelon policy decides
  double speed_mps = 0;          // kSpawn cruise speed; 0: the fleet's default
  bool external = false;         // kSpawn: a real drone that reports telemetry
  ZoneMsg zone;                  // kZoneAdd
  std::string zone_id;           // kZoneRemove
  std::uint32_t step_ticks = 0;  // kStep
  double rate = 0;               // kSetRate real-time factor, > 0
};

// skylane/command_reply: exactly one per command, echoing request_id and client.
struct ReplyMsg {
  std::uint64_t request_id = 0;
  std::string client;
  bool accepted = false;
  std::string reason;
  std::uint32_t uav_id = 0;  // kSpawn: the id given to the flight
  std::uint64_t tick = 0;    // the tick boundary at which it applies
};

// skylane/telemetry, keyed by uav_id: a real drone's report.
struct TelemetryMsg {
  std::uint32_t uav_id = 0;
  double time_s = 0;  // sim time of the fix
  double lat_deg = 0;
  double lon_deg = 0;
  double alt_m = 0;  // above the scenario's ground
  float azimuth_deg = 0;
  float ground_speed_mps = 0;
  float vertical_speed_mps = 0;
  float roll_rate_dps = 0;
};

// Names used on the command line, in JSON and in reports ("waiting", "loss_of_separation",
// "zone-add", ...). *_from_name return false for an unknown name.
const char* phase_name(Phase p);
const char* event_kind_name(EventKind k);
const char* zone_shape_name(ZoneShape s);
const char* command_kind_name(CommandKind k);  // "spawn", "cancel", "zone-add", ...
bool command_kind_from_name(const std::string& name, CommandKind& out);

}  // namespace skylane::sim::msg
