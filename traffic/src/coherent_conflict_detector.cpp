#include "skylane/traffic/coherent_conflict_detector.hpp"

#include <algorithm>
#include <cmath>

#include "narrow_phase.hpp"

namespace skylane::traffic {

using namespace detail;

namespace {

// Rounding margins of the inflated test (far above the double rounding of positions of a few
// km, far below any skin): the zone grows by kMargin_m more than the two skins, and the stored
// window by kTimeMargin_s.
constexpr double kMargin_m = 0.01;
constexpr double kTimeMargin_s = 0.5;

CoherentOptions checked(CoherentOptions o) {
  if (!(o.skin_m > 0)) o.skin_m = 2.0;
  if (!(o.rebuild_s > 0)) o.rebuild_s = 2.0;
  if (!(o.repair_fraction >= 0)) o.repair_fraction = 0.125;
  o.max_skin_m = std::max(o.max_skin_m, o.skin_m);
  return o;
}

// The zone and look-ahead of the rebuilds: a pair is a candidate when its stored trajectories
// come within this zone during the stored window.
SeparationSpec inflated(SeparationSpec s, const CoherentOptions& o) {
  s.rpz_m += 2 * o.skin_m + kMargin_m;
  s.hpz_m += 2 * o.skin_m + kMargin_m;
  s.lookahead_s = std::max(0.0, s.lookahead_s) + o.rebuild_s + kTimeMargin_s;
  return s;
}

// Outward slack of the float boxes (as GridConflictDetector's).
double slack(double x) { return 1e-3 + 1e-6 * std::abs(x); }

inline std::uint32_t bin(float x, float inv_cell, std::size_t count) {
  const float f = std::floor(x * inv_cell);
  if (!(f > 0)) return 0;
  const float top = static_cast<float>(count - 1);
  return static_cast<std::uint32_t>(f < top ? f : top);
}

inline std::uint64_t pack(std::uint32_t a, std::uint32_t b) { return (std::uint64_t{a} << 32) | b; }

inline bool boxes_overlap(const float* a, const float* b) {
  return a[0] <= b[3] && b[0] <= a[3] && a[1] <= b[4] && b[1] <= a[4] && a[2] <= b[5] &&
         b[2] <= a[5];
}

}  // namespace

CoherentConflictDetector::CoherentConflictDetector(SeparationSpec sep, CoherentOptions opt)
    : sep_(sep), opt_(checked(opt)), rebuild_(inflated(sep, opt_), opt_.grid) {
  lanes_ = scan_lanes_for(opt_.grid.scan_lanes);
  window_s_ = inflated(sep, opt_).lookahead_s;
}

CoherentConflictDetector::~CoherentConflictDetector() = default;

std::span<const Conflict> CoherentConflictDetector::detect(const TrafficView& t, double t_s) {
  ++stats_.calls;
  stats_.rebuilt = false;
  stats_.repaired = 0;
  stats_.candidates = 0;
  stats_.present = 0;
  stats_.scanned = 0;
  if (!valid_zone(sep_)) {
    valid_ = false;
    return {};
  }
  const bool in_window = valid_ && t_s >= t_ref_ && t_s <= t_exp_;
  if (!in_window || !repair(t, t_s)) full_rebuild(t, t_s);
  return narrow(t);
}

void CoherentConflictDetector::full_rebuild(const TrafficView& t, double t_s) {
  ++stats_.rebuilds;
  stats_.rebuilt = true;
  const std::size_t n = t.size();
  stored_.resize(n);
  present_.assign(n, 0);
  dirty_.assign(n, 0);
  state_.resize(8 * n);
  moved_.clear();
  std::size_t present = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (!slot_active(t, s)) continue;
    ++present;
    present_[s] = 1;
    const Eigen::Vector3d& p = t.pos_m[s];
    const Eigen::Vector3d& v = t.vel_mps[s];
    stored_[s] = {{p.x(), p.y(), p.z()}, {v.x(), v.y(), v.z()}, opt_.skin_m};
    double* rec = &state_[8 * s];
    for (int c = 0; c < 3; ++c) {
      rec[c] = p[c];
      rec[c + 3] = v[c];
    }
  }
  stats_.present = present;
  t_ref_ = t_s;
  t_exp_ = t_s + opt_.rebuild_s;
  build_query_grid();
  // The candidate lists: the inflated pairs come sorted by (slot_a, slot_b).
  if (up_.size() < n) up_.resize(n);
  for (auto& list : up_) list.clear();
  up_.resize(n);
  for (const Conflict& c : rebuild_.detect(t)) up_[c.slot_a].push_back(c.slot_b);
  for (Share& sh : shares_) {
    sh.mark.assign(n, 0);
    sh.mark_stamp = 0;
  }
  valid_ = true;
}

