#include "skylane/sim/box_overlaps.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <vector>

namespace skylane::sim {
namespace {

using Pair = BoxOverlaps::Pair;

// The oracle: every pair, closed intervals on all three axes.
std::vector<Pair> brute_force(const std::vector<Eigen::AlignedBox3d>& boxes) {
  std::vector<Pair> out;
  for (std::uint32_t i = 0; i < boxes.size(); ++i)
    for (std::uint32_t j = i + 1; j < boxes.size(); ++j) {
      bool ok = true;
      for (int d = 0; d < 3; ++d)
        ok = ok && boxes[i].min()[d] <= boxes[j].max()[d] && boxes[i].max()[d] >= boxes[j].min()[d];
      if (ok) out.emplace_back(i, j);
    }
  return out;
}

// Uniform in [0, 1) from the raw bits (no implementation-defined distribution).
double unit(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

// n swept-sphere-like boxes in a w x w x 30 m block, extents 1-3 m, a few long ones.
std::vector<Eigen::AlignedBox3d> random_boxes(std::size_t n, double w, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::AlignedBox3d> out;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d lo(w * unit(rng), w * unit(rng), 30 * unit(rng));
    Eigen::Vector3d ext(1 + 2 * unit(rng), 1 + 2 * unit(rng), 1 + 2 * unit(rng));
    if (i % 97 == 0) ext.y() = 60;  // spans many rows: the brute-force path
    out.emplace_back(lo, lo + ext);
  }
  return out;
}

TEST(BoxOverlaps, RandomBoxesGiveExactlyTheBruteForcePairs) {
  for (const double w : {30.0, 200.0}) {
    const auto boxes = random_boxes(1500, w, 7 + static_cast<std::uint64_t>(w));
    const auto want = brute_force(boxes);
    ASSERT_GT(want.size(), 50u);
    BoxOverlaps finder;
    const auto got = finder.find(boxes);
    EXPECT_EQ(std::vector<Pair>(got.begin(), got.end()), want) << "w " << w;
  }
}

// Many boxes in one column and row (3 m x 3 m), given in descending x: the insertion sort of the
// row gives up and sorts it outright; the pairs are still exactly brute force's.
TEST(BoxOverlaps, ACrowdedCellGivesTheBruteForcePairs) {
  std::mt19937_64 rng(5);
  std::vector<Eigen::AlignedBox3d> boxes;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d lo(3 - 3e-3 * i, 3 * unit(rng), 3 * unit(rng));
    boxes.emplace_back(lo, lo + Eigen::Vector3d(0.01, 0.1, 0.1) * (1 + unit(rng)));
  }
  const auto want = brute_force(boxes);
  ASSERT_GT(want.size(), 50u);
  BoxOverlaps finder;
  const auto got = finder.find(boxes);
  EXPECT_EQ(std::vector<Pair>(got.begin(), got.end()), want);
}

TEST(BoxOverlaps, SharesOfAPoolGiveTheSamePairs) {
  const auto boxes = random_boxes(9000, 400.0, 11);
  const auto want = brute_force(boxes);
  for (const int threads : {2, 3}) {
    traffic::WorkerPool pool(threads);
    BoxOverlaps finder;
    const auto got = finder.find(boxes, &pool);
    EXPECT_EQ(std::vector<Pair>(got.begin(), got.end()), want) << threads << " threads";
  }
}

TEST(BoxOverlaps, TouchingFacesAndRowBordersCount) {
  // Row height 4 m: boxes meeting exactly on a face, one straddling a row border, one crossing
  // three rows, and a pair sharing two rows (reported once).
  std::vector<Eigen::AlignedBox3d> boxes = {
      {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1)},
      {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(2, 1, 1)},             // touches 0 at x = 1
      {Eigen::Vector3d(0, 3.5, 0), Eigen::Vector3d(1, 4.5, 1)},         // rows 0 and 1
      {Eigen::Vector3d(0.5, 3.9, 0.5), Eigen::Vector3d(0.7, 11, 0.7)},  // rows 0-2, with 2
      {Eigen::Vector3d(5, 0, 0), Eigen::Vector3d(6, 1, 1)},             // alone
      {Eigen::Vector3d(0, 1.0001, 1.0001), Eigen::Vector3d(1, 2, 2)},   // clears 0 in y and z
  };
  BoxOverlaps finder;
  const auto got = finder.find(boxes);
  EXPECT_EQ(std::vector<Pair>(got.begin(), got.end()), (std::vector<Pair>{{0, 1}, {2, 3}}));
}

TEST(BoxOverlaps, FarApartBoxesUseTallerRowsAndStillMeet) {
  // 1,000 km apart in y: the row count is capped, the pairs stay exact.
  std::vector<Eigen::AlignedBox3d> boxes = {
      {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 1, 1)},
      {Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Vector3d(2, 2, 2)},
      {Eigen::Vector3d(0, 1e6, 0), Eigen::Vector3d(1, 1e6 + 1, 1)},
      {Eigen::Vector3d(0, 1e6 + 1, 1), Eigen::Vector3d(1, 1e6 + 2, 2)},
  };
  BoxOverlaps finder;
  const auto got = finder.find(boxes);
  EXPECT_EQ(std::vector<Pair>(got.begin(), got.end()), (std::vector<Pair>{{0, 1}, {2, 3}}));
  EXPECT_TRUE(finder.find(std::vector<Eigen::AlignedBox3d>(1, boxes[0])).empty());
}

}  // namespace
}  // namespace skylane::sim
