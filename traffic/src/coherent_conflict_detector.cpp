#include "skylane/traffic/coherent_conflict_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "narrow_phase.hpp"

namespace skylane::traffic {

using namespace detail;

namespace {

// Rounding margins of the inflated test (far above the double rounding of positions of a few
// km, far below any skin): the zone grows by kMargin_m more than the two skins, and the stored
// window by kTimeMargin_s.
constexpr double kMargin_m = 0.01;
constexpr double kTimeMargin_s = 0.5;
// Ids at most this far above the view's size are mapped densely; larger ones: stateless.
constexpr std::size_t kIdSlack = std::size_t{1} << 22;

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

GridOptions sharing(GridOptions g, WorkerPool* pool) {
  if (pool) g.pool = pool;
  return g;
}

// Outward slack of the float boxes (as GridConflictDetector's).
double slack(double x) { return 1e-3 + 1e-6 * std::abs(x); }

inline std::uint32_t bin(float x, float inv_cell, std::size_t count) {
  const float f = std::floor(x * inv_cell);
  if (!(f > 0)) return 0;
  const float top = static_cast<float>(count - 1);
  return static_cast<std::uint32_t>(f < top ? f : top);
}

inline std::uint64_t pack(std::uint32_t a, std::uint32_t b) {
  return (std::uint64_t{a} << 32) | b;
}

inline bool boxes_overlap(const float* a, const float* b) {
  return a[0] <= b[3] && b[0] <= a[3] && a[1] <= b[4] && b[1] <= a[4] && a[2] <= b[5] &&
         b[2] <= a[5];
}

}  // namespace

CoherentConflictDetector::CoherentConflictDetector(SeparationSpec sep, CoherentOptions opt)
    : sep_(sep),
      opt_(checked(opt)),
      rebuild_(inflated(sep, opt_), opt_.grid),
      stateless_(sep, sharing(opt_.grid, rebuild_.pool())) {
  lanes_ = scan_lanes_for(opt_.grid.scan_lanes);
  const SeparationSpec big = inflated(sep, opt_);
  rpz_i_ = big.rpz_m;
  hpz_i_ = big.hpz_m;
  window_s_ = big.lookahead_s;
}

CoherentConflictDetector::~CoherentConflictDetector() { if (getenv("CCD_DEBUG")) fprintf(stderr, "calls %zu rebuilds %zu repairs %zu\n", stats_.calls, stats_.rebuilds, stats_.repairs); }

std::span<const Conflict> CoherentConflictDetector::detect(const TrafficView& t, double t_s) {
  ++stats_.calls;
  stats_.rebuilt = false;
  stats_.repaired = 0;
  stats_.candidates = 0;
  stats_.present = 0;
  if (!valid_zone(sep_)) {
    valid_ = false;
    return {};
  }
  ++stamp_;
  const bool in_window = valid_ && t_s >= t_ref_ && t_s <= t_exp_;
  if (!in_window || !reconcile(t) || !repair(t, t_s)) {
    if (!full_rebuild(t, t_s)) {
      valid_ = false;
      return stateless_.detect(t);
    }
  }
  auto r = narrow(t);
  if (getenv("CCD_DEBUG")) fprintf(stderr, "n %zu present %zu rebuilt %d repaired %zu cand %zu out %zu\n", t.size(), stats_.present, (int)stats_.rebuilt, stats_.repaired, stats_.candidates, r.size());
  return r;
}

bool CoherentConflictDetector::reconcile(const TrafficView& t) {
  const std::size_t n = t.size();
  const std::size_t n_prev = slot_h_.size();
  prev_slot_h_.swap(slot_h_);
  slot_h_.assign(n, kNone);
  fresh_.clear();
  bool changed = n != n_prev;
  for (std::size_t s = 0; s < n; ++s) {
    if (!slot_active(t, s)) continue;
    const std::uint32_t id = t.ids[s];
    if (id >= h_of_id_.size()) {
      if (id > n + kIdSlack) return false;
      h_of_id_.resize(std::size_t{id} + 1, kNone);
    }
    const std::uint32_t h = h_of_id_[id];
    if (h == kNone) {
      fresh_.push_back(static_cast<std::uint32_t>(s));
      continue;
    }
    if (seen_[h] == stamp_) return false;  // the id twice in one view
    seen_[h] = stamp_;
    slot_h_[s] = h;
    changed |= h_slot_[h] != s;
    h_slot_[h] = static_cast<std::uint32_t>(s);
  }
  // Handles not seen: their UAV left (or is inactive now).
  for (std::size_t p = 0; p < n_prev; ++p) {
    const std::uint32_t h = prev_slot_h_[p];
    if (h == kNone || seen_[h] == stamp_) continue;
    changed = true;
    h_slot_[h] = kNone;
    h_of_id_[h_id_[h]] = kNone;
  }
  if (changed) {
    // Old slot -> new slot; the lists holding a slot that moved or left are remapped.
    fwd_.resize(n_prev);
    for (std::size_t p = 0; p < n_prev; ++p) {
      const std::uint32_t h = prev_slot_h_[p];
      fwd_[p] = h == kNone ? kNone : h_slot_[h];
    }
    if (slot_mark_.size() < n) slot_mark_.resize(n, 0);
    touched_.clear();
    std::size_t n_moved = 0;
    if (nbr_next_.size() < n_prev) nbr_next_.resize(n_prev);
    for (std::size_t p = 0; p < n_prev; ++p) {
      if (fwd_[p] == p) continue;
      for (std::uint32_t q : nbr_[p]) {
        const std::uint32_t s = fwd_[q];
        if (s == kNone || slot_mark_[s] == stamp_) continue;
        slot_mark_[s] = stamp_;
        touched_.push_back(s);
      }
      nbr_next_[n_moved].clear();
      std::swap(nbr_next_[n_moved++], nbr_[p]);  // taken out; nbr_[p] is now empty
    }
    if (nbr_.size() < n) nbr_.resize(n);
    n_moved = 0;
    for (std::size_t p = 0; p < n_prev; ++p) {
      if (fwd_[p] == p) continue;
      if (fwd_[p] != kNone) std::swap(nbr_[fwd_[p]], nbr_next_[n_moved]);
      ++n_moved;
    }
    for (std::size_t s = n; s < nbr_.size(); ++s) nbr_[s].clear();
    nbr_.resize(n);
    for (std::uint32_t s : touched_) {
      auto& list = nbr_[s];
      std::size_t w = 0;
      for (std::uint32_t q : list)
        if (fwd_[q] != kNone) list[w++] = fwd_[q];
      list.resize(w);
      std::sort(list.begin(), list.end());
    }
  }
  // Handles for the new UAVs (their stored trajectories are set by the repair).
  for (std::uint32_t s : fresh_) {
    const std::uint32_t id = t.ids[s];
    if (h_of_id_[id] != kNone) return false;  // the id twice in one view
    const auto h = static_cast<std::uint32_t>(stored_.size());
    stored_.push_back({});
    h_slot_.push_back(s);
    h_id_.push_back(id);
    h_moved_.push_back(0);
    seen_.push_back(stamp_);
    h_of_id_[id] = h;
    slot_h_[s] = h;
  }
  return true;
}

bool CoherentConflictDetector::full_rebuild(const TrafficView& t, double t_s) {
  valid_ = false;
  ++stats_.rebuilds;
  stats_.rebuilt = true;
  for (std::uint32_t id : h_id_)
    if (id < h_of_id_.size()) h_of_id_[id] = kNone;
  stored_.clear();
  h_slot_.clear();
  h_id_.clear();
  h_moved_.clear();
  moved_.clear();
  const std::size_t n = t.size();
  slot_h_.assign(n, kNone);
  for (std::size_t s = 0; s < n; ++s) {
    if (!slot_active(t, s)) continue;
    const std::uint32_t id = t.ids[s];
    if (id >= h_of_id_.size()) {
      if (id > n + kIdSlack) return false;
      h_of_id_.resize(std::size_t{id} + 1, kNone);
    }
    if (h_of_id_[id] != kNone) return false;  // the id twice in one view
    const auto h = static_cast<std::uint32_t>(stored_.size());
    h_of_id_[id] = h;
    const Eigen::Vector3d& p = t.pos_m[s];
    const Eigen::Vector3d& v = t.vel_mps[s];
    stored_.push_back({{p.x(), p.y(), p.z()}, {v.x(), v.y(), v.z()}, opt_.skin_m});
    h_slot_.push_back(static_cast<std::uint32_t>(s));
    h_id_.push_back(id);
    h_moved_.push_back(0);
    slot_h_[s] = h;
  }
  seen_.assign(stored_.size(), stamp_);
  for (Share& sh : shares_) {
    sh.mark.assign(stored_.size(), 0);
    sh.mark_stamp = 0;
  }
  t_ref_ = t_s;
  t_exp_ = t_s + opt_.rebuild_s;
  stats_.present = stored_.size();
  build_query_grid();
  // The candidate lists: the inflated pairs come sorted by (slot_a, slot_b), so appending them
  // in that order leaves every list sorted (a slot's lower partners all come before its own).
  if (nbr_.size() < n) nbr_.resize(n);
  for (auto& list : nbr_) list.clear();
  nbr_.resize(n);
  for (const Conflict& c : rebuild_.detect(t)) {
    nbr_[c.slot_a].push_back(c.slot_b);
    nbr_[c.slot_b].push_back(c.slot_a);
  }
  valid_ = true;
  return true;
}

void CoherentConflictDetector::slice_boxes(std::uint32_t h, double start_s, float* box) const {
  const Stored& st = stored_[h];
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
    }
  }
}

