#include "skylane/sim/box_overlaps.hpp"

#include <algorithm>
#include <cmath>

namespace skylane::sim {

namespace {

// Boxes per share of the parallel passes (below it the hand-over costs more than it saves).
constexpr std::size_t kMinShare = 2048;

// f(k, begin, end) for the `parts` contiguous shares of [0, n), on the pool when parts > 1.
template <class F>
void run_shares(traffic::WorkerPool* pool, int parts, std::size_t n, F&& f) {
  if (parts < 2) {
    f(0, std::size_t{0}, n);
    return;
  }
  const auto p = static_cast<std::size_t>(parts);
  pool->run([&](int k) {
    const auto i = static_cast<std::size_t>(k);
    f(k, n * i / p, n * (i + 1) / p);
  });
}

bool overlap(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b) {
  for (int d = 0; d < 3; ++d)
    if (a.min()[d] > b.max()[d] || a.max()[d] < b.min()[d]) return false;
  return true;
}

}  // namespace

std::span<const BoxOverlaps::Pair> BoxOverlaps::find(std::span<const Eigen::AlignedBox3d> boxes,
                                                     traffic::WorkerPool* pool) {
  out_.clear();
  const std::size_t n = boxes.size();
  if (n < 2) return out_;
  const int parts =
      pool && n >= kMinShare * static_cast<std::size_t>(pool->size()) ? pool->size() : 1;
  const auto shares = static_cast<std::size_t>(parts);

  // The y range (one pass; a min/max is cheap next to the passes below).
  double y0 = boxes[0].min().y(), y1 = boxes[0].max().y();
  for (const auto& b : boxes) {
    y0 = std::min(y0, b.min().y());
    y1 = std::max(y1, b.max().y());
  }
  // Rows of row_m_, unless the range would need more than max(1024, 4n) of them (boxes far
  // apart): then taller rows, so the counting sort stays O(n).
  const std::size_t max_rows = std::max<std::size_t>(1024, 4 * n);
  double h = row_m_;
  if ((y1 - y0) / h + 1 > static_cast<double>(max_rows))
    h = (y1 - y0) / static_cast<double>(max_rows - 1);
  const auto nrows = std::min(max_rows, static_cast<std::size_t>((y1 - y0) / h) + 1);
  const auto last_row = static_cast<std::int32_t>(nrows - 1);
  // Non-decreasing in y, so the row of the low y of two boxes' intersection lies in both boxes'
  // row ranges: each overlapping pair has exactly one home row that lists both.
  const auto row_of = [&](double y) {
    return std::clamp(static_cast<std::int32_t>((y - y0) / h), std::int32_t{0}, last_row);
  };

  // Rows of every box, and per share the entries per row (boxes of too many rows set apart).
  rows_.resize(n);
  counts_.resize(shares);
  big_.resize(shares);
  found_.resize(shares);
  run_shares(pool, parts, n, [&](int k, std::size_t b, std::size_t e) {
    auto& cnt = counts_[static_cast<std::size_t>(k)];
    cnt.assign(nrows, 0);
    auto& big = big_[static_cast<std::size_t>(k)];
    big.clear();
    for (std::size_t i = b; i < e; ++i) {
      const std::int32_t r0 = row_of(boxes[i].min().y()), r1 = row_of(boxes[i].max().y());
      rows_[i] = {r0, r1};
      if (r1 - r0 >= kMaxRowsPerBox) {
        big.push_back(static_cast<std::uint32_t>(i));
        continue;
      }
      for (std::int32_t r = r0; r <= r1; ++r) ++cnt[static_cast<std::size_t>(r)];
    }
  });
  // Each share's first slot in each row: rows in order, within a row the shares in order, so the
  // scatter below is a stable sort by row.
  row_begin_.resize(nrows + 1);
  std::uint32_t at = 0;
  for (std::size_t r = 0; r < nrows; ++r) {
    row_begin_[r] = at;
    for (auto& cnt : counts_) {
      const std::uint32_t c = cnt[r];
      cnt[r] = at;
      at += c;
    }
  }
  row_begin_[nrows] = at;
  entries_.resize(at);
  run_shares(pool, parts, n, [&](int k, std::size_t b, std::size_t e) {
    auto& next = counts_[static_cast<std::size_t>(k)];
    for (std::size_t i = b; i < e; ++i) {
      const auto [r0, r1] = rows_[i];
      if (r1 - r0 >= kMaxRowsPerBox) continue;
      for (std::int32_t r = r0; r <= r1; ++r)
        entries_[next[static_cast<std::size_t>(r)]++] = {boxes[i].min().x(), boxes[i].max().x(),
                                                         static_cast<std::uint32_t>(i)};
    }
  });

  // Per row: sort by low x (ties by box), sweep. The rows are shared out by entries (a share
  // takes the rows that start in its range of entries), so a dense row does not stall one share.
  run_shares(pool, parts, at, [&](int k, std::size_t b, std::size_t e) {
    auto& found = found_[static_cast<std::size_t>(k)];
    found.clear();
    auto r = static_cast<std::size_t>(
        std::lower_bound(row_begin_.begin(), row_begin_.end() - 1, static_cast<std::uint32_t>(b)) -
        row_begin_.begin());
    for (; r < nrows && row_begin_[r] < e; ++r) {
      Entry* first = entries_.data() + row_begin_[r];
      Entry* end = entries_.data() + row_begin_[r + 1];
      if (end - first < 2) continue;
      std::sort(first, end, [](const Entry& x, const Entry& y) {
        return x.lo_x != y.lo_x ? x.lo_x < y.lo_x : x.box < y.box;
      });
      for (Entry* a = first; a != end; ++a) {
        for (Entry* c = a + 1; c != end && c->lo_x <= a->hi_x; ++c) {
          const Eigen::AlignedBox3d& ba = boxes[a->box];
          const Eigen::AlignedBox3d& bc = boxes[c->box];
          if (ba.min().y() > bc.max().y() || ba.max().y() < bc.min().y() ||
              ba.min().z() > bc.max().z() || ba.max().z() < bc.min().z())
            continue;
          if (static_cast<std::size_t>(row_of(std::max(ba.min().y(), bc.min().y()))) != r)
            continue;  // reported in its home row
          found.emplace_back(std::min(a->box, c->box), std::max(a->box, c->box));
        }
      }
    }
  });
  for (const auto& f : found_) out_.insert(out_.end(), f.begin(), f.end());

  // Boxes of too many rows, against every other box (a pair of two such boxes from the lower).
  for (const auto& big : big_)
    for (const std::uint32_t g : big)
      for (std::uint32_t i = 0; i < n; ++i) {
        if (i == g) continue;
        if (rows_[i].second - rows_[i].first >= kMaxRowsPerBox && i < g) continue;
        if (overlap(boxes[g], boxes[i])) out_.emplace_back(std::min(g, i), std::max(g, i));
      }
  std::sort(out_.begin(), out_.end());
  return out_;
}

}  // namespace skylane::sim