void CoherentConflictDetector::slice_boxes(std::uint32_t s, double start_s, float* box) {
  const Stored& st = stored_[s];
  float* all = &span_box_[6 * std::size_t{s}];  // the union of the slices' boxes
  for (int c = 0; c < 3; ++c) {
    all[c] = std::numeric_limits<float>::infinity();
    all[c + 3] = -std::numeric_limits<float>::infinity();
  }
  const double hs = window_s_ / kSlices;
  for (int k = 0; k < kSlices; ++k) {
    float* b = box + 6 * k;
    const double t0 = std::max(hs * k, start_s), t1 = hs * (k + 1);
    if (!(t1 > t0)) {  // before the trajectory's start: overlaps nothing
      for (int c = 0; c < 3; ++c) {
        b[c] = std::numeric_limits<float>::infinity();
        b[c + 3] = -std::numeric_limits<float>::infinity();
      }
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      const double q0 = st.q[c] + st.v[c] * t0 - lo_[c], q1 = st.q[c] + st.v[c] * t1 - lo_[c];
      const double half = (c < 2 ? 0.5 * sep_.rpz_m : 0.5 * sep_.hpz_m) + st.skin + 0.5 * kMargin_m;
      const double rmin = std::min(q0, q1), rmax = std::max(q0, q1);
      b[c] = static_cast<float>(rmin - half - slack(rmin));
      b[c + 3] = static_cast<float>(rmax + half + slack(rmax));
      all[c] = std::min(all[c], b[c]);
      all[c + 3] = std::max(all[c + 3], b[c + 3]);
    }
  }
}

