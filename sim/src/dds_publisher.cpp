// The simulation side of the publisher; dds_wire.cpp turns its structs into messages. The engine's
// Phase values 0..7 are the wire's msg::Phase values 0..7 (the IDL adds LOST and EXTERNAL).
#include "skylane/sim/dds_publisher.hpp"

#include <algorithm>
#include <cmath>

#include "dds_wire.hpp"
#include "skylane/sim/safety_monitor.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/traffic/event_tracker.hpp"

namespace skylane::sim {

struct DdsPublisher::Scratch {
  std::vector<wire::State> states;
  std::vector<traffic::PairEvent> events;
};

DdsPublisher::DdsPublisher(std::unique_ptr<wire::Link> link, DdsPublisherOptions options)
    : link_(std::move(link)), options_(options), scratch_(std::make_unique<Scratch>()) {
  options_.state_every_ticks = std::max(1, options_.state_every_ticks);
  options_.status_every_ticks = std::max(1, options_.status_every_ticks);
}

DdsPublisher::~DdsPublisher() = default;

void DdsPublisher::grow(std::size_t flights) {
  if (routes_.size() < flights) {
    routes_.resize(flights);
    lost_.resize(flights, 0);
  }
}

void DdsPublisher::note_route(UavId id, const std::string& planner, double length_m) {
  grow(id + 1);
  routes_[id].planner = planner;
  routes_[id].length_m = length_m;
}

void DdsPublisher::set_lost(UavId id, bool lost) {
  grow(id + 1);
  lost_[id] = lost ? 1 : 0;
}

std::uint32_t DdsPublisher::route_revision(UavId id) const {
  return id < routes_.size() ? routes_[id].revision : 0;
}

std::uint64_t DdsPublisher::error_count() const { return link_->error_count(); }
const std::string& DdsPublisher::last_error() const { return link_->last_error(); }

static std::uint8_t echelon_code(int echelon) {
  return echelon >= 0 && echelon < msg::kNoEchelon ? static_cast<std::uint8_t>(echelon)
                                                   : msg::kNoEchelon;
}

static msg::Phase wire_phase(Phase p) { return static_cast<msg::Phase>(p); }

void DdsPublisher::publish_routes(const Simulation& sim) {
  const std::size_t n = sim.flight_count();
  grow(n);
  const auto& records = sim.records();
  for (UavId id = 0; id < n; ++id) {
    const auto& route = sim.route(id);
    RouteSeen& seen = routes_[id];
    if (seen.published && seen.data == route.data() && seen.size == route.size()) continue;
    if (route.empty()) continue;
    // A replacement: the simulation moved a new buffer in (kSetRoute), so the pointer changed.
    if (seen.published) ++seen.revision;
    double length_m = seen.length_m;
    if (length_m < 0) {
      length_m = 0;
      for (std::size_t i = 1; i < route.size(); ++i) length_m += (route[i] - route[i - 1]).norm();
    }
    link_->publish_route(id, seen.revision, static_cast<std::uint64_t>(sim.tick()), sim.time_s(),
                         seen.planner.empty() ? std::string("replan") : seen.planner, length_m,
                         echelon_code(records[id].echelon), route);
    seen.data = route.data();
    seen.size = route.size();
    seen.published = true;
    seen.planner.clear();
    seen.length_m = -1;
    ++routes_published_;
  }
}

void DdsPublisher::publish_zones(const planner::AirspaceSpec& spec) {
  for (const auto& z : spec.zones) link_->publish_zone(z, spec.zone_buffer_m);
}
void DdsPublisher::zone_added(const planner::NoFlyZone& zone, double buffer_m) {
  link_->publish_zone(zone, buffer_m);
}
void DdsPublisher::zone_removed(const std::string& zone_id) { link_->remove_zone(zone_id); }

std::uint64_t DdsPublisher::publish_event(msg::EventKind kind, UavId a, std::uint32_t b,
                                          const std::string& other_id, double start_s, double end_s,
                                          bool ongoing, const Eigen::Vector3d& where_m,
                                          std::uint64_t event_id) {
  wire::Event e;
  e.event_id = event_id != 0 ? event_id : next_event_id_++;
  e.kind = kind;
  e.uav_a = a;
  e.uav_b = b;
  e.other_id = other_id;
  e.start_s = start_s;
  e.end_s = end_s;
  e.ongoing = ongoing;
  e.where_m = where_m;
  link_->publish_event(static_cast<std::uint64_t>(last_tick_), e);
  return e.event_id;
}

void DdsPublisher::publish_intrusions() {
  if (safety_ == nullptr) return;
  const auto& changes = safety_->changes();
  for (; safety_seen_ < changes.size(); ++safety_seen_) {
    const IntrusionChange& c = changes[safety_seen_];
    if (intrusion_event_.size() <= c.episode) intrusion_event_.resize(c.episode + 1, 0);
    std::uint64_t& id = intrusion_event_[c.episode];
    if (id == 0) id = next_event_id_++;
    wire::Event e;
    e.event_id = id;
    e.kind = msg::EventKind::kIntrusion;
    e.uav_a = c.uav;
    e.other_id = c.zone_id;
    e.start_s = c.start_s;
    e.end_s = c.onset ? -1 : c.end_s;
    e.ongoing = c.onset;
    // Horizontal distance to the raw zone (its floor-ceiling band holds the UAV): 0 in the volume.
    e.min_distance_m = e.min_horizontal_m = c.min_distance_m;
    e.where_m = c.where_m;
    link_->publish_event(static_cast<std::uint64_t>(last_tick_), e);
  }
}

void DdsPublisher::publish_tracker_events(std::int64_t tick) {
  const auto& c = tracker_->counters();
  const auto closed = tracker_->closed_events();
  const std::uint64_t onsets = c.conflicts + c.los;
  if (onsets == tracker_onsets_seen_ && closed.size() == tracker_closed_seen_) return;
  auto to_wire = [](const traffic::PairEvent& p, std::uint64_t id, bool ongoing) {
    wire::Event e;
    e.event_id = id;
    e.kind = p.kind == traffic::PairEventKind::kConflict ? msg::EventKind::kConflict
                                                         : msg::EventKind::kLossOfSeparation;
    e.uav_a = p.id_a;
    e.uav_b = p.id_b;
    e.start_s = p.start_s;
    e.end_s = ongoing ? -1 : p.end_s;
    e.ongoing = ongoing;
    auto fin = [](double v) { return std::isfinite(v) ? v : 0.0; };
    e.min_horizontal_m = fin(p.min_h_m);
    e.min_vertical_m = fin(p.min_v_m);
    e.min_distance_m = std::hypot(e.min_horizontal_m, e.min_vertical_m);
    return e;
  };
  auto key_of = [](const traffic::PairEvent& p) {
    return OpenKey{static_cast<int>(p.kind), p.id_a, p.id_b, p.start_s};
  };
  auto find = [&](const OpenKey& k) {
    return std::lower_bound(open_events_.begin(), open_events_.end(), k,
                            [](const auto& e, const OpenKey& key) { return e.first < key; });
  };
  if (onsets != tracker_onsets_seen_) {
    // New onsets: the tracker's full list (allocates; only on ticks where something began).
    scratch_->events = tracker_->events();
    for (const auto& p : scratch_->events) {
      const OpenKey k = key_of(p);
      auto it = find(k);
      if (it != open_events_.end() && it->first == k) continue;
      bool is_closed = false;
      for (std::size_t i = tracker_closed_seen_; i < closed.size() && !is_closed; ++i)
        is_closed = key_of(closed[i]) == k;
      if (is_closed) continue;  // published below as it closes
      // Only events not published yet and still open: onsets since the last call.
      const std::uint64_t id = next_event_id_++;
      open_events_.insert(it, {k, id});
      link_->publish_event(static_cast<std::uint64_t>(tick), to_wire(p, id, true));
    }
    tracker_onsets_seen_ = onsets;
  }
  for (std::size_t i = tracker_closed_seen_; i < closed.size(); ++i) {
    const OpenKey k = key_of(closed[i]);
    auto it = find(k);
    std::uint64_t id;
    if (it != open_events_.end() && it->first == k) {
      id = it->second;
      open_events_.erase(it);
    } else {
      id = next_event_id_++;
    }
    link_->publish_event(static_cast<std::uint64_t>(tick), to_wire(closed[i], id, false));
  }
  tracker_closed_seen_ = closed.size();
}

void DdsPublisher::publish_status(const Simulation& sim, double wall_s, double real_time_factor) {
  msg::StatusMsg s;
  s.tick = static_cast<std::uint64_t>(sim.tick());
  s.sim_time_s = sim.time_s();
  s.wall_time_s = wall_s;
  s.real_time_factor = real_time_factor;
  s.target_rate = extras_.target_rate;
  s.paused = extras_.paused;
  const World& w = sim.world();
  s.uavs_total = static_cast<std::uint32_t>(sim.flight_count());
  s.airborne = static_cast<std::uint32_t>(sim.airborne());
  for (const FlightRecord& r : sim.records()) {
    switch (r.phase) {
      case Phase::kWaiting:
        ++s.waiting;
        break;
      case Phase::kLanded:
        ++s.landed;
        break;
      case Phase::kAborted:
        ++s.aborted;
        break;
      case Phase::kCrashed:
        ++s.crashed;
        break;
      default:
        break;
    }
  }
  for (std::size_t i = 0; i < w.size(); ++i)
    if (w.flags[i] & kFlagExternal) ++s.external_uavs;
  s.lost = extras_.lost;
  if (tracker_) {
    s.conflicts = static_cast<std::uint32_t>(tracker_->counters().conflicts);
    s.losses_of_separation = static_cast<std::uint32_t>(tracker_->counters().los);
  }
  s.collisions = static_cast<std::uint32_t>(sim.collisions().size());
  s.intrusions =
      safety_
          ? static_cast<std::uint32_t>(safety_->zone_intrusions() + safety_->buffer_intrusions())
          : extras_.intrusions;
  s.replans = extras_.replans;
  s.zones = 0;
  s.commands_accepted = extras_.commands_accepted;
  s.commands_rejected = extras_.commands_rejected;
  s.zones = zones_in_force_;
  link_->publish_status(s);
}

void DdsPublisher::on_tick(const TickView& view, Simulation& sim) {
  last_tick_ = view.tick;
  last_t_s_ = view.t_s;
  publish_routes(sim);
  for (const CollisionEvent& c : view.collisions) {
    wire::Event e;
    e.event_id = next_event_id_++;
    e.kind = msg::EventKind::kCollision;
    e.uav_a = c.uav;
    if (c.kind == ContactKind::kUav)
      e.uav_b = c.other;
    else
      e.other_id = c.kind == ContactKind::kBuilding ? "building-" + std::to_string(c.other)
                                                    : std::string("ground");
    e.start_s = e.end_s = c.t_s;
    e.ongoing = false;
    e.where_m = c.where_m;
    link_->publish_event(static_cast<std::uint64_t>(view.tick), e);
  }
  if (tracker_) publish_tracker_events(view.tick);
  publish_intrusions();
  const World& w = sim.world();
  auto& out = scratch_->states;
  out.clear();
  // UAVs that left the air this tick: their final phase, once, where they ended.
  for (UavId id : prev_ids_) {
    if (w.active(id)) continue;
    const FlightRecord& r = sim.records()[id];
    wire::State m;
    m.id = id;
    m.pos_m = r.end_pos_m;
    m.echelon = echelon_code(r.echelon);
    m.phase = wire_phase(r.phase);
    m.waypoint_count = static_cast<std::uint32_t>(sim.route(id).size());
    m.waypoint_index = r.phase == Phase::kLanded ? m.waypoint_count : 0;
    out.push_back(m);
  }
  prev_ids_.assign(view.ids.begin(), view.ids.end());
  if (view.tick % options_.state_every_ticks == 0) {
    const std::size_t base = out.size();
    out.resize(base + view.ids.size());
    for (std::size_t s = 0; s < view.ids.size(); ++s) {
      wire::State& m = out[base + s];
      const UavId id = view.ids[s];
      m.id = id;
      m.pos_m = view.pos_m[s];
      m.vel_mps = view.vel_mps[s];
      m.roll_rate_rps =
          attitude(w, static_cast<std::uint32_t>(s), sim.config().dt_s, sim.config().gravity_mps2)
              .roll_rate_rps;
      m.echelon = echelon_code(view.echelon[s]);
      m.phase = wire_phase(view.phase[s]);
      if (w.flags[s] & kFlagExternal)
        m.phase = id < lost_.size() && lost_[id] ? msg::Phase::kLost : msg::Phase::kExternal;
      m.waypoint_index = view.waypoint[s];
      m.waypoint_count = static_cast<std::uint32_t>(sim.route(id).size());
    }
  }
  if (!out.empty()) link_->publish_states(static_cast<std::uint64_t>(view.tick), view.t_s, out);
  if (view.tick % options_.status_every_ticks == 0) publish_status(sim, wall_s_, rtf_);
}

Result<std::unique_ptr<DdsPublisher>> make_dds_publisher(const Scenario& scenario,
                                                         const planner::LocalFrame& frame,
                                                         int every_ticks,
                                                         const std::string& partition) {
  wire::LinkOptions lo;
  lo.domain = scenario.dds.domain;
  lo.interface = scenario.dds.interface;
  lo.partition = partition;
  lo.server_endpoints = false;
  auto link = wire::Link::open(lo, frame.origin());
  if (!link.ok()) return Error{link.error()};
  DdsPublisherOptions o;
  o.state_every_ticks = every_ticks;
  o.status_every_ticks = every_ticks;
  auto pub = std::make_unique<DdsPublisher>(std::move(*link), o);
  pub->publish_zones(scenario.airspace);
  pub->set_zones_in_force(static_cast<std::uint32_t>(scenario.airspace.zones.size()));
  return pub;
}

}  // namespace skylane::sim
