#include "skylane/traffic/conflict_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>

namespace skylane::traffic {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite_state(const Eigen::Vector3d& p, const Eigen::Vector3d& v) {
  return p.allFinite() && v.allFinite();
}

// A protected zone with no extent admits no intrusion (and would make a grid of zero cells).
bool valid_zone(const SeparationSpec& sep) { return sep.rpz_m > 0 && sep.hpz_m > 0; }

bool slot_active(const TrafficView& t, std::size_t s) {
  return (t.active.empty() || t.active[s] != 0) && finite_state(t.pos_m[s], t.vel_mps[s]);
}

// mask[q - begin] = 1 when the box of item q overlaps [lo, hi], for q in [begin, end).
void overlap_mask(const std::vector<float> (&box)[6], std::uint32_t begin, std::uint32_t end,
                  const float (&lo)[3], const float (&hi)[3], std::uint32_t* __restrict mask) {
  const float* __restrict lx = box[0].data() + begin;
  const float* __restrict ly = box[1].data() + begin;
  const float* __restrict lz = box[2].data() + begin;
  const float* __restrict hx = box[3].data() + begin;
  const float* __restrict hy = box[4].data() + begin;
  const float* __restrict hz = box[5].data() + begin;
  const std::uint32_t n = end - begin;
  for (std::uint32_t i = 0; i < n; ++i) {
    mask[i] = static_cast<std::uint32_t>((lx[i] <= hi[0]) & (hx[i] >= lo[0]) & (ly[i] <= hi[1]) &
                                         (hy[i] >= lo[1]) & (lz[i] <= hi[2]) & (hz[i] >= lo[2]));
  }
}

}  // namespace

std::optional<IntrusionInterval> intrusion_interval(const Eigen::Vector3d& rel_pos_m,
                                                    const Eigen::Vector3d& rel_vel_mps,
                                                    double rpz_m, double hpz_m) {
  // Horizontal: |d + dv t|^2 < rpz^2, a t^2 + 2 b t + c < 0.
  const double dx = rel_pos_m.x(), dy = rel_pos_m.y();
  const double dvx = rel_vel_mps.x(), dvy = rel_vel_mps.y();
  const double a = dvx * dvx + dvy * dvy;
  const double b = dx * dvx + dy * dvy;
  const double c = dx * dx + dy * dy - rpz_m * rpz_m;
  double h_in = -kInf, h_out = kInf;
  if (a > 0) {
    const double disc = b * b - a * c;
    if (!(disc > 0)) return std::nullopt;  // never closer than rpz (touching is no intrusion)
    const double sq = std::sqrt(disc);
    h_in = (-b - sq) / a;
    h_out = (-b + sq) / a;
  } else if (!(c < 0)) {
    return std::nullopt;  // same horizontal velocity, outside the zone
  }
  // Vertical: |dz + dvz t| < hpz.
  const double dz = rel_pos_m.z(), dvz = rel_vel_mps.z();
  double v_in = -kInf, v_out = kInf;
  if (dvz != 0) {
    const double t1 = (-hpz_m - dz) / dvz, t2 = (hpz_m - dz) / dvz;
    v_in = std::min(t1, t2);
    v_out = std::max(t1, t2);
  } else if (!(std::abs(dz) < hpz_m)) {
    return std::nullopt;
  }
  const double t_in = std::max(h_in, v_in), t_out = std::min(h_out, v_out);
  if (!(t_in < t_out)) return std::nullopt;
  return IntrusionInterval{t_in, t_out};
}