void CoherentConflictDetector::build_query_grid() {
  const std::size_t n = stored_.size();
  // Grid frame: the bounds of every stored trajectory over the window (boxes of trajectories
  // repaired later may leave it: their bins are clamped, as the entries' are).
  double lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf}, vmax_h = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (!present_[s]) continue;
    const Stored& st = stored_[s];
    for (int c = 0; c < 3; ++c) {
      const double a = st.q[c], b = st.q[c] + st.v[c] * window_s_;
      lo[c] = std::min({lo[c], a, b});
      hi[c] = std::max({hi[c], a, b});
    }
    vmax_h = std::max({vmax_h, std::abs(st.v[0]), std::abs(st.v[1])});
  }
  const double rpz_i = sep_.rpz_m + 2 * opt_.skin_m + kMargin_m;
  const double hpz_i = sep_.hpz_m + 2 * opt_.skin_m + kMargin_m;
  for (int c = 0; c < 3; ++c) {
    if (!(lo[c] <= hi[c])) lo[c] = hi[c] = 0;
    const double pad = (c < 2 ? rpz_i : hpz_i) + 1.0;
    lo_[c] = lo[c] - pad;
    hi[c] += pad;
  }
  // Cells of about a slice box (smaller ones made the entries, and the scans, larger).
  double cell_h = rpz_i + vmax_h * window_s_ / kSlices + 0.01, cell_v = hpz_i;
  const double cap = static_cast<double>(std::max<std::size_t>(4096, 4 * n));
  for (;;) {
    nx_ = static_cast<std::size_t>((hi[0] - lo_[0]) / cell_h) + 1;
    ny_ = static_cast<std::size_t>((hi[1] - lo_[1]) / cell_h) + 1;
    nz_ = static_cast<std::size_t>((hi[2] - lo_[2]) / cell_v) + 1;
    const double cells = static_cast<double>(nx_) * ny_ * nz_;
    if (cells <= cap) break;
    const double grow = std::cbrt(cells / cap) * 1.01;
    cell_h *= grow;
    cell_v *= grow;
  }
  inv_h_ = static_cast<float>(1.0 / cell_h);
  inv_v_ = static_cast<float>(1.0 / cell_v);
  const std::size_t volume = nx_ * ny_ * nz_;
  box_.resize(n * kSlices * 6);
  span_box_.resize(n * 6);
  for (std::size_t s = 0; s < n; ++s)
    if (present_[s]) slice_boxes(static_cast<std::uint32_t>(s), 0.0, &box_[s * kSlices * 6]);
  // Entries (slot per covered cell of each slice), counting-sorted by (slice, cell), each with
  // its box in that slice (the queries read them in sequence).
  const auto for_each_entry = [&](auto&& f) {
    for (std::size_t s = 0; s < n; ++s) {
      if (!present_[s]) continue;
      for (int k = 0; k < kSlices; ++k) {
        const float* b = &box_[(s * kSlices + k) * 6];
        const std::uint32_t x0 = bin(b[0], inv_h_, nx_), x1 = bin(b[3], inv_h_, nx_);
        const std::uint32_t y0 = bin(b[1], inv_h_, ny_), y1 = bin(b[4], inv_h_, ny_);
        const std::uint32_t z0 = bin(b[2], inv_v_, nz_), z1 = bin(b[5], inv_v_, nz_);
        for (std::uint32_t z = z0; z <= z1; ++z)
          for (std::uint32_t y = y0; y <= y1; ++y)
            for (std::uint32_t x = x0; x <= x1; ++x)
              f(static_cast<std::uint32_t>(s), k,
                k * volume + (std::size_t{z} * ny_ + y) * nx_ + x);
      }
    }
  };
  begin_.assign(kSlices * volume + 1, 0);
  std::size_t entries = 0;
  for_each_entry([&](std::uint32_t, int, std::size_t c) {
    ++begin_[c + 1];
    ++entries;
  });
  for (std::size_t c = 0; c < kSlices * volume; ++c) begin_[c + 1] += begin_[c];
  entry_.resize(entries);
  entry_box_.resize(6 * entries);
  for_each_entry([&](std::uint32_t s, int k, std::size_t c) {
    const std::uint32_t q = begin_[c]++;
    entry_[q] = s;
    std::copy_n(&box_[(std::size_t{s} * kSlices + k) * 6], 6, &entry_box_[6 * std::size_t{q}]);
  });
  for (std::size_t c = kSlices * volume; c > 0; --c) begin_[c] = begin_[c - 1];
  begin_[0] = 0;
}

bool CoherentConflictDetector::inflated_pair(std::uint32_t x, std::uint32_t j, double t_s) const {
  const Stored& a = stored_[x];
  const Stored& b = stored_[j];
  const double dt = t_s - t_ref_;
  double d[3], dv[3];
  for (int c = 0; c < 3; ++c) {
    d[c] = (b.q[c] + b.v[c] * dt) - (a.q[c] + a.v[c] * dt);
    dv[c] = b.v[c] - a.v[c];
  }
  const double grow = a.skin + b.skin + kMargin_m;
  const double rpz = sep_.rpz_m + grow, hpz = sep_.hpz_m + grow;
  if (d[0] * d[0] + d[1] * d[1] < rpz * rpz && std::abs(d[2]) < hpz) return true;
  double t_in = 0, t_out = 0;
  if (!intrusion_core(d[0], d[1], d[2], dv[0], dv[1], dv[2], rpz, hpz, t_in, t_out)) return false;
  return t_in < window_s_ - dt && t_out > -kTimeMargin_s;
}

