// A zone switching on ahead of an airborne UAV: without the watch the UAV flies into it once it
// is open; with it the UAV is replanned round it before it opens and never comes within the
// zone's buffer, and a UAV already inside when its zone opens leaves by the shortest way out.
#include "skylane/sim/zone_watch.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

namespace skylane::sim {
namespace {

planner::Airspace airspace(double opens_s) {
  planner::AirspaceSpec spec;
  spec.area = {-600, -300, 600, 300, 100};
  spec.echelons = {{60, 72}};
  spec.zone_buffer_m = 20;
  planner::NoFlyZone z;
  z.id = "pop-up";
  z.polygon.outer = {{-50, -50}, {50, -50}, {50, 50}, {-50, 50}};
  z.active = planner::TimeWindow{opens_s};
  spec.zones.push_back(z);
  auto a = planner::Airspace::build(spec);
  EXPECT_TRUE(a.ok()) << a.error();
  return std::move(*a);
}

// Distance (m) from p to the zone's square footprint, 0 inside; and the worst one seen after the
// zone opened.
class ZoneProbe final : public TickHook {
 public:
  explicit ZoneProbe(double opens_s) : opens_s_(opens_s) {}
  void on_tick(const TickView& v, Simulation&) override {
    for (std::size_t s = 0; s < v.ids.size(); ++s) {
      const Eigen::Vector3d& p = v.pos_m[s];
      const double dx = std::max(0.0, std::abs(p.x()) - 50),
                   dy = std::max(0.0, std::abs(p.y()) - 50);
      const double d = std::hypot(dx, dy);
      if (v.t_s >= opens_s_) {
        min_after_m = std::min(min_after_m, d);
        if (d > 0 && inside_until_s < 0 && was_inside) inside_until_s = v.t_s;
        if (d == 0) was_inside = true;
      }
    }
  }
  double min_after_m = 1e9;
  bool was_inside = false;
  double inside_until_s = -1;

 private:
  double opens_s_;
};

struct Outcome {
  ZoneProbe probe;
  Phase phase;
  std::uint64_t replans;
};

Outcome fly(double opens_s, bool watch, double lead_s) {
  const planner::Airspace air = airspace(opens_s);
  SimConfig cfg;
  cfg.area = air.spec().area;
  Simulation sim(cfg, {});
  // Straight across the zone's footprint at 66 m, 10 m/s: over it from about t = 48 s.
  sim.add_flight({{{-400, 0, 0}, {-400, 0, 66}, {400, 0, 66}, {400, 0, 0}}, 0, 10, 0});
  ZoneWatchConfig zc;
  zc.lead_s = lead_s;
  zc.planner = "lining-smoothed";
  ZoneWatch zw(air, nullptr, {WatchedFlight{{400, 0}, 0, 10}}, zc);
  if (watch) sim.add_hook(HookStage::kTraffic, &zw);
  Outcome out{ZoneProbe(opens_s), Phase::kWaiting, 0};
  sim.add_hook(HookStage::kSafety, &out.probe);
  sim.run(400);
  out.phase = sim.phase(0);
  out.replans = zw.replans();
  return out;
}

TEST(ZoneWatch, WithoutTheWatchTheUavFliesIntoAZoneThatOpensAhead) {
  const Outcome o = fly(30, false, 30);
  EXPECT_EQ(o.probe.min_after_m, 0.0);  // inside the open zone
}

TEST(ZoneWatch, ReplansAheadOfTheOpeningSoTheUavNeverEntersTheBuffer) {
  const Outcome o = fly(30, true, 30);
  EXPECT_EQ(o.replans, 1u);
  EXPECT_GT(o.probe.min_after_m, 20.0);  // outside the 20 m buffer all the time it is open
  EXPECT_EQ(o.phase, Phase::kLanded);
}

TEST(ZoneWatch, AUavInsideWhenItsZoneOpensLeavesByTheShortestWayOut) {
  // Opens at 52 s with no lead: the UAV is then about 25 m into the 100 m square, nearer its
  // north and south sides (50 m) than its west side (~25 m behind it); the shortest way out is
  // back west, about 25 m + the 20 m buffer: out of the zone within ~8 s at 10 m/s.
  const Outcome o = fly(52, true, 0);
  EXPECT_EQ(o.replans, 1u);
  EXPECT_TRUE(o.probe.was_inside);
  ASSERT_GT(o.probe.inside_until_s, 0);
  EXPECT_LT(o.probe.inside_until_s, 52 + 10.0);
  EXPECT_EQ(o.phase, Phase::kLanded);
}

}  // namespace
}  // namespace skylane::sim