namespace {

// The narrow phase, inlined into both detectors' loops; evaluate_pair() is its public face.
inline bool narrow_phase(const Eigen::Vector3d& pos_a_m, const Eigen::Vector3d& vel_a_mps,
                         const Eigen::Vector3d& pos_b_m, const Eigen::Vector3d& vel_b_mps,
                         const SeparationSpec& sep, PairGeometry& g) {
  const Eigen::Vector3d d = pos_b_m - pos_a_m;
  const Eigen::Vector3d dv = vel_b_mps - vel_a_mps;
  const double h2 = d.x() * d.x() + d.y() * d.y();
  const double dist_v = std::abs(d.z());
  const bool los = h2 < sep.rpz_m * sep.rpz_m && dist_v < sep.hpz_m;
  const double a = dv.x() * dv.x() + dv.y() * dv.y();
  const double b = d.x() * dv.x() + d.y() * dv.y();
  std::optional<IntrusionInterval> iv;
  if (!los) {
    // Exact early rejections (most candidate pairs): level flight outside the vertical zone, or
    // outside the horizontal zone and not closing (both roots of the quadratic are <= 0).
    if (dv.z() == 0 && !(dist_v < sep.hpz_m)) return false;
    if (!(h2 < sep.rpz_m * sep.rpz_m) && b >= 0) return false;
    iv = intrusion_interval(d, dv, sep.rpz_m, sep.hpz_m);
    if (!(iv && iv->t_in_s < sep.lookahead_s && iv->t_out_s > 0)) return false;
  } else {
    iv = intrusion_interval(d, dv, sep.rpz_m, sep.hpz_m);
  }
  g.los = los;
  g.dist_h_m = std::sqrt(h2);
  g.dist_v_m = dist_v;
  // In LoS by the direct test but not by the quadratic (rounding at the boundary): a zero-length
  // intrusion at t = 0.
  g.t_in_s = iv ? iv->t_in_s : 0.0;
  g.t_out_s = iv ? iv->t_out_s : 0.0;
  g.tcpa_s = a > 0 ? std::clamp(-b / a, 0.0, sep.lookahead_s) : 0.0;
  const double cx = d.x() + dv.x() * g.tcpa_s, cy = d.y() + dv.y() * g.tcpa_s;
  g.dcpa_m = std::sqrt(cx * cx + cy * cy);
  return true;
}

}  // namespace

std::optional<PairGeometry> evaluate_pair(const Eigen::Vector3d& pos_a_m,
                                          const Eigen::Vector3d& vel_a_mps,
                                          const Eigen::Vector3d& pos_b_m,
                                          const Eigen::Vector3d& vel_b_mps,
                                          const SeparationSpec& sep) {
  PairGeometry g;
  if (!narrow_phase(pos_a_m, vel_a_mps, pos_b_m, vel_b_mps, sep, g)) return std::nullopt;
  return g;
}

std::span<const Conflict> BruteForceConflictDetector::detect(const TrafficView& t) {
  out_.clear();
  if (!valid_zone(sep_)) return out_;
  const std::size_t n = t.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!slot_active(t, i)) continue;
    for (std::size_t j = i + 1; j < n; ++j) {
      if (!slot_active(t, j)) continue;
      PairGeometry g;
      if (narrow_phase(t.pos_m[i], t.vel_mps[i], t.pos_m[j], t.vel_mps[j], sep_, g)) {
        out_.push_back(
            {static_cast<std::uint32_t>(i), static_cast<std::uint32_t>(j), t.ids[i], t.ids[j], g});
      }
    }
  }
  return out_;
}

GridConflictDetector::GridConflictDetector(SeparationSpec sep, GridOptions opt)
    : sep_(sep), opt_(opt) {
  opt_.time_slices = std::max(1, opt_.time_slices);
  opt_.threads = std::max(1, opt_.threads);
  if (opt_.threads > 1) pool_ = std::make_unique<WorkerPool>(opt_.threads);
}

GridConflictDetector::~GridConflictDetector() = default;

namespace {

// Entry classes per cell: bit 0/1/2 set when the box started in an earlier cell along x/y/z.
constexpr std::uint32_t kClasses = 8;
// The pairs of different classes with no common bit (class 0 also pairs with itself).
constexpr std::pair<std::uint32_t, std::uint32_t> kPairings[] = {
    {0, 1}, {0, 2}, {0, 3}, {0, 4}, {0, 5}, {0, 6}, {0, 7},
    {1, 2}, {1, 4}, {1, 6}, {2, 4}, {2, 5}, {3, 4}};

// The cell of a coordinate (relative to the grid origin), clamped into [0, count). Monotone in x,
// and the one function used for the boxes' cell ranges and for the reference points, so that the
// reference point of two overlapping boxes always falls in a cell both boxes were binned into.
inline std::uint32_t bin_of(float x, float inv_cell, std::size_t count) {
  const float f = std::floor(x * inv_cell);
  if (!(f > 0)) return 0;
  const float top = static_cast<float>(count - 1);
  return static_cast<std::uint32_t>(f < top ? f : top);
}

inline bool boxes_overlap(const float* alo, const float* ahi, const float* blo, const float* bhi) {
  return (alo[0] <= bhi[0]) & (ahi[0] >= blo[0]) & (alo[1] <= bhi[1]) & (ahi[1] >= blo[1]) &
         (alo[2] <= bhi[2]) & (ahi[2] >= blo[2]);
}

}  // namespace

