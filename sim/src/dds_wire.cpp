// The DDS side of the seam (dds_wire.hpp): core structs in ENU <-> messages in degrees.
#include "dds_wire.hpp"

#include <cmath>
#include <numbers>

#include "skylane/planner/local_frame.hpp"
#include "skylane/sim/command_validation.hpp"
#include "skylane/sim/dds_bridge.hpp"
#include "skylane/sim/messages.hpp"

namespace skylane::sim::wire {

using namespace msg;  // the message types (messages.hpp)

namespace {
constexpr double kDegPerRad = 180.0 / std::numbers::pi;
}

struct Link::Impl {
  std::unique_ptr<DdsBridge> bridge;
  planner::LocalFrame frame;
  std::vector<StateMsg> states;  // reused every tick
  std::vector<double> local_m;   // (3 per state) ENU positions of `states`, reused every tick
  RouteMsg route;
  Impl(std::unique_ptr<DdsBridge> b, const planner::GeoOrigin& origin)
      : bridge(std::move(b)), frame(origin) {}

  void to_latlon(const Eigen::Vector3d& enu_m, double& lat, double& lon, double& alt) const {
    const planner::Geodetic g = frame.to_geodetic(enu_m);
    lat = g.lat_deg;
    lon = g.lon_deg;
    alt = g.alt_m;
  }
  Eigen::Vector2d to_en(double lat, double lon) const {
    return frame.to_enu(lat, lon, 0).head<2>();
  }
};

Link::Link(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Link::~Link() = default;

Result<std::unique_ptr<Link>> Link::open(const LinkOptions& options,
                                         const planner::GeoOrigin& origin) {
  DdsOptions o = options.server_endpoints ? DdsOptions::server(options.domain) : DdsOptions{};
  if (!options.server_endpoints) {
    o.domain = options.domain;
    o.writers = {Topic::kUavState, Topic::kRoute, Topic::kEvent, Topic::kZone, Topic::kStatus};
  }
  o.interface = options.interface;
  o.partition = options.partition;
  auto bridge = DdsBridge::open(o);
  if (!bridge.ok()) return Error{bridge.error()};
  // The states' ENU -> WGS84 conversion runs on the bridge's writer thread, off the tick: the
  // same LocalFrame::to_geodetic (a copy of the frame owned by that thread), so the samples are
  // the ones the tick thread would have made.
  (*bridge)->set_state_geodesy([frame = planner::LocalFrame(origin)](
                                   std::span<const double> local_m, std::span<StateMsg> out) {
    for (std::size_t i = 0; i < out.size(); ++i) {
      const planner::Geodetic g =
          frame.to_geodetic({local_m[3 * i], local_m[3 * i + 1], local_m[3 * i + 2]});
      out[i].lat_deg = g.lat_deg;
      out[i].lon_deg = g.lon_deg;
      out[i].alt_m = g.alt_m;
    }
  });
  return std::unique_ptr<Link>(new Link(std::make_unique<Impl>(std::move(*bridge), origin)));
}

bool Link::publish_states(std::uint64_t tick, double t_s, std::span<const State> states) {
  auto& out = impl_->states;
  auto& local = impl_->local_m;
  out.resize(states.size());
  local.resize(3 * states.size());
  for (std::size_t i = 0; i < states.size(); ++i) {
    const State& s = states[i];
    StateMsg& m = out[i];
    m.uav_id = s.id;
    m.tick = tick;
    m.sim_time_s = t_s;
    // lat/lon/alt: filled on the bridge's writer thread from these (Impl::geodesy).
    local[3 * i] = s.pos_m.x();
    local[3 * i + 1] = s.pos_m.y();
    local[3 * i + 2] = s.pos_m.z();
    // Course over ground: clockwise from north, [0, 360).
    double course = std::atan2(s.vel_mps.x(), s.vel_mps.y()) * kDegPerRad;
    if (course < 0) course += 360.0;
    if (course >= 360.0) course -= 360.0;
    m.heading_deg = static_cast<float>(course);
    m.ground_speed_mps = static_cast<float>(s.vel_mps.head<2>().norm());
    m.vertical_speed_mps = static_cast<float>(s.vel_mps.z());
    m.roll_rate_dps = static_cast<float>(s.roll_rate_rps * kDegPerRad);
    m.echelon = s.echelon;
    m.phase = s.phase;
    m.waypoint_index = s.waypoint_index;
    m.waypoint_count = s.waypoint_count;
  }
  return impl_->bridge->publish_local_states(out, local);
}

bool Link::publish_route(std::uint32_t id, std::uint32_t revision, std::uint64_t tick, double t_s,
                         const std::string& planner, double length_m, std::uint8_t echelon,
                         std::span<const Eigen::Vector3d> waypoints_m) {
  RouteMsg& r = impl_->route;
  r.uav_id = id;
  r.revision = revision;
  r.tick = tick;
  r.sim_time_s = t_s;
  r.planner = planner;
  r.length_m = length_m;
  r.echelon = echelon;
  r.waypoints.resize(waypoints_m.size());
  for (std::size_t i = 0; i < waypoints_m.size(); ++i)
    impl_->to_latlon(waypoints_m[i], r.waypoints[i].lat_deg, r.waypoints[i].lon_deg,
                     r.waypoints[i].alt_m);
  return impl_->bridge->publish(r);
}

bool Link::remove_route(std::uint32_t id) { return impl_->bridge->remove_route(id); }

bool Link::publish_event(std::uint64_t tick, const Event& e) {
  EventMsg m;
  m.event_id = e.event_id;
  m.kind = e.kind;
  m.uav_a = e.uav_a;
  m.uav_b = e.uav_b;
  m.other_id = e.other_id;
  m.tick = tick;
  m.start_time_s = e.start_s;
  m.end_time_s = e.end_s;
  m.ongoing = e.ongoing;
  m.min_distance_m = e.min_distance_m;
  m.min_horizontal_m = e.min_horizontal_m;
  m.min_vertical_m = e.min_vertical_m;
  impl_->to_latlon(e.where_m, m.lat_deg, m.lon_deg, m.alt_m);
  return impl_->bridge->publish(m);
}

bool Link::publish_zone(const planner::NoFlyZone& z, double buffer_m) {
  ZoneMsg m;
  m.zone_id = z.id;
  double alt = 0;
  if (z.shape == planner::NoFlyZone::Shape::kCircle) {
    m.shape = ZoneShape::kCircle;
    impl_->to_latlon({z.center_m.x(), z.center_m.y(), 0}, m.center_lat_deg, m.center_lon_deg, alt);
    m.radius_m = z.radius_m;
  } else {
    m.shape = ZoneShape::kPolygon;
    m.vertices.resize(z.polygon.outer.size());
    for (std::size_t i = 0; i < z.polygon.outer.size(); ++i)
      impl_->to_latlon({z.polygon.outer[i].x(), z.polygon.outer[i].y(), 0}, m.vertices[i].lat_deg,
                       m.vertices[i].lon_deg, alt);
  }
  m.floor_m = z.floor_m;
  m.ceiling_m = z.ceiling_m;
  m.buffer_m = buffer_m;
  if (z.active) {
    m.has_window = true;
    m.start_s = z.active->start_s;
    // An open-ended window goes out as the validator's largest time.
    m.end_s = std::isfinite(z.active->end_s) ? z.active->end_s : CommandLimits{}.max_time_s;
  }
  return impl_->bridge->publish(m);
}

bool Link::remove_zone(const std::string& zone_id) { return impl_->bridge->remove_zone(zone_id); }

bool Link::publish_status(const StatusMsg& s) { return impl_->bridge->publish(s); }

void Link::poll_requests(std::vector<Request>& out, std::uint32_t* rejected, std::uint64_t tick) {
  out.clear();
  for (const CommandMsg& c : impl_->bridge->poll_commands()) {
    Request r;
    r.request_id = c.request_id;
    r.client = c.client;
    if (auto problem = command_problem(c)) {
      reply(r, false, *problem, 0, tick);
      if (rejected) ++*rejected;
      continue;
    }
    r.kind = c.kind;
    r.uav_id = c.uav_id;
    r.origin_m = impl_->to_en(c.origin_lat_deg, c.origin_lon_deg);
    r.destination_m = impl_->to_en(c.dest_lat_deg, c.dest_lon_deg);
    r.departure_s = c.departure_s;
    r.echelon = c.echelon;
    r.speed_mps = c.speed_mps;
    r.external = c.external;
    if (c.kind == CommandKind::kZoneAdd) {
      const ZoneMsg& z = c.zone;
      r.zone.id = z.zone_id;
      if (z.shape == ZoneShape::kCircle) {
        r.zone.shape = planner::NoFlyZone::Shape::kCircle;
        r.zone.center_m = impl_->to_en(z.center_lat_deg, z.center_lon_deg);
        r.zone.radius_m = z.radius_m;
      } else {
        r.zone.shape = planner::NoFlyZone::Shape::kPolygon;
        for (const LatLonMsg& v : z.vertices)
          r.zone.polygon.outer.push_back(impl_->to_en(v.lat_deg, v.lon_deg));
      }
      r.zone.floor_m = z.floor_m;
      r.zone.ceiling_m = z.ceiling_m;
      if (z.has_window) r.zone.active = planner::TimeWindow{z.start_s, z.end_s};
      r.zone_buffer_m = z.buffer_m;
    }
    r.zone_id = c.zone_id;
    r.step_ticks = c.step_ticks;
    r.rate = c.rate;
    out.push_back(std::move(r));
  }
}

bool Link::reply(const Request& request, bool accepted, const std::string& reason,
                 std::uint32_t uav_id, std::uint64_t tick) {
  ReplyMsg m;
  m.request_id = request.request_id;
  m.client = request.client;
  m.accepted = accepted;
  m.reason = reason;
  m.uav_id = uav_id;
  m.tick = tick;
  return impl_->bridge->reply(m);
}

void Link::poll_telemetry(std::vector<Telemetry>& out) {
  out.clear();
  for (const TelemetryMsg& t : impl_->bridge->poll_telemetry()) {
    if (!std::isfinite(t.lat_deg) || !std::isfinite(t.lon_deg) || !std::isfinite(t.alt_m) ||
        std::abs(t.lat_deg) > 90 || std::abs(t.lon_deg) > 180 || !std::isfinite(t.time_s) ||
        !std::isfinite(t.azimuth_deg) || !std::isfinite(t.ground_speed_mps) ||
        !std::isfinite(t.vertical_speed_mps) || std::abs(t.alt_m) > 1e5)
      continue;  // a fix that cannot be a drone's: dropped
    Telemetry x;
    x.uav_id = t.uav_id;
    x.time_s = t.time_s;
    x.pos_m = impl_->frame.to_enu(t.lat_deg, t.lon_deg, t.alt_m);
    const double az = t.azimuth_deg / kDegPerRad;
    x.vel_mps = {t.ground_speed_mps * std::sin(az), t.ground_speed_mps * std::cos(az),
                 t.vertical_speed_mps};
    out.push_back(x);
  }
}

std::uint64_t Link::error_count() const { return impl_->bridge->error_count(); }
const std::string& Link::last_error() const { return impl_->bridge->last_error(); }

}  // namespace skylane::sim::wire
