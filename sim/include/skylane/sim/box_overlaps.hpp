#pragma once
// Every overlapping pair of a set of axis-aligned boxes, near-linear in their number: the
// UAV-UAV broadphase of Dynamics (the boxes are the UAVs' swept boxes of one step).
//
// How: the y axis is cut into rows `row_m` high; each box is listed in every row its y-extent
// touches (a counting sort by row, stable, of the boxes in order of their low x's column: a
// first counting sort by columns `row_m` wide); each row, so nearly sorted by the boxes' low x,
// is finished by an insertion sort and swept along x. A pair that shares several rows is reported
// only in the row holding the low y of its intersection, so every overlapping pair comes out
// exactly once. A box spanning more than kMaxRowsPerBox rows (an absurd motion: a teleport, a huge
// radius) is tested against every other box instead. Boxes are closed: touching faces overlap (as
// Bullet's TestAabbAgainstAabb2).
//
// Cost: O(n) for the columns and rows plus the insertion sorts (the boxes sharing a row and a
// column: a few) and the x-sweep, whose work is the
// number of boxes within one box's x-extent in the same row (a few at city densities). With a
// pool, the passes run in contiguous shares of boxes or rows; the output is sorted, so it never
// depends on the thread count.
#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "skylane/traffic/worker_pool.hpp"

namespace skylane::sim {

class BoxOverlaps {
 public:
  using Pair = std::pair<std::uint32_t, std::uint32_t>;
  static constexpr int kMaxRowsPerBox = 8;

  // row_m > 0: the row height (m). About the largest common box extent in y works best: taller
  // rows put more boxes in each sweep, lower ones list each box in more rows.
  explicit BoxOverlaps(double row_m = 4.0) : row_m_(row_m) {}

  // Every pair (i, j), i < j, with boxes[i] and boxes[j] overlapping on all three axes, sorted,
  // each once. Boxes must be finite and not empty (min <= max). The span stays valid until the
  // next call.
  std::span<const Pair> find(std::span<const Eigen::AlignedBox3d> boxes,
                             traffic::WorkerPool* pool = nullptr);

 private:
  struct Entry {  // a box in a row: its x-extent, so the sweep reads a box only on an x-overlap
    double lo_x, hi_x;
    std::uint32_t box;
  };
  std::uint32_t prefix(std::size_t bins);
  double row_m_;
  // Scratch, reused by every call.
  std::vector<std::pair<std::int32_t, std::int32_t>> rows_;  // (n) first and last row of a box
  std::vector<std::uint32_t> order_;                         // (n) boxes by column of their low x
  std::vector<std::vector<std::uint32_t>> counts_;  // (shares x max(rows, columns)) per bin
  std::vector<std::uint32_t> row_begin_;            // (rows + 1) first entry of a row
  std::vector<Entry> entries_;                      // (entries) by row, then low x
  std::vector<std::vector<Pair>> found_;            // (shares) pairs per share
  std::vector<std::vector<std::uint32_t>> big_;     // (shares) boxes of too many rows
  std::vector<Pair> out_;
};

}  // namespace skylane::sim
