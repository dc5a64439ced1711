// `skylane serve` (server.hpp). The engine side: this file includes simulation.hpp and talks to
// DDS only through wire::Link (dds_wire.hpp).
#include "skylane/sim/server.hpp"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>
#include <thread>

#include "dds_wire.hpp"
#include "skylane/planner/airspace.hpp"
#include "skylane/planner/local_frame.hpp"
#include "skylane/planner/route.hpp"
#include "skylane/planner/route_planner.hpp"
#include "skylane/sim/build_info.hpp"
#include "skylane/sim/dds_publisher.hpp"
#include "skylane/sim/report.hpp"
#include "skylane/sim/safety_monitor.hpp"
#include "skylane/sim/simulation.hpp"
#include "skylane/sim/traffic_layer.hpp"
#include "skylane/sim/zone_replan.hpp"

namespace skylane::sim {

namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kMaxExternalUavs = 10000;
using wire::Request;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Distance from p to the polyline (m); +inf for fewer than two points.
double polyline_distance(const std::vector<Eigen::Vector3d>& w, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < w.size(); ++i) {
    const Eigen::Vector3d d = w[i] - w[i - 1];
    const double len2 = d.squaredNorm();
    const double u = len2 > 0 ? std::clamp((p - w[i - 1]).dot(d) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (w[i - 1] + u * d - p).norm());
  }
  return best;
}

// Route planning for the server: the scenario's grid planner behind RoutePlanner.
class ServerPlanner {
 public:
  ServerPlanner(const planner::Airspace& air, std::string planner_name)
      : rp_(air), name_(std::move(planner_name)) {}
  planner::Route plan(const Eigen::Vector2d& from_m, const Eigen::Vector2d& to_m, int echelon,
                      double t_s, double speed_mps) {
    planner::RouteRequest req;
    req.origin_m = from_m;
    req.destination_m = to_m;
    req.echelon = echelon;
    req.t_s = t_s;
    req.cruise_speed_mps = speed_mps;
    if (!name_.empty()) req.planner = name_;
    return rp_.plan(req);
  }

 private:
  planner::RoutePlanner rp_;
  std::string name_;
};

struct FlightInfo {
  Eigen::Vector2d destination_m{0, 0};
  double speed_mps = 10;
  int echelon = 0;
  bool external = false;
  bool server_route = false;  // external with a route planned by the server
  double last_replan_s = -1e300;
  // External UAVs: telemetry bookkeeping.
  Clock::time_point last_fix{};
  Eigen::Vector3d fix_pos_m{0, 0, 0};  // last fix, ENU
  Eigen::Vector3d fix_vel_mps{0, 0, 0};
  bool has_fix = false;
  bool lost = false;
};

class Server {
 public:
  Server(const Scenario& sc, const ServeOptions& opt, planner::Airspace air,
         std::unique_ptr<DdsPublisher> pub)
      : sc_(sc),
        opt_(opt),
        air_(std::move(air)),
        frame_(sc.airspace.origin),
        sim_(make_sim_config(sc), sc.airspace.buildings),
        pub_(std::move(pub)),
        planner_(air_, sc.fleet.planner),
        traffic_(make_traffic_layer(sc, air_, {})),
        safety_(air_) {
    // The same traffic layer as `skylane run`: conflicts and events over every UAV in the air,
    // and circular avoidance of the others, external and LOST ones included (traffic_layer.hpp);
    // and the same safety monitor (zone and buffer intrusions, external UAVs included).
    sim_.add_hook(HookStage::kTraffic, traffic_.get());
    sim_.add_hook(HookStage::kSafety, &safety_);
    sim_.add_hook(HookStage::kMetrics, pub_.get());
    pub_->watch(&traffic_->tracker());
    pub_->watch_safety(&safety_);
    pub_->publish_zones(air_.spec());
    pub_->set_zones_in_force(static_cast<std::uint32_t>(air_.spec().zones.size()));
    rate_ = opt.realtime ? opt.rate : 0.0;
  }

  ServeSummary run();
  Simulation& sim() { return sim_; }
  TrafficLayer& traffic() { return *traffic_; }
  SafetyMonitor& safety() { return safety_; }
  // Ends the run: flights still airborne are aborted, open events and intrusions end now (the
  // intrusions' ends are published).
  void finish();
  double wall_s() const { return seconds_since(start_); }