bool CoherentConflictDetector::repair(const TrafficView& t, double t_s) {
  const std::size_t n = t.size();
  const double dt = t_s - t_ref_;
  const double T = std::max(0.0, sep_.lookahead_s);
  WorkerPool* pool = rebuild_.pool();
  const std::size_t workers = pool ? static_cast<std::size_t>(pool->size()) : 1;
  if (shares_.size() < workers) shares_.resize(workers);
  // Slots past the last call's are new (inactive until now). dirty_ never shrinks before the
  // rebuild: a slot in moved_ keeps its flag when the view shrinks and grows again.
  stored_.resize(n);
  present_.resize(n, 0);
  if (dirty_.size() < n) dirty_.resize(n, 0);
  state_.resize(8 * n);
  if (up_.size() < n) up_.resize(n);
  for (std::size_t s = n; s < up_.size(); ++s) up_[s].clear();
  up_.resize(n);
  if (slot_mark_.size() < n) slot_mark_.resize(n, 0);
  // This call's states and presence; the slots that became active, and those whose current
  // extrapolation over [t, t + lookahead] leaves their skin (checked at both ends: the gap is
  // linear in time), in contiguous shares.
  const int used = WorkerPool::for_shares(pool, n, 2048, [&](int w, std::size_t b, std::size_t e) {
    Share& sh = shares_[static_cast<std::size_t>(w)];
    sh.fresh.clear();
    sh.off_skin.clear();
    sh.present = 0;
    for (std::size_t s = b; s < e; ++s) {
      const bool was = present_[s] != 0;
      if (!slot_active(t, s)) {
        present_[s] = 0;
        continue;
      }
      present_[s] = 1;
      ++sh.present;
      const Eigen::Vector3d& p = t.pos_m[s];
      const Eigen::Vector3d& v = t.vel_mps[s];
      double* rec = &state_[8 * s];
      for (int c = 0; c < 3; ++c) {
        rec[c] = p[c];
        rec[c + 3] = v[c];
      }
      if (!was) {
        sh.fresh.push_back(static_cast<std::uint32_t>(s));
        continue;
      }
      const Stored& st = stored_[s];
      double d0[3], d1[3];
      for (int c = 0; c < 3; ++c) {
        d0[c] = p[c] - (st.q[c] + st.v[c] * dt);
        d1[c] = d0[c] + (v[c] - st.v[c]) * T;
      }
      const double skin2 = st.skin * st.skin;
      if (d0[0] * d0[0] + d0[1] * d0[1] > skin2 || d1[0] * d1[0] + d1[1] * d1[1] > skin2 ||
          std::abs(d0[2]) > st.skin || std::abs(d1[2]) > st.skin)
        sh.off_skin.push_back(static_cast<std::uint32_t>(s));
    }
  });
  repair_.clear();
  std::size_t present = 0, n_fresh = 0;
  for (int w = 0; w < used; ++w) {
    const Share& sh = shares_[static_cast<std::size_t>(w)];
    present += sh.present;
    repair_.insert(repair_.end(), sh.fresh.begin(), sh.fresh.end());
    n_fresh += sh.fresh.size();
  }
  for (int w = 0; w < used; ++w) {
    const Share& sh = shares_[static_cast<std::size_t>(w)];
    repair_.insert(repair_.end(), sh.off_skin.begin(), sh.off_skin.end());
  }
  stats_.present = present;
  if (static_cast<double>(repair_.size()) > opt_.repair_fraction * static_cast<double>(present))
    return false;
  stats_.repaired = repair_.size();
  stats_.repairs += repair_.size();
  if (repair_.empty()) return true;
  // Reset the repaired slots' trajectories and drop their own lists (their entries in lower
  // slots' lists stay: extra candidates until the rebuild). A slot that left its skin gets a
  // wider one (up to max_skin_m): a turning UAV then needs fewer repairs.
  const std::uint32_t in_repair = ++stamp_;
  box_.resize(n * kSlices * 6);
  span_box_.resize(n * 6);
  for (std::size_t r = 0; r < repair_.size(); ++r) {
    const std::uint32_t s = repair_[r];
    slot_mark_[s] = in_repair;
    up_[s].clear();
    const double skin = r < n_fresh ? opt_.skin_m : std::min(opt_.max_skin_m, 4 * stored_[s].skin);
    const double* rec = &state_[8 * std::size_t{s}];
    stored_[s] = {{rec[0] - rec[3] * dt, rec[1] - rec[4] * dt, rec[2] - rec[5] * dt},
                  {rec[3], rec[4], rec[5]},
                  skin};
    if (!dirty_[s]) {
      dirty_[s] = 1;
      moved_.push_back(s);
    }
    slice_boxes(s, dt, &box_[std::size_t{s} * kSlices * 6]);
  }
  // Query each against the rebuild's grid (slots not repaired since) and the repaired ones, in
  // shares of the repairs. A pair of two repaired this call is taken by the lower slot's query.
  const std::size_t volume = nx_ * ny_ * nz_;
  const int q_used =
      WorkerPool::for_shares(pool, repair_.size(), 32, [&](int w, std::size_t b, std::size_t e) {
        Share& sh = shares_[static_cast<std::size_t>(w)];
        sh.found.clear();
        sh.scanned = 0;
        if (sh.mark.size() < n) sh.mark.resize(n, 0);
        for (std::size_t r = b; r < e; ++r) {
          const std::uint32_t x = repair_[r];
          const float* bx = &box_[std::size_t{x} * kSlices * 6];
          const std::uint32_t mark = ++sh.mark_stamp;
          for (int k = 0; k < kSlices; ++k) {
            const float* bk = bx + 6 * k;
            if (!(bk[0] <= bk[3])) continue;  // before the window
            const std::uint32_t x0 = bin(bk[0], inv_h_, nx_), x1 = bin(bk[3], inv_h_, nx_);
            const std::uint32_t y0 = bin(bk[1], inv_h_, ny_), y1 = bin(bk[4], inv_h_, ny_);
            const std::uint32_t z0 = bin(bk[2], inv_v_, nz_), z1 = bin(bk[5], inv_v_, nz_);
            for (std::uint32_t z = z0; z <= z1; ++z)
              for (std::uint32_t y = y0; y <= y1; ++y)
                for (std::uint32_t xx = x0; xx <= x1; ++xx) {
                  const std::size_t c = k * volume + (std::size_t{z} * ny_ + y) * nx_ + xx;
                  sh.scanned += begin_[c + 1] - begin_[c];
                  for (std::uint32_t q = begin_[c]; q < begin_[c + 1]; ++q) {
                    if (!boxes_overlap(bk, &entry_box_[6 * std::size_t{q}])) continue;
                    const std::uint32_t j = entry_[q];
                    if (j >= n || sh.mark[j] == mark) continue;
                    sh.mark[j] = mark;  // tested exactly: not again in a later slice
                    if (dirty_[j] || !present_[j]) continue;
                    if (inflated_pair(x, j, t_s)) sh.found.push_back(pack(x, j));
                  }
                }
          }
          for (std::uint32_t j : moved_) {
            if (j >= n || j == x || !present_[j] || (slot_mark_[j] == in_repair && j < x)) continue;
            if (!boxes_overlap(&span_box_[6 * std::size_t{x}], &span_box_[6 * std::size_t{j}]))
              continue;
            const float* bj = &box_[std::size_t{j} * kSlices * 6];
            bool near = false;
            for (int k = 0; k < kSlices && !near; ++k) near = boxes_overlap(bx + 6 * k, bj + 6 * k);
            if (near && inflated_pair(x, j, t_s)) sh.found.push_back(pack(x, j));
          }
        }
      });
  for (int w = 0; w < q_used; ++w) stats_.scanned += shares_[static_cast<std::size_t>(w)].scanned;
  // Into the lower slot's list, once (a stale entry of the pair may be there already).
  for (int w = 0; w < q_used; ++w)
    for (std::uint64_t f : shares_[static_cast<std::size_t>(w)].found) {
      const auto x = static_cast<std::uint32_t>(f >> 32), j = static_cast<std::uint32_t>(f);
      if (j > x) {
        up_[x].push_back(j);
        continue;
      }
      auto& list = up_[j];
      const auto it = std::lower_bound(list.begin(), list.end(), x);
      if (it == list.end() || *it != x) list.insert(it, x);
    }
  for (std::uint32_t s : repair_) std::sort(up_[s].begin(), up_[s].end());
  return true;
}

