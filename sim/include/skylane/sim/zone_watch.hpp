#pragma once
// Flights round zones whose time window opens during a run (`skylane run`): a kTraffic hook that,
// lead_s before a zone switches on, replans every airborne flight whose remaining path (from
// where it is through its waypoints not reached yet) comes within the zone's buffer, so the UAV
// is never inside the zone when it opens. A UAV already there leaves by the shortest horizontal
// way out (replan_waypoints); a UAV avoiding or holding is released onto its new route. Replans go
// round every zone of the scenario first (the all-zones airspace, when given), then round the zones
// active at the switch time; no route at all: the UAV holds where it is (outside the zone's volume,
// which is not active yet) and is counted.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/route_planner.hpp"
#include "skylane/sim/simulation.hpp"

namespace skylane::sim {

struct ZoneWatchConfig {
  double lead_s = 30.0;  // replan this long before a zone opens (s, >= 0)
  std::string planner = "lining-smoothed";
  planner::RoutePlannerOptions options;
};

// What a replan needs to know of a flight (indexed by id).
struct WatchedFlight {
  Eigen::Vector2d destination_m{0, 0};  // ENU, on the ground
  int echelon = 0;
  double cruise_speed_mps = 10;
};

class ZoneWatch final : public TickHook {
 public:
  // air: the scenario's airspace (zones with their windows); all_zones: the same with every zone
  // always active, or null. Both must outlive the hook.
  ZoneWatch(const planner::Airspace& air, const planner::Airspace* all_zones,
            std::vector<WatchedFlight> flights, ZoneWatchConfig config);
  ~ZoneWatch() override;

  void on_tick(const TickView& view, Simulation& sim) override;

  std::uint64_t replans() const { return replans_; }
  std::uint64_t holds() const { return holds_; }  // flights with no way round: held

  // Is p (ENU, m) inside zone `zone`'s buffered volume (horizontal distance to the zone <= the
  // airspace's zone_buffer_m, floor <= z <= ceiling), whatever its window?
  bool near_zone(int zone, const Eigen::Vector3d& p_m) const;

 private:
  void zone_opens(int zone, double t_open_s, const TickView& v, Simulation& sim);

  const planner::Airspace& air_;
  const planner::Airspace* all_;
  std::vector<WatchedFlight> flights_;
  ZoneWatchConfig config_;
  std::vector<std::pair<double, int>> openings_;  // (start_s, zone), ascending; consumed in order
  std::size_t next_ = 0;
  std::unique_ptr<planner::RoutePlanner> rp_, rp_all_;
  std::uint64_t replans_ = 0, holds_ = 0;
};

}  // namespace skylane::sim