 private:
  std::string check_and_apply(const Request& r, CommandLogEntry& log);
  std::string spawn(const Request& r, CommandLogEntry& log);
  std::string zone_add(const Request& r, CommandLogEntry& log);
  std::string zone_remove(const Request& r, CommandLogEntry& log);
  void replan_for_zone(const std::string& zone_id);
  bool replan_from(UavId id, const Eigen::Vector3d& pos_m, bool allow_escape);
  void set_route(UavId id, std::vector<Eigen::Vector3d> route, const std::string& planner,
                 double length_m = -1);
  void handle_telemetry();
  void update_status_extras();
  void pace();

  const Scenario& sc_;
  ServeOptions opt_;
  planner::Airspace air_;
  planner::LocalFrame frame_;
  Simulation sim_;
  std::unique_ptr<DdsPublisher> pub_;
  ServerPlanner planner_;
  std::unique_ptr<TrafficLayer> traffic_;
  SafetyMonitor safety_;
  std::vector<FlightInfo> flights_;               // by id
  std::map<std::uint32_t, UavId> telemetry_ids_;  // telemetry uav_id -> flight id
  ServeSummary summary_;
  bool paused_ = false;
  std::uint64_t step_budget_ = 0;  // ticks to step while paused
  bool shutdown_ = false;
  double rate_ = 1.0;  // 0: as fast as possible
  Clock::time_point start_ = Clock::now();
  Clock::time_point pace_wall0_ = Clock::now();
  double pace_sim0_ = 0;
  std::vector<Request> requests_;
  std::vector<wire::Telemetry> telemetry_;
};

std::string Server::spawn(const Request& r, CommandLogEntry& log) {
  const auto& area = air_.spec().area;
  auto inside = [&](const Eigen::Vector2d& p) {
    return p.x() >= area.min_e_m && p.x() <= area.max_e_m && p.y() >= area.min_n_m &&
           p.y() <= area.max_n_m;
  };
  if (!inside(r.origin_m)) return "spawn: origin is outside the scenario's area";
  if (!inside(r.destination_m)) return "spawn: destination is outside the scenario's area";
  const auto next = static_cast<UavId>(sim_.flight_count());
  if (r.uav_id != 0 && r.uav_id != next)
    return "spawn: uav_id " + std::to_string(r.uav_id) +
           " cannot be given (ids are assigned in order; the next one is " + std::to_string(next) +
           ", or 0 to let the server pick)";
  const int n_ech = static_cast<int>(air_.spec().echelons.size());
  if (n_ech == 0) return "spawn: the scenario has no echelons";
  if (r.echelon >= n_ech)
    return "spawn: echelon " + std::to_string(r.echelon) + " does not exist (the scenario has " +
           std::to_string(n_ech) + ")";
  const int echelon = r.echelon >= 0 ? r.echelon : static_cast<int>(next % n_ech);
  const double speed =
      r.speed_mps > 0 ? std::min(r.speed_mps, sim_.config().uav.max_speed_mps)
                      : 0.5 * (sc_.fleet.cruise_speed_min_mps + sc_.fleet.cruise_speed_max_mps);
  const double departure = std::max(r.departure_s, sim_.time_s());
  planner::Route route = planner_.plan(r.origin_m, r.destination_m, echelon, departure, speed);
  if (route.status != planner::PlanStatus::kOk)
    return std::string("spawn: no route (") + planner::to_string(route.status) +
           (route.detail.empty() ? "" : ": " + route.detail) + ")";
  FlightSpec f;
  f.waypoints_m = route.waypoints_m;
  f.departure_s = departure;
  f.cruise_speed_mps = speed;
  f.echelon = echelon;
  f.planned_length_m = route.length_m;
  f.external = r.external;
  const UavId id = sim_.add_flight(f);
  traffic_->set_cruise(id, speed);
  FlightInfo info;
  info.destination_m = r.destination_m;
  info.speed_mps = speed;
  info.echelon = echelon;
  info.external = r.external;
  info.server_route = r.external;
  flights_.resize(id + 1);
  flights_[id] = info;
  if (r.external) telemetry_ids_[id] = id;
  pub_->note_route(id, route.planner, route.length_m);
  pub_->publish_routes(sim_);
  log.uav_id = id;
  std::ostringstream d;
  d << "origin_m [" << r.origin_m.x() << ", " << r.origin_m.y() << "] destination_m ["
    << r.destination_m.x() << ", " << r.destination_m.y() << "] departure_s " << departure
    << " echelon " << echelon << " speed_mps " << speed << (r.external ? " external" : "");
  log.detail = d.str();
  return {};
}

