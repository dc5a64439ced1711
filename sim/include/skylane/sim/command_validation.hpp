#pragma once
// Well-formedness of a command received from outside (DDS, or `skylane send`), before the core
// looks at it. Pure: no world state, so "unknown UAV id" or "zone id already in use" are the
// core's to check at the tick boundary; everything that is wrong whatever the world looks like
// (NaN, latitude 91, a self-intersecting polygon, a million vertices, rate <= 0) is caught here.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "skylane/sim/messages.hpp"

namespace skylane::sim {

// Bounds on what a command may ask for. Defaults suit an urban scenario; the server may pass
// tighter ones (its area, its echelon count).
struct CommandLimits {
  std::size_t max_vertices = 1000;  // zone polygon ring (the check is O(n^2))
  std::size_t max_id_length = 64;   // zone ids and client names, bytes
  std::uint32_t max_step_ticks = 1000000;
  double max_rate = 1000.0;        // real-time factor
  double max_speed_mps = 100.0;    // spawn cruise speed
  double max_time_s = 1.0e7;       // departure and zone window times (~115 days)
  double max_alt_m = 10000.0;      // zone ceiling above ground
  double max_radius_m = 100000.0;  // circular zone radius, and a polygon's extent
  double max_buffer_m = 10000.0;
  int max_echelon = 254;  // spawn echelon index (255 means "none" on the wire)
};

// Why `cmd` is rejected ("spawn: origin_lat_deg = 91 is outside [-90, 90]"), or nullopt when it
// is well formed. Never throws; every input, however hostile, gets an answer.
std::optional<std::string> command_problem(const msg::CommandMsg& cmd,
                                           const CommandLimits& limits = {});

// The same checks for a zone on its own (a zone-add command's payload, or a scenario zone given
// in degrees); `field` prefixes the reason ("zone").
std::optional<std::string> zone_problem(const msg::ZoneMsg& zone, const CommandLimits& limits = {},
                                        const std::string& field = "zone");

}  // namespace skylane::sim