void GridConflictDetector::scan_slice(std::size_t k, const TrafficView& t, Scan& out) {
  const std::size_t K = static_cast<std::size_t>(opt_.time_slices);
  const std::size_t m = slots_.size();
  const std::size_t volume = nx_ * ny_ * nz_;
  const std::size_t n_groups = volume * kClasses;
  // Two passes over the UAVs' boxes of this slice: count the (cell, class) groups, then fill
  // them (a counting sort; items of a group stay in ascending UAV order). The class of an entry
  // says on which axes its box started in an earlier cell.
  const auto for_each_entry = [&](auto&& f) {
    for (std::size_t a = 0; a < m; ++a) {
      const Box& box = box_[a * K + k];
      std::uint32_t b0[3], b1[3];
      for (int ax = 0; ax < 3; ++ax) {
        const float inv = ax < 2 ? inv_cell_h_ : inv_cell_v_;
        const std::size_t cnt = ax == 0 ? nx_ : ax == 1 ? ny_ : nz_;
        b0[ax] = bin_of(box.lo[ax], inv, cnt);
        b1[ax] = bin_of(box.hi[ax], inv, cnt);
      }
      for (std::uint32_t iz = b0[2]; iz <= b1[2]; ++iz)
        for (std::uint32_t iy = b0[1]; iy <= b1[1]; ++iy)
          for (std::uint32_t ix = b0[0]; ix <= b1[0]; ++ix) {
            const std::uint32_t cls =
                (ix != b0[0] ? 1u : 0u) | (iy != b0[1] ? 2u : 0u) | (iz != b0[2] ? 4u : 0u);
            f(static_cast<std::uint32_t>(a),
              static_cast<std::uint32_t>(((iz * ny_ + iy) * nx_ + ix) * kClasses + cls), box);
          }
    }
  };
  auto& begin = out.cell_begin;
  begin.assign(n_groups + 1, 0);
  std::size_t n_entries = 0;
  for_each_entry([&](std::uint32_t, std::uint32_t g, const Box&) {
    ++begin[g + 1];
    ++n_entries;
  });
  for (std::size_t g = 0; g < n_groups; ++g) begin[g + 1] += begin[g];
  out.entries += n_entries;
  for (auto& v : out.cell_box) v.resize(n_entries);
  out.cell_uav.resize(n_entries);
  // begin[g] is the fill cursor, restored by shifting afterwards.
  for_each_entry([&](std::uint32_t a, std::uint32_t g, const Box& box) {
    const std::uint32_t q = begin[g]++;
    for (int c = 0; c < 3; ++c) {
      out.cell_box[c][q] = box.lo[c];
      out.cell_box[c + 3][q] = box.hi[c];
    }
    out.cell_uav[q] = a;
  });
  for (std::size_t g = n_groups; g > 0; --g) begin[g] = begin[g - 1];
  begin[0] = 0;

  // Tests item i against the items [jb, je) of the same cell and sends the overlapping pairs that
  // do not overlap in an earlier slice to the narrow phase.
  const auto test = [&](std::uint32_t i, std::uint32_t jb, std::uint32_t je) {
    const float lo[3] = {out.cell_box[0][i], out.cell_box[1][i], out.cell_box[2][i]};
    const float hi[3] = {out.cell_box[3][i], out.cell_box[4][i], out.cell_box[5][i]};
    const std::uint32_t cnt = je - jb;
    if (out.hits.size() < cnt) {
      out.hits.resize(cnt);
      out.hit_index.resize(cnt);
    }
    // Overlap flags (a vectorisable loop), then a branch-free compaction of the hits.
    overlap_mask(out.cell_box, jb, je, lo, hi, out.hits.data());
    out.visits += cnt;
    std::uint32_t n_hit = 0;
    for (std::uint32_t h = 0; h < cnt; ++h) {
      out.hit_index[n_hit] = h;
      n_hit += out.hits[h];
    }
    const std::uint32_t a = out.cell_uav[i];
    const Box* boxes_a = &box_[a * K];
    for (std::uint32_t q = 0; q < n_hit; ++q) {
      const std::uint32_t b = out.cell_uav[jb + out.hit_index[q]];
      // Only in the first slice where the two boxes overlap.
      const Box* boxes_b = &box_[b * K];
      bool earlier = false;
      for (std::size_t kk = 0; kk < k && !earlier; ++kk)
        earlier = boxes_overlap(boxes_a[kk].lo, boxes_a[kk].hi, boxes_b[kk].lo, boxes_b[kk].hi);
      if (earlier) continue;
      ++out.candidates;
      // Lower slot first, exactly as the all-pairs detector evaluates the pair.
      const bool fwd = slots_[a] < slots_[b];
      const std::uint32_t lo_a = fwd ? a : b, hi_a = fwd ? b : a;
      PairGeometry g;
      if (narrow_phase(pos_[lo_a], vel_[lo_a], pos_[hi_a], vel_[hi_a], sep_, g)) {
        const std::uint32_t s0 = slots_[lo_a], s1 = slots_[hi_a];
        out.found.push_back({s0, s1, t.ids[s0], t.ids[s1], g});
      }
    }
  };
  // A pair is examined in the cell of its reference point (the lower corner of the two boxes'
  // intersection), i.e. where, on every axis, at least one of the two boxes starts: classes with
  // no common bit. Class 0 pairs with itself; the other pairings are between two classes.
  for (std::size_t c = 0; c < volume; ++c) {
    const std::uint32_t* group = &begin[c * kClasses];  // kClasses + 1 bounds
    if (group[kClasses] - group[0] < 2) continue;
    for (std::uint32_t i = group[0]; i + 1 < group[1]; ++i) test(i, i + 1, group[1]);
    for (const auto& [ca, cb] : kPairings) {
      if (group[ca] == group[ca + 1] || group[cb] == group[cb + 1]) continue;
      for (std::uint32_t i = group[ca]; i < group[ca + 1]; ++i) test(i, group[cb], group[cb + 1]);
    }
  }
}