int zone_index(const planner::Airspace& air, const std::string& id) {
  const auto& z = air.spec().zones;
  for (std::size_t i = 0; i < z.size(); ++i)
    if (z[i].id == id) return static_cast<int>(i);
  return -1;
}

std::string Server::zone_add(const Request& r, CommandLogEntry& log) {
  if (r.zone.id.empty()) return "zone-add: zone_id is empty";
  if (zone_index(air_, r.zone.id) >= 0)
    return "zone-add: zone id '" + r.zone.id + "' is already in use";
  auto added = air_.try_add_zone(r.zone);
  if (!added.ok()) return "zone-add: " + added.error();
  pub_->zone_added(r.zone, air_.spec().zone_buffer_m);
  pub_->set_zones_in_force(static_cast<std::uint32_t>(air_.spec().zones.size()));
  // UAVs already inside it are intrusions from now (published at once, even while paused).
  safety_.zones_changed(sim_.world(), sim_.time_s());
  pub_->publish_intrusions();
  log.detail = "zone " + r.zone.id + " (buffer " + std::to_string(air_.spec().zone_buffer_m) +
               " m, the scenario's)";
  replan_for_zone(r.zone.id);
  return {};
}

std::string Server::zone_remove(const Request& r, CommandLogEntry& log) {
  const int i = zone_index(air_, r.zone_id);
  if (i < 0) return "zone-remove: no zone with id '" + r.zone_id + "'";
  air_.remove_zone(i);
  safety_.zones_changed(sim_.world(), sim_.time_s());  // its intrusions end now
  pub_->publish_intrusions();
  pub_->zone_removed(r.zone_id);
  pub_->set_zones_in_force(static_cast<std::uint32_t>(air_.spec().zones.size()));
  log.detail = "zone " + r.zone_id;
  return {};
}

// Flight `id` flies `route` from the next tick boundary (a new revision is published then, with
// the planner's name and the route's Vincenty length, as for a spawned flight's first route);
// counted as a replan. length_m: that length when the caller has it (the planner's own route,
// unchanged), else < 0 and it is measured here.
//
// The engine measures the route again when it applies it (Simulation::measure: ENU length and the
// nominal time at the controller's speed limits, for the delay figures). The two passes are kept
// apart on purpose: one is WGS84 geodesy for the wire, the other the engine's own model, which
// only the engine knows; one pass would put geodesy into the step or the controller's limits
// into the server. Both are a few microseconds per replan.
void Server::set_route(UavId id, std::vector<Eigen::Vector3d> route, const std::string& planner,
                       double length_m) {
  if (length_m < 0) {
    planner::Route measured;
    measured.waypoints_m = route;
    planner::measure_route(frame_, measured);
    length_m = measured.length_m;
  }
  Command c;
  c.tick = sim_.tick();
  c.id = id;
  c.kind = CommandKind::kSetRoute;
  c.route = std::move(route);
  sim_.queue(std::move(c));
  pub_->note_route(id, planner, length_m);
  flights_[id].last_replan_s = sim_.time_s();
  ++summary_.replans;
}

// Replans flight `id` from pos_m to its destination. When the position is blocked (inside the
// zone or its buffer) and allow_escape, it first leaves by the shortest horizontal way out.
bool Server::replan_from(UavId id, const Eigen::Vector3d& pos_m, bool allow_escape) {
  FlightInfo& f = flights_[id];
  const double t = sim_.time_s();
  planner::Route last;
  const PlanFrom plan = [&](const Eigen::Vector2d& from) {
    last = planner_.plan(from, f.destination_m, f.echelon, t, f.speed_mps);
    return last;
  };
  std::vector<Eigen::Vector3d> wps = replan_waypoints(air_, pos_m, t, plan, allow_escape);
  if (wps.empty()) return false;
  set_route(id, std::move(wps), last.planner);
  return true;
}

