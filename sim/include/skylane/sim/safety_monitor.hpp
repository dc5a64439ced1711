#pragma once
// The safety monitor: no-fly-zone intrusions, every tick, per UAV, with where and when. A TickHook
// of stage kSafety, installed by `skylane run` (run_pipeline.cpp) and `skylane serve`
// (server.cpp).
//
// A UAV is in a zone's volume when floor_m <= z <= ceiling_m and its horizontal distance to the
// raw polygon / circle is 0 (inside or on it); in its buffer when that distance is in
// (0, zone_buffer_m]; only while the zone is active at the tick's time (Airspace::zone_active).
// The two are counted apart (zone_intrusions, buffer_intrusions). One episode per UAV and kind,
// from the first tick it is seen inside to the first tick it is not (or the end of the run): the
// minimum distance, the zone, the position and phase at the onset. Building collisions are not
// this monitor's: the engine records them as collision events (Simulation::collisions()).
//
// Zones that change while running (serve's zone-add / zone-remove, Airspace::revision()): call
// zones_changed(world, t) right after the change. The zones are indexed again, episodes in a zone
// that is gone end at t, and every UAV is checked against the zones now in force at t, so a UAV
// already inside a zone when it is added has an intrusion starting at t (the add time, not the
// next tick's). A revision change seen in on_tick without that call is indexed there.
//
// Cost: a 50 m bucket grid over the area lists, per bucket, the zones whose buffered bounding box
// meets it, so a UAV far from every zone costs one lookup a tick; the exact distance is computed
// only in buckets that hold a zone. Deterministic: slot order within a tick, onset order across.
#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "skylane/sim/report.hpp"
#include "skylane/sim/simulation.hpp"

namespace skylane::planner {
class Airspace;
}

namespace skylane::sim {

enum class IntrusionKind : std::uint8_t { kZone = 0, kBuffer = 1 };

// One onset or end of an intrusion episode, in the order they happened (SafetyMonitor::changes()).
struct IntrusionChange {
  bool onset = true;          // true: the episode began; false: it ended
  std::uint64_t episode = 0;  // 0, 1, ... in onset order; the onset and end of one share it
  IntrusionKind kind = IntrusionKind::kZone;
  UavId uav = 0;
  int zone = -1;        // index into the airspace's zones at the onset
  std::string zone_id;  // the zone's id
  double start_s = 0;
  double end_s = -1;          // < 0 at the onset
  double min_distance_m = 0;  // horizontal distance to the raw zone: 0 in the volume (so far)
  Eigen::Vector3d where_m{0, 0, 0};  // ENU, at the onset
  Phase phase = Phase::kCruise;      // at the onset
};

class SafetyMonitor final : public TickHook {
 public:
  // `flights`: ids expected (more are added as they appear). The airspace must outlive this.
  explicit SafetyMonitor(const planner::Airspace& air, std::size_t flights = 0);

  void on_tick(const TickView& view, Simulation& sim) override;
  // The airspace's zones changed at t_s (see above); `world` holds the UAVs' positions at t_s.
  void zones_changed(const World& world, double t_s);
  // Ends every open episode at t_s (end of run) and sorts events() by (start, UAV).
  void finish(double t_s);

  std::uint64_t zone_intrusions() const { return count_[0]; }
  std::uint64_t buffer_intrusions() const { return count_[1]; }
  // Ended episodes as report events ("zone-intrusion" / "buffer-intrusion"; b = the zone index,
  // min_h_m = the minimum distance, phase_a and where_m at the onset); sorted once finish() ran.
  const std::vector<ReportEvent>& events() const { return events_; }
  // Every onset and end so far, in order (publishers keep a cursor into it).
  const std::vector<IntrusionChange>& changes() const { return changes_; }

 private:
  struct Episode {
    bool open = false;
    std::uint64_t seen = 0;  // scan serial of the last sighting
    std::uint64_t serial = 0;
    int zone = -1;
    std::string zone_id;
    double start_s = 0, min_d_m = 0;
    Eigen::Vector3d where_m{0, 0, 0};
    Phase phase = Phase::kCruise;
  };
  struct UavState {
    Episode ep[2];
  };
  struct OpenRef {
    UavId uav;
    int kind;
  };

  void index_zones();
  void scan(std::span<const UavId> ids, std::span<const Eigen::Vector3d> pos_m,
            std::span<const Phase> phase, double t_s);
  void observe(UavId id, int zone, IntrusionKind kind, double d, const Eigen::Vector3d& p, Phase ph,
               double t_s);
  void close(Episode& e, UavId id, int kind, double t_s);
  void log_change(const Episode& e, UavId id, int kind, bool onset, double end_s);

  const planner::Airspace& air_;
  std::uint64_t revision_ = 0;  // of the airspace when the zones were indexed
  double buffer_m_ = 20, bucket_m_ = 50, x0_ = 0, y0_ = 0;
  int nx_ = 1, ny_ = 1;
  std::vector<std::uint32_t> begin_;  // (buckets + 1) CSR into zones_
  std::vector<int> zones_;
  std::vector<UavState> state_;  // by id
  std::vector<OpenRef> open_;    // in opening order (deterministic)
  std::uint64_t serial_ = 0;
  std::uint64_t episodes_ = 0;
  std::uint64_t count_[2] = {0, 0};
  std::vector<ReportEvent> events_;
  std::vector<IntrusionChange> changes_;
};

}  // namespace skylane::sim
