// Command well-formedness checks (see command_validation.hpp).
#include "skylane/sim/command_validation.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include "skylane/planner/polygon.hpp"

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {

constexpr double kEarthRadiusM = 6371008.8;  // mean radius: enough for a shape check

std::string num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

// "field = v is outside [lo, hi]" when v is NaN/inf or outside the closed range.
std::optional<std::string> check_range(const std::string& field, double v, double lo, double hi) {
  if (std::isnan(v)) return field + " is NaN";
  if (!std::isfinite(v)) return field + " = " + num(v) + " is not finite";
  if (v < lo || v > hi) {
    return field + " = " + num(v) + " is outside [" + num(lo) + ", " + num(hi) + "]";
  }
  return std::nullopt;
}

std::optional<std::string> check_lat_lon(const std::string& prefix, double lat_deg,
                                         double lon_deg) {
  if (auto p = check_range(prefix + "lat_deg", lat_deg, -90, 90)) return p;
  return check_range(prefix + "lon_deg", lon_deg, -180, 180);
}

std::optional<std::string> check_id(const std::string& field, const std::string& id,
                                    const CommandLimits& limits, bool allow_empty) {
  if (id.empty() && !allow_empty) return field + " is empty";
  if (id.size() > limits.max_id_length) {
    return field + " is " + std::to_string(id.size()) + " bytes long (at most " +
           std::to_string(limits.max_id_length) + ")";
  }
  for (unsigned char c : id) {
    // Printable ASCII only: ids end up in file names, logs and JSON keys.
    if (c < 0x20 || c > 0x7e) {
      return field + " contains a non-printable byte (0x" + std::to_string(static_cast<int>(c)) +
             " decimal)";
    }
  }
  return std::nullopt;
}

// Local equirectangular projection around the first vertex, metres. Self-intersection and zero
// area are properties of the shape, which this preserves well for zones up to max_radius_m.
std::optional<std::string> check_polygon(const std::string& field, const ZoneMsg& z,
                                         const CommandLimits& limits) {
  const auto& v = z.vertices;
  if (v.size() < 3) {
    return field + ".vertices has " + std::to_string(v.size()) + " points (a polygon needs >= 3)";
  }
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (auto p = check_lat_lon(field + ".vertices[" + std::to_string(i) + "].", v[i].lat_deg,
                               v[i].lon_deg)) {
      return p;
    }
  }
  const double deg = std::numbers::pi / 180.0;
  const double lat0 = v[0].lat_deg, lon0 = v[0].lon_deg;
  const double coslat = std::cos(lat0 * deg);
  planner::Ring ring;
  ring.reserve(v.size());
  for (const auto& p : v) {
    double dlon = p.lon_deg - lon0;
    if (dlon > 180) dlon -= 360;  // a zone may straddle the antimeridian
    if (dlon < -180) dlon += 360;
    const Eigen::Vector2d en{dlon * deg * coslat * kEarthRadiusM,
                             (p.lat_deg - lat0) * deg * kEarthRadiusM};
    if (en.norm() > 2 * limits.max_radius_m) {
      return field + ".vertices span more than " + num(2 * limits.max_radius_m) + " m";
    }
    ring.push_back(en);
  }
  if (auto p = planner::ring_problem(ring)) return field + ".vertices: " + *p;
  return std::nullopt;
}

std::optional<std::string> check_spawn(const CommandMsg& c, const CommandLimits& limits) {
  if (auto p = check_lat_lon("spawn: origin_", c.origin_lat_deg, c.origin_lon_deg)) return p;
  if (auto p = check_lat_lon("spawn: dest_", c.dest_lat_deg, c.dest_lon_deg)) return p;
  if (c.origin_lat_deg == c.dest_lat_deg && c.origin_lon_deg == c.dest_lon_deg) {
    return std::string("spawn: origin and destination are the same point");
  }
  if (std::isnan(c.departure_s)) return std::string("spawn: departure_s is NaN");
  if (c.departure_s > limits.max_time_s || !std::isfinite(c.departure_s)) {
    return "spawn: departure_s = " + num(c.departure_s) + " is beyond " + num(limits.max_time_s) +
           " s (negative means the next tick)";
  }
  if (c.echelon < -1 || c.echelon > limits.max_echelon) {
    return "spawn: echelon = " + std::to_string(c.echelon) + " is outside [-1, " +
           std::to_string(limits.max_echelon) + "] (-1: the server decides)";
  }
  if (auto p = check_range("spawn: speed_mps", c.speed_mps, 0, limits.max_speed_mps)) return p;
  if (c.uav_id == kNoUav) return std::string("spawn: uav_id 0xFFFFFFFF is reserved");
  return std::nullopt;
}

}  // namespace