void Server::replan_for_zone(const std::string& zone_id) {
  const double t = sim_.time_s();
  const World& w = sim_.world();
  const PointTest hits_zone = [&](const Eigen::Vector3d& p) {
    const planner::Occupant o = air_.occupant(p, t);
    return o.kind == planner::Occupant::Kind::kZone && o.id == zone_id;
  };
  const double step = std::max(0.25, air_.spec().resolution_m / 4);
  for (std::size_t s = 0; s < w.size(); ++s) {
    const UavId id = w.id[s];
    if (id >= flights_.size() || flights_[id].external) continue;
    if (remaining_path_enters(sim_.route(id), w.waypoint[s], w.pos_m[s], step, hits_zone) &&
        !replan_from(id, w.pos_m[s], true)) {
      // No way round: hold where it is (outside) rather than fly into the zone.
      sim_.queue(make_command(sim_.tick(), id, CommandKind::kHold));
    }
  }
  // Flights not yet departed whose route crosses it: planned again from their origin (they
  // would otherwise take off into it); none possible: aborted before departure, with the reason
  // logged.
  for (UavId id = 0; id < flights_.size() && id < sim_.flight_count(); ++id) {
    FlightInfo& f = flights_[id];
    if (f.external || sim_.phase(id) != Phase::kWaiting) continue;
    const std::vector<Eigen::Vector3d>& route = sim_.route(id);
    if (route.size() < 2 || !remaining_path_enters(route, 0, route.front(), step, hits_zone))
      continue;
    planner::Route r =
        planner_.plan(route.front().head<2>(), f.destination_m, f.echelon, t, f.speed_mps);
    if (r.status == planner::PlanStatus::kOk && r.waypoints_m.size() >= 2) {
      set_route(id, std::move(r.waypoints_m), r.planner, r.length_m);  // measured by the planner
    } else {
      spdlog::warn("zone {}: uav {} (not departed) has no route round it: {}; cancelled", zone_id,
                   id, r.detail);
      sim_.queue(make_command(sim_.tick(), id, CommandKind::kAbort));
    }
  }
}

std::string Server::check_and_apply(const Request& r, CommandLogEntry& log) {
  switch (r.kind) {
    case msg::CommandKind::kSpawn:
      return spawn(r, log);
    case msg::CommandKind::kCancel: {
      log.uav_id = r.uav_id;
      if (r.uav_id >= sim_.flight_count())
        return "cancel: unknown uav_id " + std::to_string(r.uav_id);
      const Phase p = sim_.phase(r.uav_id);
      if (is_final(p))
        return "cancel: uav " + std::to_string(r.uav_id) + " already " + std::string(to_string(p));
      sim_.queue(make_command(sim_.tick(), r.uav_id, CommandKind::kAbort));
      return {};
    }
    case msg::CommandKind::kZoneAdd:
      return zone_add(r, log);
    case msg::CommandKind::kZoneRemove:
      return zone_remove(r, log);
    case msg::CommandKind::kPause:
      if (paused_) return "pause: already paused";
      paused_ = true;
      step_budget_ = 0;
      return {};
    case msg::CommandKind::kResume:
      if (!paused_) return "resume: not paused";
      paused_ = false;
      pace_wall0_ = Clock::now();
      pace_sim0_ = sim_.time_s();
      return {};
    case msg::CommandKind::kStep:
      if (!paused_) return "step: the server is not paused";
      step_budget_ += r.step_ticks;
      log.detail = std::to_string(r.step_ticks) + " ticks";
      return {};
    case msg::CommandKind::kSetRate:
      rate_ = r.rate;
      pace_wall0_ = Clock::now();
      pace_sim0_ = sim_.time_s();
      log.detail = "rate " + std::to_string(r.rate);
      return {};
    case msg::CommandKind::kShutdown:
      shutdown_ = true;
      return {};
  }
  return "unknown command kind";
}

