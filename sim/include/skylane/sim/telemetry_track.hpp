#pragma once
// A recorded drone track, as the telemetry an external UAV would send: read from CSV for
// `skylane replay-telemetry` and for tests that put a real drone in the loop.
//
// CSV format: a header line naming the columns (any order, extra columns ignored), then one fix
// per line. Required: time_s, lat_deg, lon_deg, alt_m. Optional (0 when absent): azimuth_deg
// (alias heading_deg), ground_speed_mps, vertical_speed_mps, roll_rate_dps. Blank lines and lines
// starting with '#' are skipped. Times must strictly increase.
#include <cstdint>
#include <filesystem>
#include <istream>
#include <string>
#include <vector>

#include "skylane/planner/result.hpp"
#include "skylane/sim/messages.hpp"

namespace skylane::sim {

// Errors read "track.csv:12:3: lat_deg: '91.5' is outside [-90, 90]" (column is the field's
// 1-based index on the line).
Result<std::vector<msg::TelemetryMsg>> read_telemetry_csv(std::istream& in, const std::string& name,
                                                          std::uint32_t uav_id);
Result<std::vector<msg::TelemetryMsg>> load_telemetry_csv(const std::filesystem::path& file,
                                                          std::uint32_t uav_id);

}  // namespace skylane::sim