void CoherentConflictDetector::flush(Share& sh, std::uint32_t n) const {
  double* const rel[6] = {sh.rel[0].data(), sh.rel[1].data(), sh.rel[2].data(),
                          sh.rel[3].data(), sh.rel[4].data(), sh.rel[5].data()};
  std::uint32_t* __restrict ok = sh.ok.data();
  accept_any(lanes_, rel, n, sep_, ok);
  if (sh.keys.size() < sh.n_keys + n) sh.keys.resize(std::max(2 * sh.keys.size(), sh.n_keys + n));
  std::uint64_t* __restrict keys = sh.keys.data();
  const std::uint64_t* __restrict cand = sh.cand.data();
  std::size_t n_keys = sh.n_keys;
  for (std::uint32_t q = 0; q < n; ++q) {
    keys[n_keys] = cand[q];
    n_keys += ok[q];
  }
  sh.n_keys = n_keys;
}

std::span<const Conflict> CoherentConflictDetector::narrow(const TrafficView& t) {
  const std::size_t n = t.size();
  WorkerPool* pool = rebuild_.pool();
  const std::size_t workers = pool ? static_cast<std::size_t>(pool->size()) : 1;
  if (shares_.size() < workers) shares_.resize(workers);
  constexpr std::size_t kMinShare = 1024;
  // The candidates of contiguous slot shares, in (slot_a, slot_b) order, through the exact
  // decision (batches of relative states from the per-slot records).
  const int used =
      WorkerPool::for_shares(pool, n, kMinShare, [&](int w, std::size_t b, std::size_t e) {
        Share& sh = shares_[static_cast<std::size_t>(w)];
        for (auto& row : sh.rel) row.resize(kWriteBatch + 4);
        sh.cand.resize(kWriteBatch);
        sh.ok.resize(kWriteBatch);
        sh.n_keys = 0;
        sh.candidates = 0;
        double* const rel[6] = {sh.rel[0].data(), sh.rel[1].data(), sh.rel[2].data(),
                                sh.rel[3].data(), sh.rel[4].data(), sh.rel[5].data()};
        const double* __restrict st = state_.data();
        const std::uint8_t* __restrict on = present_.data();
        std::uint32_t count = 0;
        for (std::size_t a = b; a < e; ++a) {
          if (!on[a]) continue;
          const double* __restrict sa = st + 8 * a;
          const auto hi = static_cast<std::uint64_t>(a) << 32;
          for (const std::uint32_t j : up_[a]) {
            if (j >= n) break;  // sorted: the rest are past the view too
            if (!on[j]) continue;
            const double* __restrict sb = st + 8 * std::size_t{j};
            for (int c = 0; c < 6; ++c) rel[c][count] = sb[c] - sa[c];
            sh.cand[count] = hi | j;
            if (++count == kWriteBatch) {
              flush(sh, count);
              sh.candidates += count;
              count = 0;
            }
          }
        }
        flush(sh, count);
        sh.candidates += count;
      });
  std::size_t total = 0;
  for (int w = 0; w < used; ++w) {
    total += shares_[static_cast<std::size_t>(w)].n_keys;
    stats_.candidates += shares_[static_cast<std::size_t>(w)].candidates;
  }
  if (out_.size() < total) out_.resize(total);
  // The records, share by share at their offsets (the same split as above).
  WorkerPool::for_shares(pool, n, kMinShare, [&](int w, std::size_t, std::size_t) {
    std::size_t off = 0;
    for (int u = 0; u < w; ++u) off += shares_[static_cast<std::size_t>(u)].n_keys;
    Share& sh = shares_[static_cast<std::size_t>(w)];
    double* const rel[6] = {sh.rel[0].data(), sh.rel[1].data(), sh.rel[2].data(),
                            sh.rel[3].data(), sh.rel[4].data(), sh.rel[5].data()};
    write_conflicts(sh.keys.data(), 0, sh.n_keys, t, sep_, lanes_, rel, out_.data() + off);
  });
  return {out_.data(), total};
}

}  // namespace skylane::traffic