void CoherentConflictDetector::build_query_grid() {
  const std::size_t m = stored_.size();
  // Grid frame: the bounds of every stored trajectory over the window (boxes of trajectories
  // repaired later may leave it: their bins are clamped, as the entries' are).
  double lo[3], hi[3], vmax_h = 0;
  for (int c = 0; c < 3; ++c) {
    lo[c] = 0;
    hi[c] = 1;
  }
  for (std::size_t h = 0; h < m; ++h) {
    const Stored& st = stored_[h];
    for (int c = 0; c < 3; ++c) {
      const double a = st.q[c], b = st.q[c] + st.v[c] * window_s_;
      lo[c] = h == 0 ? std::min(a, b) : std::min({lo[c], a, b});
      hi[c] = h == 0 ? std::max(a, b) : std::max({hi[c], a, b});
    }
    vmax_h = std::max({vmax_h, std::abs(st.v[0]), std::abs(st.v[1])});
  }
  for (int c = 0; c < 3; ++c) {
    const double pad = (c < 2 ? rpz_i_ : hpz_i_) + 1.0;
    lo_[c] = lo[c] - pad;
    hi[c] += pad;
  }
  double cell_h = rpz_i_ + vmax_h * window_s_ / kSlices + 0.01, cell_v = 2 * hpz_i_;
  const double cap = static_cast<double>(std::max<std::size_t>(4096, 4 * m));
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
  box_.resize(m * kSlices * 6);
  for (std::size_t h = 0; h < m; ++h)
    slice_boxes(static_cast<std::uint32_t>(h), 0.0, &box_[h * kSlices * 6]);
  // Entries (handle per covered cell of each slice), counting-sorted by (slice, cell).
  const auto for_each_entry = [&](auto&& f) {
    for (std::size_t h = 0; h < m; ++h)
      for (int k = 0; k < kSlices; ++k) {
        const float* b = &box_[(h * kSlices + k) * 6];
        const std::uint32_t x0 = bin(b[0], inv_h_, nx_), x1 = bin(b[3], inv_h_, nx_);
        const std::uint32_t y0 = bin(b[1], inv_h_, ny_), y1 = bin(b[4], inv_h_, ny_);
        const std::uint32_t z0 = bin(b[2], inv_v_, nz_), z1 = bin(b[5], inv_v_, nz_);
        for (std::uint32_t z = z0; z <= z1; ++z)
          for (std::uint32_t y = y0; y <= y1; ++y)
            for (std::uint32_t x = x0; x <= x1; ++x)
              f(static_cast<std::uint32_t>(h),
                k * volume + (std::size_t{z} * ny_ + y) * nx_ + x);
      }
  };
  begin_.assign(kSlices * volume + 1, 0);
  std::size_t entries = 0;
  for_each_entry([&](std::uint32_t, std::size_t c) {
    ++begin_[c + 1];
    ++entries;
  });
  for (std::size_t c = 0; c < kSlices * volume; ++c) begin_[c + 1] += begin_[c];
  entry_.resize(entries);
  entry_box_.resize(6 * entries);
  for_each_entry([&](std::uint32_t h, std::size_t c) {
    const std::uint32_t q = begin_[c]++;
    entry_[q] = h;
    const std::size_t k = c / volume;
    std::copy_n(&box_[(h * kSlices + k) * 6], 6, &entry_box_[6 * std::size_t{q}]);
  });
  for (std::size_t c = kSlices * volume; c > 0; --c) begin_[c] = begin_[c - 1];
  begin_[0] = 0;
}

