#pragma once
// Publishes a running simulation over DDS: a TickHook of stage kMetrics.
//   - skylane/uav_state: every airborne UAV every `state_every_ticks` ticks (one batch, one flush),
//     and one last sample of a UAV at the tick it leaves the air (LANDED, ABORTED, CRASHED);
//   - skylane/route: a flight's route when it is first seen and on every replacement (kSetRoute;
//     detected by the route buffer changing, so any hook's replan is published), revision + 1;
//   - skylane/event: collisions as they happen; conflicts and LoS from an EventTracker (watch())
//     at onset and at clearance; zone and buffer intrusions from a SafetyMonitor (watch_safety())
//     at onset and at their end (kind INTRUSION, other_id the zone's id, min_horizontal_m the
//     distance to the raw zone: 0 in its volume, > 0 in its buffer); LOST through publish_event();
//   - skylane/zone: the zones in force (publish_zones / zone_added / zone_removed);
//   - skylane/status: every `status_every_ticks` ticks.
// Per tick the cost is one pass over the slots (states) and one over the flights (route buffer
// pointers); message buffers are reused. DDS failures are counted, never thrown.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/planner/local_frame.hpp"
#include "skylane/planner/result.hpp"
#include "skylane/sim/messages.hpp"
#include "skylane/sim/simulation.hpp"

namespace skylane::traffic {
class EventTracker;
}

namespace skylane::sim {

class SafetyMonitor;
struct Scenario;
namespace wire {
class Link;
}

struct DdsPublisherOptions {
  int state_every_ticks = 1;   // >= 1
  int status_every_ticks = 1;  // >= 1
};

// Figures of the status message the publisher cannot see in the simulation itself.
struct StatusExtras {
  double target_rate = 0;  // requested real-time factor, 0 = as fast as possible
  bool paused = false;
  std::uint32_t lost = 0;
  std::uint32_t intrusions = 0;
  std::uint32_t replans = 0;
  std::uint32_t commands_accepted = 0;
  std::uint32_t commands_rejected = 0;
};

class DdsPublisher : public TickHook {
 public:
  DdsPublisher(std::unique_ptr<wire::Link> link, DdsPublisherOptions options);
  ~DdsPublisher() override;

  void on_tick(const TickView& view, Simulation& sim) override;

  // The planner name and length carried by the next route published for `id` (its next
  // revision); without a note the route goes out as planner "replan" with its ENU length.
  void note_route(UavId id, const std::string& planner, double length_m);
  // Publishes the routes that changed since the last tick now (normally done in on_tick).
  void publish_routes(const Simulation& sim);
  // Conflict and LoS events of this tracker are published as they open and close.
  void watch(const traffic::EventTracker* tracker) { tracker_ = tracker; }
  // Intrusions of this monitor are published as they begin and end (in on_tick, or now by
  // publish_intrusions()); the status' `intrusions` is then its zone + buffer count.
  void watch_safety(const SafetyMonitor* monitor) { safety_ = monitor; }
  void publish_intrusions();
  // Every zone of the spec (with its buffer), e.g. at start.
  void publish_zones(const planner::AirspaceSpec& spec);
  void zone_added(const planner::NoFlyZone& zone, double buffer_m);
  void zone_removed(const std::string& zone_id);
  // An event from outside the engine (intrusion, lost); returns its event id. `ongoing` events
  // are updated by calling again with the same id (`event_id` != 0).
  std::uint64_t publish_event(msg::EventKind kind, UavId a, std::uint32_t b,
                              const std::string& other_id, double start_s, double end_s,
                              bool ongoing, const Eigen::Vector3d& where_m,
                              std::uint64_t event_id = 0);
  // Phase shown for an external UAV (EXTERNAL, or LOST once its telemetry timed out).
  void set_lost(UavId id, bool lost);
  void set_status_extras(const StatusExtras& extras) { extras_ = extras; }
  void set_zones_in_force(std::uint32_t n) { zones_in_force_ = n; }
  // Status now (also done every status_every_ticks in on_tick); wall_s and real-time factor as
  // measured by the caller.
  void publish_status(const Simulation& sim, double wall_s, double real_time_factor);
  void set_measured_rate(double wall_s, double real_time_factor) {
    wall_s_ = wall_s;
    rtf_ = real_time_factor;
  }

  std::uint32_t route_revision(UavId id) const;  // last published revision (0 if none)
  std::uint64_t routes_published() const { return routes_published_; }
  std::uint64_t error_count() const;
  const std::string& last_error() const;
  wire::Link& link() { return *link_; }

 private:
  struct RouteSeen {
    const Eigen::Vector3d* data = nullptr;
    std::size_t size = 0;
    std::uint32_t revision = 0;
    bool published = false;
    std::string planner;
    double length_m = -1;
  };
  void publish_tracker_events(std::int64_t tick);
  void grow(std::size_t flights);

  std::unique_ptr<wire::Link> link_;
  DdsPublisherOptions options_;
  const traffic::EventTracker* tracker_ = nullptr;
  const SafetyMonitor* safety_ = nullptr;
  std::size_t safety_seen_ = 0;                 // changes() already published
  std::vector<std::uint64_t> intrusion_event_;  // by episode: its event id
  std::vector<RouteSeen> routes_;               // by id
  std::vector<std::uint8_t> lost_;              // by id
  std::vector<UavId> prev_ids_;  // airborne at the last tick: a final state when they leave
  std::uint64_t routes_published_ = 0;
  std::uint64_t next_event_id_ = 1;
  // Tracker bookkeeping: closed events already published, and ids of the open ones by
  // (kind, a, b, start time) in an ordered map.
  std::size_t tracker_closed_seen_ = 0;
  std::uint64_t tracker_onsets_seen_ = 0;
  struct OpenKey {
    int kind;
    std::uint32_t a, b;
    double start_s;
    auto operator<=>(const OpenKey&) const = default;
  };
  std::vector<std::pair<OpenKey, std::uint64_t>> open_events_;  // sorted by key
  StatusExtras extras_;
  double wall_s_ = 0, rtf_ = 0;
  std::uint32_t zones_in_force_ = 0;
  std::int64_t last_tick_ = 0;
  double last_t_s_ = 0;
  // Scratch, reused every tick.
  struct Scratch;
  std::unique_ptr<Scratch> scratch_;
};

// What `skylane run` calls when RunOptions.dds is set: a publishing-only bridge on the scenario's
// domain and interface (loopback by default), states every `every_ticks` ticks, status every
// `every_ticks`; the scenario's zones published at once. Errors name the DDS call that failed.
Result<std::unique_ptr<DdsPublisher>> make_dds_publisher(const Scenario& scenario,
                                                         const planner::LocalFrame& frame,
                                                         int every_ticks,
                                                         const std::string& partition = "");

}  // namespace skylane::sim