void Server::handle_telemetry() {
  pub_->link().poll_telemetry(telemetry_);
  const double t = sim_.time_s();
  for (const wire::Telemetry& x : telemetry_) {
    UavId id;
    auto it = telemetry_ids_.find(x.uav_id);
    if (it == telemetry_ids_.end()) {
      // A drone the server has not heard of: an external UAV, here from now on (a flood of
      // made-up ids is capped rather than allowed to grow the world without bound).
      if (telemetry_ids_.size() >= kMaxExternalUavs) {
        ++summary_.dropped_telemetry;
        continue;
      }
      FlightSpec f;
      f.waypoints_m = {x.pos_m, x.pos_m};
      f.departure_s = t;
      f.external = true;
      id = sim_.add_flight(f);
      flights_.resize(id + 1);
      flights_[id].external = true;
      telemetry_ids_[x.uav_id] = id;
    } else {
      id = it->second;
    }
    if (id >= flights_.size() || is_final(sim_.phase(id))) continue;
    FlightInfo& f = flights_[id];
    f.last_fix = Clock::now();
    f.has_fix = true;
    f.fix_pos_m = x.pos_m;
    f.fix_vel_mps = x.vel_mps;
    if (f.lost) {
      f.lost = false;
      pub_->set_lost(id, false);
    }
    if (f.server_route && sim_.phase(id) != Phase::kWaiting &&
        t - f.last_replan_s >= opt_.replan_interval_s &&
        polyline_distance(sim_.route(id), x.pos_m) > opt_.deviation_m)
      replan_from(id, x.pos_m, true);
  }
  // LOST: no fix for longer than the timeout (wall clock: telemetry is a real-world stream).
  for (UavId id = 0; id < flights_.size(); ++id) {
    FlightInfo& f = flights_[id];
    if (!f.external || !f.has_fix || f.lost) continue;
    if (std::chrono::duration<double>(Clock::now() - f.last_fix).count() <=
        opt_.telemetry_timeout_s)
      continue;
    f.lost = true;
    ++summary_.lost;
    pub_->set_lost(id, true);
    const Eigen::Vector3d where = f.fix_pos_m;
    // Kept as an obstacle where it was last seen (below: zero velocity, every tick).
    pub_->publish_event(msg::EventKind::kLost, id, 0xFFFFFFFFu, "", t, t, false, where);
  }
  // Every tick, each external UAV is put where its last fix says it is now: the fix moved on by
  // its velocity for the wall time since (the drone flies in real time whatever the sim's pace),
  // at most the telemetry timeout; a LOST one stays at its last position, still.
  const auto now = Clock::now();
  for (UavId id = 0; id < flights_.size(); ++id) {
    const FlightInfo& f = flights_[id];
    if (!f.external || !f.has_fix || !sim_.world().active(id)) continue;
    const double age_s =
        std::min(std::chrono::duration<double>(now - f.last_fix).count(), opt_.telemetry_timeout_s);
    const Eigen::Vector3d vel = f.lost ? Eigen::Vector3d::Zero() : f.fix_vel_mps;
    const Eigen::Vector3d pos = f.lost ? f.fix_pos_m : Eigen::Vector3d(f.fix_pos_m + age_s * vel);
    sim_.queue(make_command(sim_.tick(), id, CommandKind::kSetState, pos, vel));
  }
}

void Server::update_status_extras() {
  StatusExtras e;
  e.target_rate = rate_;
  e.paused = paused_;
  e.lost = summary_.lost;
  e.replans = summary_.replans;
  e.commands_accepted = summary_.accepted;
  e.commands_rejected = summary_.rejected;
  pub_->set_status_extras(e);
  const double wall = seconds_since(start_);
  pub_->set_measured_rate(wall, wall > 0 ? sim_.time_s() / wall : 0);
}

void Server::pace() {
  if (rate_ <= 0) {
    // As fast as possible, but an empty sky is not worth a busy core: idle ticks take 1 ms.
    if (sim_.airborne() == 0 && sim_.all_final())
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return;
  }
  const double due_s = (sim_.time_s() - pace_sim0_) / rate_;
  const double ahead_s = due_s - seconds_since(pace_wall0_);
  if (ahead_s > 0)
    std::this_thread::sleep_for(std::chrono::duration<double>(std::min(ahead_s, 0.5)));
}