std::span<const Conflict> GridConflictDetector::detect(const TrafficView& t) {
  out_.clear();
  stats_ = {};
  slots_.clear();
  const std::size_t n = t.size();
  double vmax_h = 0, vmax_v = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (!slot_active(t, s)) continue;
    slots_.push_back(static_cast<std::uint32_t>(s));
    const auto& v = t.vel_mps[s];
    vmax_h = std::max({vmax_h, std::abs(v.x()), std::abs(v.y())});
    vmax_v = std::max(vmax_v, std::abs(v.z()));
  }
  const std::size_t m = slots_.size();
  stats_.active = m;
  if (m < 2 || !valid_zone(sep_)) return out_;

  const std::size_t K = static_cast<std::size_t>(opt_.time_slices);
  const double T = std::max(0.0, sep_.lookahead_s);
  const double dt_slice = T / static_cast<double>(K);
  // Outward slack so that rounding in the narrow phase (and the float boxes) can never find a
  // pair the bins missed.
  const auto slack = [](double x) { return 1e-3 + 1e-6 * std::abs(x); };
  const double half_h = 0.5 * sep_.rpz_m, half_v = 0.5 * sep_.hpz_m;

  // Bounds of all slice boxes.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
  for (std::uint32_t s : slots_) {
    const Eigen::Vector3d p0 = t.pos_m[s], p1 = t.pos_m[s] + t.vel_mps[s] * T;
    lo = lo.cwiseMin(p0.cwiseMin(p1));
    hi = hi.cwiseMax(p0.cwiseMax(p1));
  }
  const Eigen::Vector3d inflate{half_h, half_h, half_v};
  lo -= inflate + Eigen::Vector3d::Constant(1.0);
  hi += inflate + Eigen::Vector3d::Constant(1.0);

  double cell_h = opt_.cell_h_m > 0 ? opt_.cell_h_m : sep_.rpz_m + vmax_h * dt_slice + 0.01;
  double cell_v = opt_.cell_v_m > 0 ? opt_.cell_v_m : sep_.hpz_m;
  for (;;) {
    nx_ = static_cast<std::size_t>((hi.x() - lo.x()) / cell_h) + 1;
    ny_ = static_cast<std::size_t>((hi.y() - lo.y()) / cell_h) + 1;
    nz_ = static_cast<std::size_t>((hi.z() - lo.z()) / cell_v) + 1;
    const double cells = static_cast<double>(nx_) * ny_ * nz_ * K;
    if (cells <= static_cast<double>(opt_.max_cells)) break;
    const double grow = std::cbrt(cells / static_cast<double>(opt_.max_cells)) * 1.01;
    cell_h *= grow;
    cell_v *= grow;
  }
  inv_cell_h_ = static_cast<float>(1.0 / cell_h);
  inv_cell_v_ = static_cast<float>(1.0 / cell_v);
  const std::size_t volume = nx_ * ny_ * nz_;
  const std::size_t n_cells = volume * K;
  stats_.cells = n_cells;
  stats_.cell_h_m = cell_h;
  stats_.cell_v_m = cell_v;

  // Spatial order: the UAVs sorted by the cell of their current position (ties by slot), so that
  // consecutive UAVs touch neighbouring cell lists and states (cache locality). The output is
  // put back in slot order at the end.
  order_key_.resize(m);
  for (std::size_t a = 0; a < m; ++a) {
    const Eigen::Vector3d& p = t.pos_m[slots_[a]];
    const std::uint64_t c =
        (std::uint64_t{bin_of(static_cast<float>(p.z() - lo.z()), inv_cell_v_, nz_)} * ny_ +
         bin_of(static_cast<float>(p.y() - lo.y()), inv_cell_h_, ny_)) *
            nx_ +
        bin_of(static_cast<float>(p.x() - lo.x()), inv_cell_h_, nx_);
    order_key_[a] = (c << 32) | slots_[a];
  }
  std::sort(order_key_.begin(), order_key_.end());
  pos_.resize(m);
  vel_.resize(m);
  for (std::size_t a = 0; a < m; ++a) {
    slots_[a] = static_cast<std::uint32_t>(order_key_[a] & 0xffffffffu);
    pos_[a] = t.pos_m[slots_[a]];
    vel_[a] = t.vel_mps[slots_[a]];
  }

  // Each UAV's slice boxes (float, rounded out by the slack).
  box_.resize(m * K);
  for (std::size_t a = 0; a < m; ++a) {
    const Eigen::Vector3d& p = pos_[a];
    const Eigen::Vector3d& v = vel_[a];
    for (std::size_t k = 0; k < K; ++k) {
      const double t0 = dt_slice * static_cast<double>(k);
      const double t1 = dt_slice * static_cast<double>(k + 1);
      Box& box = box_[a * K + k];
      for (int ax = 0; ax < 3; ++ax) {
        const double q0 = p[ax] + v[ax] * t0, q1 = p[ax] + v[ax] * t1;
        const double half = ax < 2 ? half_h : half_v;
        const double rmin = std::min(q0, q1) - lo[ax], rmax = std::max(q0, q1) - lo[ax];
        box.lo[ax] = static_cast<float>(rmin - half - slack(rmin));
        box.hi[ax] = static_cast<float>(rmax + half + slack(rmax));
      }
    }
  }

  // The slices are independent (each has its own grid, and a pair is taken in its first
  // overlapping slice only): the workers take contiguous runs of slices, each with its own
  // grid buffers, so the working set of one slice stays small.
  const std::size_t workers =
      pool_ && m >= 1024 ? std::min<std::size_t>(static_cast<std::size_t>(pool_->size()), K) : 1;
  scans_.resize(std::max(scans_.size(), workers));
  for (auto& sc : scans_) {
    sc.found.clear();
    sc.visits = sc.candidates = sc.entries = 0;
  }
  const auto work = [&](std::size_t w) {
    for (std::size_t k = K * w / workers; k < K * (w + 1) / workers; ++k)
      scan_slice(k, t, scans_[w]);
  };
  if (workers == 1)
    work(0);
  else
    pool_->run([&](int w) {
      if (static_cast<std::size_t>(w) < workers) work(static_cast<std::size_t>(w));
    });
  for (std::size_t w = 0; w < workers; ++w) stats_.entries += scans_[w].entries;

  // Back to slot order: a counting sort on slot_a, then each (short) bucket by slot_b. The pairs
  // are unique, so the order does not depend on which worker found what.
  std::size_t total_found = 0, candidates = 0, visits = 0;
  bucket_.assign(n + 1, 0);
  for (std::size_t k = 0; k < workers; ++k) {
    total_found += scans_[k].found.size();
    candidates += scans_[k].candidates;
    visits += scans_[k].visits;
    for (const Conflict& c : scans_[k].found) ++bucket_[c.slot_a + 1];
  }
  for (std::size_t s = 0; s < n; ++s) bucket_[s + 1] += bucket_[s];
  // Keys (slot_b << 32 | worker << 28 | index in that worker's list), bucketed by slot_a, then
  // each short bucket sorted on the keys themselves (no pointer chasing).
  if (total_found >= (std::size_t{1} << 28) || workers > 16) std::abort();
  sorted_.resize(total_found);
  for (std::size_t k = 0; k < workers; ++k) {
    const auto& found = scans_[k].found;
    for (std::size_t i = 0; i < found.size(); ++i)
      sorted_[bucket_[found[i].slot_a]++] = (std::uint64_t{found[i].slot_b} << 32) | (k << 28) | i;
  }
  std::uint32_t start = 0;
  for (std::size_t s = 0; s < n; ++s) {
    const std::uint32_t end = bucket_[s];
    if (end - start > 1) std::sort(sorted_.begin() + start, sorted_.begin() + end);
    start = end;
  }
  out_.reserve(total_found);
  for (std::uint64_t key : sorted_)
    out_.push_back(scans_[(key >> 28) & 0xfu].found[key & 0x0fffffffu]);
  stats_.candidates = candidates;
  stats_.visits = visits;
  return out_;
}

}  // namespace skylane::traffic