std::optional<std::string> zone_problem(const ZoneMsg& z, const CommandLimits& limits,
                                        const std::string& field) {
  if (auto p = check_id(field + ".zone_id", z.zone_id, limits, false)) return p;
  // Bounded whatever the shape: an oversized sequence is refused even where it would be ignored.
  if (z.vertices.size() > limits.max_vertices) {
    return field + ".vertices has " + std::to_string(z.vertices.size()) + " points (at most " +
           std::to_string(limits.max_vertices) + ")";
  }
  switch (z.shape) {
    case ZoneShape::kPolygon:
      if (auto p = check_polygon(field, z, limits)) return p;
      break;
    case ZoneShape::kCircle:
      if (auto p = check_lat_lon(field + ".center_", z.center_lat_deg, z.center_lon_deg)) return p;
      if (auto p = check_range(field + ".radius_m", z.radius_m, 0, limits.max_radius_m)) return p;
      if (z.radius_m <= 0) return field + ".radius_m must be > 0";
      break;
    default:
      return field + ".shape = " + std::to_string(static_cast<std::uint32_t>(z.shape)) +
             " is not a known shape (0 polygon, 1 circle)";
  }
  if (auto p = check_range(field + ".floor_m", z.floor_m, 0, limits.max_alt_m)) return p;
  if (auto p = check_range(field + ".ceiling_m", z.ceiling_m, 0, limits.max_alt_m)) return p;
  if (!(z.ceiling_m > z.floor_m)) {
    return field + ".ceiling_m = " + num(z.ceiling_m) + " is not above floor_m = " + num(z.floor_m);
  }
  if (auto p = check_range(field + ".buffer_m", z.buffer_m, 0, limits.max_buffer_m)) return p;
  if (z.has_window) {
    if (auto p = check_range(field + ".start_s", z.start_s, 0, limits.max_time_s)) return p;
    // end_s may be +infinity (active until the end of the run).
    if (std::isnan(z.end_s)) return field + ".end_s is NaN";
    if (!(z.end_s > z.start_s)) {
      return field + ".end_s = " + num(z.end_s) + " is not after start_s = " + num(z.start_s);
    }
  }
  return std::nullopt;
}

std::optional<std::string> command_problem(const CommandMsg& c, const CommandLimits& limits) {
  if (auto p = check_id("client", c.client, limits, true)) return p;
  if (c.zone.vertices.size() > limits.max_vertices) {
    return "zone.vertices has " + std::to_string(c.zone.vertices.size()) + " points (at most " +
           std::to_string(limits.max_vertices) + ")";
  }
  switch (c.kind) {
    case CommandKind::kSpawn:
      return check_spawn(c, limits);
    case CommandKind::kCancel:
      if (c.uav_id == kNoUav) return std::string("cancel: uav_id 0xFFFFFFFF is reserved");
      return std::nullopt;
    case CommandKind::kZoneAdd:
      return zone_problem(c.zone, limits, "zone-add: zone");
    case CommandKind::kZoneRemove:
      return check_id("zone-remove: zone_id", c.zone_id, limits, false);
    case CommandKind::kPause:
    case CommandKind::kResume:
    case CommandKind::kShutdown:
      return std::nullopt;
    case CommandKind::kStep:
      if (c.step_ticks < 1 || c.step_ticks > limits.max_step_ticks) {
        return "step: step_ticks = " + std::to_string(c.step_ticks) + " is outside [1, " +
               std::to_string(limits.max_step_ticks) + "]";
      }
      return std::nullopt;
    case CommandKind::kSetRate:
      if (auto p = check_range("rate: rate", c.rate, 0, limits.max_rate)) return p;
      if (c.rate <= 0) return "rate: rate = " + num(c.rate) + " must be > 0";
      return std::nullopt;
  }
  return "kind = " + std::to_string(static_cast<std::uint32_t>(c.kind)) +
         " is not a known command (0..." + std::to_string(kCommandKindCount - 1) + ")";
}

}  // namespace skylane::sim