bool CoherentConflictDetector::inflated_pair(std::uint32_t hx, std::uint32_t hj,
                                             double t_s) const {
  const Stored& a = stored_[hx];
  const Stored& b = stored_[hj];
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
  if (!intrusion_core(d[0], d[1], d[2], dv[0], dv[1], dv[2], rpz, hpz, t_in, t_out))
    return false;
  return t_in < window_s_ - dt && t_out > -kTimeMargin_s;
}

bool CoherentConflictDetector::repair(const TrafficView& t, double t_s) {
  const std::size_t n = t.size();
  const double dt = t_s - t_ref_;
  const double T = std::max(0.0, sep_.lookahead_s);
  WorkerPool* pool = rebuild_.pool();
  const std::size_t workers = pool ? static_cast<std::size_t>(pool->size()) : 1;
  if (shares_.size() < workers) shares_.resize(workers);
  if (slot_mark_.size() < n) slot_mark_.resize(n, 0);
  const std::uint32_t in_repair = ++stamp_;  // slot_mark_ value of the slots to repair
  for (std::uint32_t s : fresh_) slot_mark_[s] = in_repair;
  // The UAVs whose current extrapolation over [t, t + lookahead] leaves their skin (checked at
  // both ends: the gap is linear in time), in contiguous shares.
  const int used = WorkerPool::for_shares(pool, n, 2048, [&](int w, std::size_t b, std::size_t e) {
    Share& sh = shares_[static_cast<std::size_t>(w)];
    sh.list.clear();
    sh.present = 0;
    for (std::size_t s = b; s < e; ++s) {
      const std::uint32_t h = slot_h_[s];
      if (h == kNone) continue;
      ++sh.present;
      if (slot_mark_[s] == in_repair) continue;  // new this call
      const Stored& st = stored_[h];
      const Eigen::Vector3d& p = t.pos_m[s];
      const Eigen::Vector3d& v = t.vel_mps[s];
      double d0[3], d1[3];
      for (int c = 0; c < 3; ++c) {
        d0[c] = p[c] - (st.q[c] + st.v[c] * dt);
        d1[c] = d0[c] + (v[c] - st.v[c]) * T;
      }
      const double skin2 = st.skin * st.skin;
      if (d0[0] * d0[0] + d0[1] * d0[1] > skin2 || d1[0] * d1[0] + d1[1] * d1[1] > skin2 ||
          std::abs(d0[2]) > st.skin || std::abs(d1[2]) > st.skin)
        sh.list.push_back(static_cast<std::uint32_t>(s));
    }
  });
  repair_ = fresh_;
  std::size_t present = 0;
  for (int w = 0; w < used; ++w) {
    const Share& sh = shares_[static_cast<std::size_t>(w)];
    present += sh.present;
    repair_.insert(repair_.end(), sh.list.begin(), sh.list.end());
  }
  stats_.present = present;
  if (static_cast<double>(repair_.size()) > opt_.repair_fraction * static_cast<double>(present))
    return false;
  stats_.repaired = repair_.size();
  stats_.repairs += repair_.size();
  if (repair_.empty()) return true;
  // Drop the repaired UAVs' pairs, store their current trajectories. A UAV that left its skin
  // gets a wider one (up to max_skin_m): a turning UAV then needs fewer repairs.
  box_.resize(stored_.size() * kSlices * 6);
  for (std::uint32_t s : repair_) {
    slot_mark_[s] = in_repair;
    for (std::uint32_t y : nbr_[s]) {
      auto& list = nbr_[y];
      list.erase(std::lower_bound(list.begin(), list.end(), s));
    }
    nbr_[s].clear();
    const std::uint32_t h = slot_h_[s];
    const Eigen::Vector3d& p = t.pos_m[s];
    const Eigen::Vector3d& v = t.vel_mps[s];
    const bool fresh = !h_moved_[h] && stored_[h].skin == 0;
    const double skin =
        fresh ? opt_.skin_m : std::min(opt_.max_skin_m, std::max(opt_.skin_m, 4 * stored_[h].skin));
    stored_[h] = {{p.x() - v.x() * dt, p.y() - v.y() * dt, p.z() - v.z() * dt},
                  {v.x(), v.y(), v.z()},
                  skin};
    if (!h_moved_[h]) {
      h_moved_[h] = 1;
      moved_.push_back(h);
    }
    slice_boxes(h, dt, &box_[std::size_t{h} * kSlices * 6]);
  }
  // Query each against the rebuild's grid (UAVs not repaired since) and the repaired ones, in
  // shares of the repairs. A pair of two repaired this call is taken by the lower slot's query.
  const std::size_t volume = nx_ * ny_ * nz_;
  const int q_used = WorkerPool::for_shares(
      pool, repair_.size(), 64, [&](int w, std::size_t b, std::size_t e) {
        Share& sh = shares_[static_cast<std::size_t>(w)];
        sh.found.clear();
        if (sh.mark.size() < stored_.size()) sh.mark.resize(stored_.size(), 0);
        for (std::size_t r = b; r < e; ++r) {
          const std::uint32_t s = repair_[r];
          const std::uint32_t hx = slot_h_[s];
          const float* bx = &box_[std::size_t{hx} * kSlices * 6];
          const std::uint32_t mark = ++sh.mark_stamp;
          for (int k = 0; k < kSlices; ++k) {
            const float* bk = bx + 6 * k;
            if (!(bk[0] <= bk[3])) continue;  // before the window
            const std::uint32_t x0 = bin(bk[0], inv_h_, nx_), x1 = bin(bk[3], inv_h_, nx_);
            const std::uint32_t y0 = bin(bk[1], inv_h_, ny_), y1 = bin(bk[4], inv_h_, ny_);
            const std::uint32_t z0 = bin(bk[2], inv_v_, nz_), z1 = bin(bk[5], inv_v_, nz_);
            for (std::uint32_t z = z0; z <= z1; ++z)
              for (std::uint32_t y = y0; y <= y1; ++y)
                for (std::uint32_t x = x0; x <= x1; ++x) {
                  const std::size_t c = k * volume + (std::size_t{z} * ny_ + y) * nx_ + x;
                  for (std::uint32_t q = begin_[c]; q < begin_[c + 1]; ++q) {
                    if (!boxes_overlap(bk, &entry_box_[6 * std::size_t{q}])) continue;
                    const std::uint32_t hj = entry_[q];
                    if (sh.mark[hj] == mark) continue;
                    sh.mark[hj] = mark;  // tested exactly: not again in a later slice
                    if (h_moved_[hj] || h_slot_[hj] == kNone) continue;
                    if (inflated_pair(hx, hj, t_s)) sh.found.push_back(pack(s, h_slot_[hj]));
                  }
                }
          }
          for (std::uint32_t hj : moved_) {
            const std::uint32_t sj = h_slot_[hj];
            if (hj == hx || sj == kNone || (slot_mark_[sj] == in_repair && sj < s)) continue;
            const float* bj = &box_[std::size_t{hj} * kSlices * 6];
            bool near = false;
            for (int k = 0; k < kSlices && !near; ++k) near = boxes_overlap(bx + 6 * k, bj + 6 * k);
            if (near && inflated_pair(hx, hj, t_s)) sh.found.push_back(pack(s, sj));
          }
        }
      });
  for (int w = 0; w < q_used; ++w)
    for (std::uint64_t f : shares_[static_cast<std::size_t>(w)].found) {
      const auto s = static_cast<std::uint32_t>(f >> 32), j = static_cast<std::uint32_t>(f);
      nbr_[s].push_back(j);
      auto& list = nbr_[j];
      list.insert(std::upper_bound(list.begin(), list.end(), s), s);
    }
  for (std::uint32_t s : repair_) std::sort(nbr_[s].begin(), nbr_[s].end());
  return true;
}

