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

// Sorts a row's entries by low x (ties by box): an insertion sort, since the row comes nearly
// sorted (in column order), falling back to std::sort when the row turns out far from sorted
// (many boxes in one column: more than 8 moves per entry).
template <class Entry>
void sort_row(Entry* first, Entry* end) {
  const auto less = [](const Entry& x, const Entry& y) {
    return x.lo_x != y.lo_x ? x.lo_x < y.lo_x : x.box < y.box;
  };
  std::size_t moves = 0;
  const auto budget = static_cast<std::size_t>(8 * (end - first));
  for (Entry* i = first + 1; i < end; ++i) {
    if (!less(*i, *(i - 1))) continue;
    const Entry v = *i;
    Entry* j = i;
    for (; j != first && less(v, *(j - 1)); --j) *j = *(j - 1);
    *j = v;
    moves += static_cast<std::size_t>(i - j);
    if (moves > budget) {
      std::sort(first, end, less);
      return;
    }
  }
}

bool overlap(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b) {
  for (int d = 0; d < 3; ++d)
    if (a.min()[d] > b.max()[d] || a.max()[d] < b.min()[d]) return false;
  return true;
}

}  // namespace

std::uint32_t BoxOverlaps::prefix(std::size_t bins) {
  // Turns the shares' counts per bin into each share's first slot in each bin: bins in order,
  // within a bin the shares in order (a stable counting sort). Returns the total.
  std::uint32_t at = 0;
  for (std::size_t r = 0; r < bins; ++r)
    for (auto& cnt : counts_) {
      const std::uint32_t c = cnt[r];
      cnt[r] = at;
      at += c;
    }
  return at;
}

std::span<const BoxOverlaps::Pair> BoxOverlaps::find(std::span<const Eigen::AlignedBox3d> boxes,
                                                     traffic::WorkerPool* pool) {
  out_.clear();
  const std::size_t n = boxes.size();
  if (n < 2) return out_;
  const int parts =
      pool && n >= kMinShare * static_cast<std::size_t>(pool->size()) ? pool->size() : 1;
  const auto shares = static_cast<std::size_t>(parts);

  // The y range and the range of the low x (one pass; cheap next to the passes below).
  double y0 = boxes[0].min().y(), y1 = boxes[0].max().y();
  double x0 = boxes[0].min().x(), x1 = x0;
  for (const auto& b : boxes) {
    y0 = std::min(y0, b.min().y());
    y1 = std::max(y1, b.max().y());
    x0 = std::min(x0, b.min().x());
    x1 = std::max(x1, b.min().x());
  }
  // Rows of row_m_, unless the range would need more than max(1024, 4n) of them (boxes far
  // apart): then taller rows, so the counting sort stays O(n). The same for the columns of the
  // low x below.
  const std::size_t max_rows = std::max<std::size_t>(1024, 4 * n);
  const auto cut = [&](double lo, double hi) {
    double h = row_m_;
    if ((hi - lo) / h + 1 > static_cast<double>(max_rows))
      h = (hi - lo) / static_cast<double>(max_rows - 1);
    return std::pair{h, std::min(max_rows, static_cast<std::size_t>((hi - lo) / h) + 1)};
  };
  const auto [h, nrows] = cut(y0, y1);
  const auto [col_w, ncols] = cut(x0, x1);
  const auto last_row = static_cast<std::int32_t>(nrows - 1);
  const auto last_col = static_cast<std::int32_t>(ncols - 1);
  // Non-decreasing in y, so the row of the low y of two boxes' intersection lies in both boxes'
  // row ranges: each overlapping pair has exactly one home row that lists both.
  const auto row_of = [&](double y) {
    return std::clamp(static_cast<std::int32_t>((y - y0) / h), std::int32_t{0}, last_row);
  };
  const auto col_of = [&](double x) {
    return std::clamp(static_cast<std::int32_t>((x - x0) / col_w), std::int32_t{0}, last_col);
  };

  rows_.resize(n);
  order_.resize(n);
  counts_.resize(shares);
  big_.resize(shares);
  found_.resize(shares);
  // The boxes in order of their low x's column (a stable counting sort), so that each row below,
  // filled in this order, is sorted by low x up to the order within a column: an insertion sort
  // then finishes it in about linear time (a comparison sort of every row was a tenth of the
  // step's rest at 100,000 UAVs).
  run_shares(pool, parts, n, [&](int k, std::size_t b, std::size_t e) {
    auto& cnt = counts_[static_cast<std::size_t>(k)];
    cnt.assign(std::max(nrows, ncols), 0);
    for (std::size_t i = b; i < e; ++i) ++cnt[static_cast<std::size_t>(col_of(boxes[i].min().x()))];
  });
  prefix(ncols);
  run_shares(pool, parts, n, [&](int k, std::size_t b, std::size_t e) {
    auto& next = counts_[static_cast<std::size_t>(k)];
    for (std::size_t i = b; i < e; ++i)
      order_[next[static_cast<std::size_t>(col_of(boxes[i].min().x()))]++] =
          static_cast<std::uint32_t>(i);
  });

  // Rows of every box, and per share the entries per row (boxes of too many rows set apart).
  run_shares(pool, parts, n, [&](int k, std::size_t b, std::size_t e) {
    auto& cnt = counts_[static_cast<std::size_t>(k)];
    std::fill(cnt.begin(), cnt.begin() + static_cast<long>(nrows), 0);
    auto& big = big_[static_cast<std::size_t>(k)];
    big.clear();
    for (std::size_t p = b; p < e; ++p) {
      const std::uint32_t i = order_[p];
      const std::int32_t r0 = row_of(boxes[i].min().y()), r1 = row_of(boxes[i].max().y());
      rows_[i] = {r0, r1};
      if (r1 - r0 >= kMaxRowsPerBox) {
        big.push_back(i);
        continue;
      }
      for (std::int32_t r = r0; r <= r1; ++r) ++cnt[static_cast<std::size_t>(r)];
    }
  });
  // Each share's first slot in each row: rows in order, within a row the shares in order, so the
  // scatter below is a stable sort by row (of the column order).
  const std::uint32_t at = prefix(nrows);
  row_begin_.resize(nrows + 1);
  for (std::size_t r = 0; r < nrows; ++r) row_begin_[r] = counts_[0][r];
  row_begin_[nrows] = at;
  entries_.resize(at);
  run_shares(pool, parts, n, [&](int k, std::size_t b, std::size_t e) {
    auto& next = counts_[static_cast<std::size_t>(k)];
    for (std::size_t p = b; p < e; ++p) {
      const std::uint32_t i = order_[p];
      const auto [r0, r1] = rows_[i];
      if (r1 - r0 >= kMaxRowsPerBox) continue;
      for (std::int32_t r = r0; r <= r1; ++r)
        entries_[next[static_cast<std::size_t>(r)]++] = {boxes[i].min().x(), boxes[i].max().x(), i};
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
      sort_row(first, end);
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
