// Recorded telemetry tracks from CSV (see telemetry_track.hpp).
#include "skylane/sim/telemetry_track.hpp"

#include <array>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return out;
}

enum Col { kTime, kLat, kLon, kAlt, kAzimuth, kGroundSpeed, kVerticalSpeed, kRollRate, kCols };
constexpr std::array<const char*, kCols> kNames = {"time_s",
                                                   "lat_deg",
                                                   "lon_deg",
                                                   "alt_m",
                                                   "azimuth_deg",
                                                   "ground_speed_mps",
                                                   "vertical_speed_mps",
                                                   "roll_rate_dps"};
constexpr int kRequired = 4;  // time, lat, lon, alt

}  // namespace

Result<std::vector<TelemetryMsg>> read_telemetry_csv(std::istream& in, const std::string& name,
                                                     std::uint32_t uav_id) {
  std::string line;
  int line_no = 0;
  std::array<int, kCols> index;
  index.fill(-1);
  bool have_header = false;
  std::vector<TelemetryMsg> out;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    const auto cells = split(line);
    const std::string where = name + ":" + std::to_string(line_no);
    if (!have_header) {
      for (std::size_t i = 0; i < cells.size(); ++i) {
        const std::string c = cells[i] == "heading_deg" ? "azimuth_deg" : cells[i];
        for (int k = 0; k < kCols; ++k) {
          if (c == kNames[k]) index[k] = static_cast<int>(i);
        }
      }
      for (int k = 0; k < kRequired; ++k) {
        if (index[k] < 0) {
          return Error{where + ": header: required column '" + kNames[k] + "' is missing"};
        }
      }
      have_header = true;
      continue;
    }
    std::array<double, kCols> v{};
    for (int k = 0; k < kCols; ++k) {
      if (index[k] < 0) continue;
      const std::string col = where + ":" + std::to_string(index[k] + 1) + ": " + kNames[k];
      if (static_cast<std::size_t>(index[k]) >= cells.size() || cells[index[k]].empty()) {
        return Error{col + ": missing value"};
      }
      const std::string& text = cells[index[k]];
      std::size_t used = 0;
      try {
        v[k] = std::stod(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != text.size() || !std::isfinite(v[k])) {
        return Error{col + ": '" + text + "' is not a finite number"};
      }
      if (k == kLat && std::abs(v[k]) > 90)
        return Error{col + ": '" + text + "' is outside [-90, 90]"};
      if (k == kLon && std::abs(v[k]) > 180) {
        return Error{col + ": '" + text + "' is outside [-180, 180]"};
      }
    }
    if (!out.empty() && !(v[kTime] > out.back().time_s)) {
      return Error{where + ":" + std::to_string(index[kTime] + 1) +
                   ": time_s: times must strictly increase"};
    }
    TelemetryMsg m;
    m.uav_id = uav_id;
    m.time_s = v[kTime];
    m.lat_deg = v[kLat];
    m.lon_deg = v[kLon];
    m.alt_m = v[kAlt];
    m.azimuth_deg = static_cast<float>(v[kAzimuth]);
    m.ground_speed_mps = static_cast<float>(v[kGroundSpeed]);
    m.vertical_speed_mps = static_cast<float>(v[kVerticalSpeed]);
    m.roll_rate_dps = static_cast<float>(v[kRollRate]);
    out.push_back(m);
  }
  if (!have_header) return Error{name + ": empty file (a header line is required)"};
  if (out.empty()) return Error{name + ": no fixes after the header"};
  return out;
}

Result<std::vector<TelemetryMsg>> load_telemetry_csv(const std::filesystem::path& file,
                                                     std::uint32_t uav_id) {
  std::ifstream in(file);
  if (!in) return Error{file.string() + ": cannot open"};
  return read_telemetry_csv(in, file.string(), uav_id);
}

}  // namespace skylane::sim