void CoherentConflictDetector::flush(Share& sh, std::uint32_t n) const {
  double* const rel[6] = {sh.rel[0].data(), sh.rel[1].data(), sh.rel[2].data(),
                          sh.rel[3].data(), sh.rel[4].data(), sh.rel[5].data()};
  std::uint32_t* __restrict ok = sh.ok.data();
#if defined(SKYLANE_HAVE_AVX_NARROW)
  if (lanes_ == 8)
    accept_batch4(rel, n, sep_, ok);
  else
#endif
    accept_batch(rel, n, sep_, ok);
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
  // The candidates (slot_a < slot_b) of contiguous slot shares, in slot order.
  const int used = WorkerPool::for_shares(pool, n, kMinShare, [&](int w, std::size_t b,
                                                                  std::size_t e) {
    Share& sh = shares_[static_cast<std::size_t>(w)];
    for (auto& row : sh.rel) row.resize(kWriteBatch + 4);
    sh.cand.resize(kWriteBatch);
    sh.ok.resize(kWriteBatch);
    sh.n_keys = 0;
    sh.candidates = 0;
    double* const rel[6] = {sh.rel[0].data(), sh.rel[1].data(), sh.rel[2].data(),
                            sh.rel[3].data(), sh.rel[4].data(), sh.rel[5].data()};
    std::uint32_t count = 0;
    for (std::size_t a = b; a < e; ++a) {
      const auto& list = nbr_[a];
      const auto sa = static_cast<std::uint32_t>(a);
      for (auto it = std::upper_bound(list.begin(), list.end(), sa); it != list.end(); ++it) {
        put_relative(rel, count, t, a, *it);
        sh.cand[count] = pack(sa, *it);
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
