#include "skylane/sim/conflict_stage.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace skylane::sim {
namespace {

// Random traffic in a 600 m square moved straight for a few ticks: the stage's conflicts and
// events must be the brute-force all-pairs detector's, merged by a tracker of its own (the
// independent oracle), on one thread and on a shared pool of two.
struct Traffic {
  std::vector<UavId> ids;
  std::vector<Eigen::Vector3d> pos, vel;
  std::vector<Phase> phase;
  explicit Traffic(std::size_t n) {
    std::mt19937_64 rng(7);
    auto u = [&](double lo, double hi) {
      return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
    };
    for (std::size_t i = 0; i < n; ++i) {
      ids.push_back(static_cast<UavId>(3 * i + 1));
      pos.emplace_back(u(0, 600), u(0, 600), u(30, 60));
      vel.emplace_back(u(-15, 15), u(-15, 15), u(-1, 1));
      phase.push_back(i % 3 ? Phase::kCruise : Phase::kAvoiding);
    }
  }
  TickView view(std::int64_t tick) const {
    TickView v;
    v.tick = tick;
    v.t_s = 0.1 * static_cast<double>(tick + 1);
    v.dt_s = 0.1;
    v.ids = ids;
    v.pos_m = pos;
    v.vel_mps = vel;
    v.phase = phase;
    return v;
  }
  void move() {
    for (std::size_t i = 0; i < pos.size(); ++i) pos[i] += 0.1 * vel[i];
  }
};

TEST(ConflictStage, MatchesBruteForceDetectionAndItsEventsOnAnyPool) {
  traffic::SeparationSpec sep;
  traffic::WorkerPool two(2);
  for (traffic::WorkerPool* pool : {static_cast<traffic::WorkerPool*>(nullptr), &two}) {
    Traffic t(400);
    ConflictStage stage(sep, 1, pool);
    traffic::BruteForceConflictDetector brute(sep);
    traffic::EventTracker oracle(sep);
    std::size_t seen = 0;
    for (std::int64_t tick = 0; tick < 30; ++tick) {
      const TickView v = t.view(tick);
      const auto got = stage.run(v);
      const auto want = brute.detect({v.pos_m, v.vel_mps, v.ids, {}});
      ASSERT_EQ(got.size(), want.size());
      for (std::size_t k = 0; k < got.size(); ++k) {
        EXPECT_EQ(got[k].slot_a, want[k].slot_a);
        EXPECT_EQ(got[k].slot_b, want[k].slot_b);
        EXPECT_EQ(got[k].id_a, want[k].id_a);
        EXPECT_EQ(got[k].id_b, want[k].id_b);
      }
      std::vector<std::uint8_t> codes(t.phase.size());
      for (std::size_t s = 0; s < codes.size(); ++s)
        codes[s] = static_cast<std::uint8_t>(t.phase[s]);
      oracle.update(v.t_s, want, codes);
      seen += want.size();
      t.move();
    }
    ASSERT_GT(seen, 0u);
    EXPECT_EQ(stage.tracker().counters().conflicts, oracle.counters().conflicts);
    EXPECT_EQ(stage.tracker().counters().los, oracle.counters().los);
    const auto a = stage.tracker().events(), b = oracle.events();
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t k = 0; k < a.size(); ++k) {
      EXPECT_EQ(a[k].id_a, b[k].id_a);
      EXPECT_EQ(a[k].id_b, b[k].id_b);
      EXPECT_EQ(a[k].start_s, b[k].start_s);
      EXPECT_EQ(a[k].phase_a, b[k].phase_a);
      EXPECT_EQ(a[k].phase_b, b[k].phase_b);
    }
  }
}

}  // namespace
}  // namespace skylane::sim