ServeSummary Server::run() {
  start_ = pace_wall0_ = Clock::now();
  while (!shutdown_ && !(opt_.stop && opt_.stop->load())) {
    const std::int64_t tick = sim_.tick();
    std::uint32_t malformed = 0;
    pub_->link().poll_requests(requests_, &malformed, static_cast<std::uint64_t>(tick));
    summary_.rejected += malformed;
    for (const Request& r : requests_) {
      CommandLogEntry log;
      log.tick = tick;
      log.request_id = r.request_id;
      log.client = r.client;
      log.kind = msg::command_kind_name(r.kind);
      const std::string problem = check_and_apply(r, log);
      log.accepted = problem.empty();
      log.reason = log.accepted ? "accepted" : problem;
      pub_->link().reply(r, log.accepted, log.reason, log.uav_id, static_cast<std::uint64_t>(tick));
      (log.accepted ? summary_.accepted : summary_.rejected) += 1;
      if (log.accepted) summary_.commands.push_back(std::move(log));
    }
    handle_telemetry();
    update_status_extras();
    if (shutdown_) break;
    if (!paused_ || step_budget_ > 0) {
      if (paused_) --step_budget_;
      sim_.step();
      ++summary_.ticks;
      pace();
    } else {
      pub_->publish_status(sim_, seconds_since(start_), 0);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  update_status_extras();
  pub_->publish_status(sim_, seconds_since(start_), 0);
  summary_.shutdown = shutdown_;
  summary_.interrupted = !shutdown_;
  return summary_;
}

void Server::finish() {
  sim_.finish();
  traffic_->finish(sim_.time_s());
  safety_.finish(sim_.time_s());
  pub_->publish_intrusions();
}

}  // namespace

Result<ServeSummary> serve(const Scenario& scenario, const ServeOptions& options) {
  auto air = planner::Airspace::build(scenario.airspace);
  if (!air.ok()) return Error{"airspace: " + air.error()};
  wire::LinkOptions lo;
  lo.domain = options.domain;
  lo.interface = options.interface;
  lo.partition = options.partition;
  lo.server_endpoints = true;
  auto link = wire::Link::open(lo, scenario.airspace.origin);
  if (!link.ok()) return Error{"dds: " + link.error()};
  DdsPublisherOptions po;
  po.state_every_ticks = options.state_every_ticks;
  po.status_every_ticks = options.state_every_ticks;
  auto pub = std::make_unique<DdsPublisher>(std::move(*link), po);
  auto server = std::make_unique<Server>(scenario, options, std::move(*air), std::move(pub));
  ServeSummary summary = server->run();
  // The report: what the engine knows, plus the command log and the server's figures.
  Simulation& sim = server->sim();
  server->finish();
  RunOutcome outcome;
  outcome.ticks = summary.ticks;
  outcome.interrupted = summary.interrupted;
  outcome.finished = sim.all_final();
  outcome.wall_s = server->wall_s();
  RunReport report = make_report(sim, outcome, scenario.name, scenario.seed);
  const auto& counts = server->traffic().tracker().counters();
  report.conflicts = counts.conflicts;
  report.los = counts.los;
  report.severe_los = counts.severe_los;
  // Intrusions as `run` reports them (counts, and one event per UAV and zone episode; `b` is the
  // zone's index when the episode began).
  const SafetyMonitor& safety = server->safety();
  report.zone_intrusions = safety.zone_intrusions();
  report.buffer_intrusions = safety.buffer_intrusions();
  report.events.insert(report.events.end(), safety.events().begin(), safety.events().end());
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(to_json(report));
  nlohmann::ordered_json cmds = nlohmann::ordered_json::array();
  for (const CommandLogEntry& c : summary.commands)
    cmds.push_back({{"tick", c.tick},
                    {"request_id", c.request_id},
                    {"client", c.client},
                    {"kind", c.kind},
                    {"uav_id", c.uav_id},
                    {"detail", c.detail}});
  j["commands"] = std::move(cmds);
  j["serve"] = {{"shutdown", summary.shutdown},
                {"commands_accepted", summary.accepted},
                {"commands_rejected", summary.rejected},
                {"replans", summary.replans},
                {"lost", summary.lost},
                {"dropped_telemetry", summary.dropped_telemetry}};
  const std::filesystem::path file =
      options.report.empty() ? scenario.outputs.report : options.report;
  auto written = write_text_atomic(file, j.dump(2) + "\n");
  if (!written.ok()) return Error{written.error()};
  summary.report = *written;
  return summary;
}

}  // namespace skylane::sim
