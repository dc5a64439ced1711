// JSON form of the messages (see message_json.hpp).
#include "skylane/sim/message_json.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <string>

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {
using nlohmann::json;

// JSON has no NaN or infinity: they are written as null rather than as invalid text.
json num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// A float written with its own shortest decimal form (12.3, not 12.300000190734863).
json num(float v) {
  if (!std::isfinite(v)) return json(nullptr);
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return json(std::strtod(std::string(buf, r.ptr).c_str(), nullptr));
}
}  // namespace

json to_json(const StateMsg& m) {
  return json{{"uav_id", m.uav_id},
              {"tick", m.tick},
              {"sim_time_s", num(m.sim_time_s)},
              {"lat_deg", num(m.lat_deg)},
              {"lon_deg", num(m.lon_deg)},
              {"alt_m", num(m.alt_m)},
              {"heading_deg", num(m.heading_deg)},
              {"ground_speed_mps", num(m.ground_speed_mps)},
              {"vertical_speed_mps", num(m.vertical_speed_mps)},
              {"roll_rate_dps", num(m.roll_rate_dps)},
              {"echelon", m.echelon},
              {"phase", phase_name(m.phase)},
              {"waypoint_index", m.waypoint_index},
              {"waypoint_count", m.waypoint_count}};
}

json to_json(const RouteMsg& m) {
  json wps = json::array();
  for (const auto& w : m.waypoints) {
    wps.push_back(
        {{"lat_deg", num(w.lat_deg)}, {"lon_deg", num(w.lon_deg)}, {"alt_m", num(w.alt_m)}});
  }
  return json{{"uav_id", m.uav_id},   {"revision", m.revision},
              {"tick", m.tick},       {"sim_time_s", num(m.sim_time_s)},
              {"planner", m.planner}, {"length_m", num(m.length_m)},
              {"echelon", m.echelon}, {"waypoints", wps}};
}

json to_json(const EventMsg& m) {
  return json{{"event_id", m.event_id},
              {"kind", event_kind_name(m.kind)},
              {"uav_a", m.uav_a},
              {"uav_b", m.uav_b},
              {"other_id", m.other_id},
              {"tick", m.tick},
              {"start_time_s", num(m.start_time_s)},
              {"end_time_s", num(m.end_time_s)},
              {"ongoing", m.ongoing},
              {"min_distance_m", num(m.min_distance_m)},
              {"min_horizontal_m", num(m.min_horizontal_m)},
              {"min_vertical_m", num(m.min_vertical_m)},
              {"lat_deg", num(m.lat_deg)},
              {"lon_deg", num(m.lon_deg)},
              {"alt_m", num(m.alt_m)}};
}

json to_json(const ZoneMsg& m) {
  if (m.removed) return json{{"zone_id", m.zone_id}, {"removed", true}};
  json vs = json::array();
  for (const auto& v : m.vertices)
    vs.push_back({{"lat_deg", num(v.lat_deg)}, {"lon_deg", num(v.lon_deg)}});
  return json{{"zone_id", m.zone_id},
              {"shape", zone_shape_name(m.shape)},
              {"vertices", vs},
              {"center_lat_deg", num(m.center_lat_deg)},
              {"center_lon_deg", num(m.center_lon_deg)},
              {"radius_m", num(m.radius_m)},
              {"floor_m", num(m.floor_m)},
              {"ceiling_m", num(m.ceiling_m)},
              {"buffer_m", num(m.buffer_m)},
              {"has_window", m.has_window},
              {"start_s", num(m.start_s)},
              {"end_s", num(m.end_s)},
              {"removed", false}};
}

json to_json(const StatusMsg& m) {
  return json{{"tick", m.tick},
              {"sim_time_s", num(m.sim_time_s)},
              {"wall_time_s", num(m.wall_time_s)},
              {"real_time_factor", num(m.real_time_factor)},
              {"target_rate", num(m.target_rate)},
              {"paused", m.paused},
              {"uavs_total", m.uavs_total},
              {"waiting", m.waiting},
              {"airborne", m.airborne},
              {"landed", m.landed},
              {"aborted", m.aborted},
              {"crashed", m.crashed},
              {"external_uavs", m.external_uavs},
              {"lost", m.lost},
              {"conflicts", m.conflicts},
              {"losses_of_separation", m.losses_of_separation},
              {"collisions", m.collisions},
              {"intrusions", m.intrusions},
              {"replans", m.replans},
              {"zones", m.zones},
              {"commands_accepted", m.commands_accepted},
              {"commands_rejected", m.commands_rejected}};
}

json to_json(const CommandMsg& m) {
  return json{{"request_id", m.request_id},
              {"client", m.client},
              {"kind", command_kind_name(m.kind)},
              {"uav_id", m.uav_id},
              {"origin_lat_deg", num(m.origin_lat_deg)},
              {"origin_lon_deg", num(m.origin_lon_deg)},
              {"dest_lat_deg", num(m.dest_lat_deg)},
              {"dest_lon_deg", num(m.dest_lon_deg)},
              {"departure_s", num(m.departure_s)},
              {"echelon", m.echelon},
              {"speed_mps", num(m.speed_mps)},
              {"external", m.external},
              {"zone", to_json(m.zone)},
              {"zone_id", m.zone_id},
              {"step_ticks", m.step_ticks},
              {"rate", num(m.rate)}};
}

json to_json(const ReplyMsg& m) {
  return json{{"request_id", m.request_id}, {"client", m.client}, {"accepted", m.accepted},
              {"reason", m.reason},         {"uav_id", m.uav_id}, {"tick", m.tick}};
}

json to_json(const TelemetryMsg& m) {
  return json{{"uav_id", m.uav_id},
              {"time_s", num(m.time_s)},
              {"lat_deg", num(m.lat_deg)},
              {"lon_deg", num(m.lon_deg)},
              {"alt_m", num(m.alt_m)},
              {"azimuth_deg", num(m.azimuth_deg)},
              {"ground_speed_mps", num(m.ground_speed_mps)},
              {"vertical_speed_mps", num(m.vertical_speed_mps)},
              {"roll_rate_dps", num(m.roll_rate_dps)}};
}

}  // namespace skylane::sim
