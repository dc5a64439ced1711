#include "skylane/traffic/conflict_detector.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

// The intrusion interval of the relative motion d + dv t (b relative to a): the one
// implementation behind intrusion_interval() and both detectors' narrow phase, inlined into their
// loops. Returns false when the zones never overlap (touching is no intrusion).
inline bool intrusion_core(double dx, double dy, double dz, double dvx, double dvy, double dvz,
                           double rpz_m, double hpz_m, double& t_in_s, double& t_out_s) {
  // Horizontal: |d + dv t|^2 < rpz^2, a t^2 + 2 b t + c < 0.
  const double a = dvx * dvx + dvy * dvy;
  const double b = dx * dvx + dy * dvy;
  const double c = dx * dx + dy * dy - rpz_m * rpz_m;
  double h_in = -kInf, h_out = kInf;
  if (a > 0) {
    const double disc = b * b - a * c;
    if (!(disc > 0)) return false;  // never closer than rpz (touching is no intrusion)
    const double sq = std::sqrt(disc);
    h_in = (-b - sq) / a;
    h_out = (-b + sq) / a;
  } else if (!(c < 0)) {
    return false;  // same horizontal velocity, outside the zone
  }
  // Vertical: |dz + dvz t| < hpz.
  double v_in = -kInf, v_out = kInf;
  if (dvz != 0) {
    const double t1 = (-hpz_m - dz) / dvz, t2 = (hpz_m - dz) / dvz;
    v_in = std::min(t1, t2);
    v_out = std::max(t1, t2);
  } else if (!(std::abs(dz) < hpz_m)) {
    return false;
  }
  t_in_s = std::max(h_in, v_in);
  t_out_s = std::min(h_out, v_out);
  return t_in_s < t_out_s;
}

// The narrow-phase decision on relative states (d = pos_b - pos_a, dv = vel_b - vel_a; row c of
// pair q at rel[c][q], rows dx, dy, dz, dvx, dvy, dvz): ok[q] = 1 when the pair is in LoS now, or
// its intrusion interval meets [0, lookahead]. The one decision of both detectors and
// evaluate_pair(). It computes what intrusion_core() computes, with the same operations in the
// same order (so the same roundings), but branch-free over a batch: candidates' outcomes are
// unpredictable, and with SSE2 two pairs go through each instruction. The rows must have room for
// n + 1 values (an odd batch is padded with a copy of its last pair).
void accept_batch(double* const (&rel)[6], std::uint32_t n, const SeparationSpec& sep,
                  std::uint32_t* __restrict ok) {
  if (n == 0) return;
#if defined(__SSE2__)
  if (n % 2 != 0)
    for (int c = 0; c < 6; ++c) rel[c][n] = rel[c][n - 1];
  const __m128d zero = _mm_setzero_pd(), one = _mm_set1_pd(1.0);
  const __m128d sign = _mm_set1_pd(-0.0);
  const __m128d inf = _mm_set1_pd(kInf), minus_inf = _mm_set1_pd(-kInf);
  const __m128d rpz2 = _mm_set1_pd(sep.rpz_m * sep.rpz_m);
  const __m128d hpz = _mm_set1_pd(sep.hpz_m), minus_hpz = _mm_set1_pd(-sep.hpz_m);
  const __m128d horizon = _mm_set1_pd(sep.lookahead_s);
  const auto blend = [](__m128d m, __m128d yes, __m128d no) {
    return _mm_or_pd(_mm_and_pd(m, yes), _mm_andnot_pd(m, no));
  };
  for (std::uint32_t q = 0; q < n; q += 2) {
    const __m128d dx = _mm_loadu_pd(rel[0] + q), dy = _mm_loadu_pd(rel[1] + q);
    const __m128d dz = _mm_loadu_pd(rel[2] + q), dvx = _mm_loadu_pd(rel[3] + q);
    const __m128d dvy = _mm_loadu_pd(rel[4] + q), dvz = _mm_loadu_pd(rel[5] + q);
    const __m128d h2 = _mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy));
    const __m128d dist_v = _mm_andnot_pd(sign, dz);
    const __m128d in_h = _mm_cmplt_pd(h2, rpz2), in_v = _mm_cmplt_pd(dist_v, hpz);
    // Horizontal: a t^2 + 2 b t + c < 0.
    const __m128d a = _mm_add_pd(_mm_mul_pd(dvx, dvx), _mm_mul_pd(dvy, dvy));
    const __m128d b = _mm_add_pd(_mm_mul_pd(dx, dvx), _mm_mul_pd(dy, dvy));
    const __m128d c = _mm_sub_pd(h2, rpz2);
    const __m128d disc = _mm_sub_pd(_mm_mul_pd(b, b), _mm_mul_pd(a, c));
    const __m128d moving_h = _mm_cmpgt_pd(a, zero);
    const __m128d sq = _mm_sqrt_pd(_mm_max_pd(disc, zero));
    const __m128d a_safe = blend(moving_h, a, one);
    const __m128d minus_b = _mm_xor_pd(b, sign);
    const __m128d h_in = blend(moving_h, _mm_div_pd(_mm_sub_pd(minus_b, sq), a_safe), minus_inf);
    const __m128d h_out = blend(moving_h, _mm_div_pd(_mm_add_pd(minus_b, sq), a_safe), inf);
    const __m128d h_ok = blend(moving_h, _mm_cmpgt_pd(disc, zero), _mm_cmplt_pd(c, zero));
    // Vertical: |dz + dvz t| < hpz.
    const __m128d moving_v = _mm_cmpneq_pd(dvz, zero);
    const __m128d dvz_safe = blend(moving_v, dvz, one);
    const __m128d t1 = _mm_div_pd(_mm_sub_pd(minus_hpz, dz), dvz_safe);
    const __m128d t2 = _mm_div_pd(_mm_sub_pd(hpz, dz), dvz_safe);
    const __m128d v_in = blend(moving_v, _mm_min_pd(t1, t2), minus_inf);
    const __m128d v_out = blend(moving_v, _mm_max_pd(t1, t2), inf);
    const __m128d v_ok = _mm_or_pd(moving_v, in_v);
    const __m128d t_in = _mm_max_pd(h_in, v_in), t_out = _mm_min_pd(h_out, v_out);
    // Outside the horizontal zone and not closing: both roots <= 0 (its own term, so the decision
    // never rests on the roots' rounding there).
    const __m128d closing = _mm_or_pd(in_h, _mm_cmpnge_pd(b, zero));
    const __m128d future = _mm_and_pd(
        _mm_and_pd(_mm_and_pd(h_ok, v_ok), _mm_and_pd(closing, _mm_cmplt_pd(t_in, t_out))),
        _mm_and_pd(_mm_cmplt_pd(t_in, horizon), _mm_cmpgt_pd(t_out, zero)));
    const int bits = _mm_movemask_pd(_mm_or_pd(_mm_and_pd(in_h, in_v), future));
    ok[q] = static_cast<std::uint32_t>(bits & 1);
    if (q + 1 < n) ok[q + 1] = static_cast<std::uint32_t>(bits >> 1);
  }
#else
  const double rpz = sep.rpz_m, hpz = sep.hpz_m;
  for (std::uint32_t q = 0; q < n; ++q) {
    const double dx = rel[0][q], dy = rel[1][q], dz = rel[2][q];
    const double dvx = rel[3][q], dvy = rel[4][q], dvz = rel[5][q];
    const double h2 = dx * dx + dy * dy;
    const bool in_h = h2 < rpz * rpz, in_v = std::abs(dz) < hpz;
    const double a = dvx * dvx + dvy * dvy;
    const double b = dx * dvx + dy * dvy;
    const double c = h2 - rpz * rpz;
    const double disc = b * b - a * c;
    const bool moving_h = a > 0;
    const double sq = std::sqrt(disc > 0 ? disc : 0.0);
    const double a_safe = moving_h ? a : 1.0;
    const double h_in = moving_h ? (-b - sq) / a_safe : -kInf;
    const double h_out = moving_h ? (-b + sq) / a_safe : kInf;
    const bool h_ok = moving_h ? disc > 0 : c < 0;
    const bool moving_v = dvz != 0;
    const double dvz_safe = moving_v ? dvz : 1.0;
    const double t1 = (-hpz - dz) / dvz_safe, t2 = (hpz - dz) / dvz_safe;
    const double v_in = moving_v ? std::min(t1, t2) : -kInf;
    const double v_out = moving_v ? std::max(t1, t2) : kInf;
    const bool v_ok = moving_v | in_v;
    const double t_in = std::max(h_in, v_in), t_out = std::min(h_out, v_out);
    const bool closing = in_h | !(b >= 0);
    const bool future =
        h_ok & v_ok & closing & (t_in < t_out) & (t_in < sep.lookahead_s) & (t_out > 0);
    ok[q] = static_cast<std::uint32_t>((in_h & in_v) | future);
  }
#endif
}

// The geometry of an accepted pair, from the same relative state.
inline void pair_geometry(double dx, double dy, double dz, double dvx, double dvy, double dvz,
                          const SeparationSpec& sep, PairGeometry& g) {
  const double h2 = dx * dx + dy * dy;
  const double dist_v = std::abs(dz);
  g.los = h2 < sep.rpz_m * sep.rpz_m && dist_v < sep.hpz_m;
  g.dist_h_m = std::sqrt(h2);
  g.dist_v_m = dist_v;
  // In LoS by the direct test but not by the quadratic (rounding at the boundary): a zero-length
  // intrusion at t = 0.
  double t_in = 0, t_out = 0;
  if (!intrusion_core(dx, dy, dz, dvx, dvy, dvz, sep.rpz_m, sep.hpz_m, t_in, t_out))
    t_in = t_out = 0;
  g.t_in_s = t_in;
  g.t_out_s = t_out;
  const double a = dvx * dvx + dvy * dvy;
  const double b = dx * dvx + dy * dvy;
  g.tcpa_s = a > 0 ? std::clamp(-b / a, 0.0, sep.lookahead_s) : 0.0;
  const double cx = dx + dvx * g.tcpa_s, cy = dy + dvy * g.tcpa_s;
  g.dcpa_m = std::sqrt(cx * cx + cy * cy);
}

// The conflict record of the pair (a, b) of a view, lower slot first.
inline Conflict make_conflict(const TrafficView& t, std::uint32_t a, std::uint32_t b,
                              const SeparationSpec& sep) {
  const Eigen::Vector3d& pa = t.pos_m[a];
  const Eigen::Vector3d& pb = t.pos_m[b];
  const Eigen::Vector3d& va = t.vel_mps[a];
  const Eigen::Vector3d& vb = t.vel_mps[b];
  Conflict c{a, b, t.ids[a], t.ids[b], {}};
  pair_geometry(pb.x() - pa.x(), pb.y() - pa.y(), pb.z() - pa.z(), vb.x() - va.x(), vb.y() - va.y(),
                vb.z() - va.z(), sep, c.geo);
  return c;
}

}  // namespace

std::optional<IntrusionInterval> intrusion_interval(const Eigen::Vector3d& rel_pos_m,
                                                    const Eigen::Vector3d& rel_vel_mps,
                                                    double rpz_m, double hpz_m) {
  IntrusionInterval iv{};
  if (!intrusion_core(rel_pos_m.x(), rel_pos_m.y(), rel_pos_m.z(), rel_vel_mps.x(), rel_vel_mps.y(),
                      rel_vel_mps.z(), rpz_m, hpz_m, iv.t_in_s, iv.t_out_s))
    return std::nullopt;
  return iv;
}

std::optional<PairGeometry> evaluate_pair(const Eigen::Vector3d& pos_a_m,
                                          const Eigen::Vector3d& vel_a_mps,
                                          const Eigen::Vector3d& pos_b_m,
                                          const Eigen::Vector3d& vel_b_mps,
                                          const SeparationSpec& sep) {
  const Eigen::Vector3d d = pos_b_m - pos_a_m;
  const Eigen::Vector3d dv = vel_b_mps - vel_a_mps;
  double rows[6][2] = {{d.x()}, {d.y()}, {d.z()}, {dv.x()}, {dv.y()}, {dv.z()}};
  double* const rel[6] = {rows[0], rows[1], rows[2], rows[3], rows[4], rows[5]};
  std::uint32_t ok[2] = {0, 0};
  accept_batch(rel, 1, sep, ok);
  if (!ok[0]) return std::nullopt;
  PairGeometry g;
  pair_geometry(d.x(), d.y(), d.z(), dv.x(), dv.y(), dv.z(), sep, g);
  return g;
}

std::span<const Conflict> BruteForceConflictDetector::detect(const TrafficView& t) {
  out_.clear();
  if (!valid_zone(sep_)) return out_;
  // Pairs in batches through the same decision as the grid's narrow phase.
  constexpr std::uint32_t kRows = 256;
  for (auto& row : rel_) row.resize(kRows + 1);
  other_.resize(kRows);
  accepted_.resize(kRows);
  double* const rel[6] = {rel_[0].data(), rel_[1].data(), rel_[2].data(),
                          rel_[3].data(), rel_[4].data(), rel_[5].data()};
  const std::size_t n = t.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!slot_active(t, i)) continue;
    const Eigen::Vector3d& pa = t.pos_m[i];
    const Eigen::Vector3d& va = t.vel_mps[i];
    std::uint32_t count = 0;
    const auto flush = [&] {
      accept_batch(rel, count, sep_, accepted_.data());
      for (std::uint32_t q = 0; q < count; ++q)
        if (accepted_[q])
          out_.push_back(make_conflict(t, static_cast<std::uint32_t>(i), other_[q], sep_));
      count = 0;
    };
    for (std::size_t j = i + 1; j < n; ++j) {
      if (!slot_active(t, j)) continue;
      const Eigen::Vector3d& pb = t.pos_m[j];
      const Eigen::Vector3d& vb = t.vel_mps[j];
      rel[0][count] = pb.x() - pa.x();
      rel[1][count] = pb.y() - pa.y();
      rel[2][count] = pb.z() - pa.z();
      rel[3][count] = vb.x() - va.x();
      rel[4][count] = vb.y() - va.y();
      rel[5][count] = vb.z() - va.z();
      other_[count] = static_cast<std::uint32_t>(j);
      if (++count == kRows) flush();
    }
    flush();
  }
  return out_;
}

GridConflictDetector::GridConflictDetector(SeparationSpec sep, GridOptions opt)
    : sep_(sep), opt_(opt) {
  opt_.time_slices = std::max(1, opt_.time_slices);
  opt_.threads = std::max(1, opt_.threads);
  if (opt_.pool)  // shared: a pointer that owns nothing
    pool_ = std::shared_ptr<WorkerPool>(std::shared_ptr<WorkerPool>(), opt_.pool);
  else if (opt_.threads > 1)
    pool_ = std::make_unique<WorkerPool>(opt_.threads);
}

GridConflictDetector::~GridConflictDetector() = default;

namespace {

// The class of a cell entry: bit 0/1/2 set when the box started in an earlier cell along x/y/z.
// Two entries of a cell are paired there only when their classes have no bit in common: then on
// every axis one of the two boxes starts in this cell, so it holds the lower corner of the boxes'
// intersection (the pair's reference point, in exactly one cell).
// The cell of a coordinate (relative to the grid origin), clamped into [0, count). Monotone in x,
// and the one function used for the boxes' cell ranges and for the reference points, so that the
// reference point of two overlapping boxes always falls in a cell both boxes were binned into.
// The set lanes of a 4-bit mask, in order (the rest 0), and their count: a branch-free append.
struct Lanes {
  std::uint32_t lane[4];
  std::uint32_t count;
};
constexpr std::array<Lanes, 16> kLanes = [] {
  std::array<Lanes, 16> t{};
  for (std::uint32_t m = 0; m < 16; ++m)
    for (std::uint32_t b = 0; b < 4; ++b)
      if (m & (1u << b)) t[m].lane[t[m].count++] = b;
  return t;
}();

// Spare columns at the end of a slice grid's rows (loads of the 4-wide scan past the last entry).
constexpr std::size_t kPad = 4;

inline std::uint32_t bin_of(float x, float inv_cell, std::size_t count) {
  const float f = std::floor(x * inv_cell);
  if (!(f > 0)) return 0;
  const float top = static_cast<float>(count - 1);
  return static_cast<std::uint32_t>(f < top ? f : top);
}

}  // namespace

void GridConflictDetector::build_slice(std::size_t k) {
  const std::size_t m = slots_.size();
  const std::size_t n_groups = nx_ * ny_ * nz_;
  const float* bk = &box_[k * 6 * m];  // row c of UAV a at bk[c * m + a]
  // Two passes over the UAVs' boxes of this slice: count the cells' entries, then fill them (a
  // counting sort; the entries of a cell stay in ascending UAV order).
  const auto for_each_entry = [&](auto&& f) {
    for (std::size_t a = 0; a < m; ++a) {
      std::uint32_t b0[3], b1[3];
      for (int ax = 0; ax < 3; ++ax) {
        const float inv = ax < 2 ? inv_cell_h_ : inv_cell_v_;
        const std::size_t cnt = ax == 0 ? nx_ : ax == 1 ? ny_ : nz_;
        b0[ax] = bin_of(bk[ax * m + a], inv, cnt);
        b1[ax] = bin_of(bk[(ax + 3) * m + a], inv, cnt);
      }
      for (std::uint32_t iz = b0[2]; iz <= b1[2]; ++iz)
        for (std::uint32_t iy = b0[1]; iy <= b1[1]; ++iy)
          for (std::uint32_t ix = b0[0]; ix <= b1[0]; ++ix) {
            const std::uint32_t cls =
                (ix != b0[0] ? 1u : 0u) | (iy != b0[1] ? 2u : 0u) | (iz != b0[2] ? 4u : 0u);
            f(a, (iz * ny_ + iy) * nx_ + ix, cls);
          }
    }
  };
  SliceGrid& grid = grids_[k];
  auto& begin = grid.begin;
  begin.assign(n_groups + 1, 0);
  std::size_t n_entries = 0;
  for_each_entry([&](std::size_t, std::size_t g, std::uint32_t) {
    ++begin[g + 1];
    ++n_entries;
  });
  for (std::size_t g = 0; g < n_groups; ++g) begin[g + 1] += begin[g];
  grid.entries = n_entries;
  // The rows of slices 0..k are the first 6 (k + 1) rows of box_. Each row has kPad spare
  // columns at its end so that the 4-wide scan may load past a cell's last entry.
  const std::size_t rows = 6 * (k + 1);
  const std::size_t stride = n_entries + kPad;
  grid.stride = stride;
  grid.box.resize(rows * stride);
  grid.uav.resize(n_entries);
  grid.cls.resize(stride);
  std::fill(grid.cls.begin() + static_cast<std::ptrdiff_t>(n_entries), grid.cls.end(), 0u);
  // begin[g] is the fill cursor, restored by shifting afterwards.
  std::uint32_t* __restrict uav = grid.uav.data();
  std::uint32_t* __restrict cls_of = grid.cls.data();
  for_each_entry([&](std::size_t a, std::size_t g, std::uint32_t cls) {
    const std::uint32_t q = begin[g]++;
    uav[q] = static_cast<std::uint32_t>(a);
    cls_of[q] = cls;
  });
  for (std::size_t g = n_groups; g > 0; --g) begin[g] = begin[g - 1];
  begin[0] = 0;
  // The boxes, row by row: sequential writes, gathers from one row of box_ (m floats) at a time.
  for (std::size_t c = 0; c < rows; ++c) {
    const float* __restrict src = &box_[c * m];
    float* __restrict dst = &grid.box[c * stride];
    for (std::size_t q = 0; q < n_entries; ++q) dst[q] = src[uav[q]];
    for (std::size_t q = n_entries; q < stride; ++q) dst[q] = 0;
  }
}

void GridConflictDetector::flush(Scan& out) const {
  // The batch's relative states (gathers), then the branch-free decision over the batch as one
  // loop the compiler vectorises, then the accepted pairs' keys.
  const std::uint32_t n = out.n_cand;
  if (out.accepted.size() < n) {
    for (auto& row : out.rel) row.resize(n + 1);
    out.accepted.resize(n);
  }
  double* const rel[6] = {out.rel[0].data(), out.rel[1].data(), out.rel[2].data(),
                          out.rel[3].data(), out.rel[4].data(), out.rel[5].data()};
  const double* __restrict st[6] = {state_[0].data(), state_[1].data(), state_[2].data(),
                                    state_[3].data(), state_[4].data(), state_[5].data()};
  const std::uint32_t* __restrict cand_lo = out.cand_lo.data();
  const std::uint32_t* __restrict cand_hi = out.cand_hi.data();
  for (int c = 0; c < 6; ++c) {
    const double* __restrict row = st[c];
    double* __restrict dst = rel[c];
    for (std::uint32_t q = 0; q < n; ++q) dst[q] = row[cand_hi[q]] - row[cand_lo[q]];
  }
  std::uint32_t* __restrict ok = out.accepted.data();
  accept_batch(rel, n, sep_, ok);
  // Branch-free append (about a third of the candidates are accepted, unpredictably).
  if (out.keys.size() < out.n_keys + n)
    out.keys.resize(std::max(2 * out.keys.size(), out.n_keys + n));
  std::uint64_t* __restrict keys = out.keys.data();
  std::size_t n_keys = out.n_keys;
  const std::uint32_t* __restrict slots = slots_.data();
  for (std::uint32_t q = 0; q < n; ++q) {
    keys[n_keys] = (std::uint64_t{slots[cand_lo[q]]} << 32) | slots[cand_hi[q]];
    n_keys += ok[q];
  }
  out.n_keys = n_keys;
  out.n_cand = 0;
}

void GridConflictDetector::scan_cells(std::size_t k, std::size_t c0, std::size_t c1, Scan& out) {
  const SliceGrid& grid = grids_[k];
  const std::size_t stride = grid.stride;
  const float* __restrict box = grid.box.data();
  const std::uint32_t* __restrict cls = grid.cls.data();
  // The boxes of entries i and j overlap in slice kk (rows of slice kk of this grid).
  const auto overlap = [&](std::size_t kk, std::uint32_t i, std::uint32_t j) {
    const float* r = box + 6 * kk * stride;
    return (r[i] <= r[3 * stride + j]) & (r[3 * stride + i] >= r[j]) &
           (r[stride + i] <= r[4 * stride + j]) & (r[4 * stride + i] >= r[stride + j]) &
           (r[2 * stride + i] <= r[5 * stride + j]) & (r[5 * stride + i] >= r[2 * stride + j]);
  };
  const float* __restrict lx = box + 6 * k * stride;
  const float* __restrict ly = lx + stride;
  const float* __restrict lz = lx + 2 * stride;
  const float* __restrict hx = lx + 3 * stride;
  const float* __restrict hy = lx + 4 * stride;
  const float* __restrict hz = lx + 5 * stride;
  // Tests entry i against the entries [jb, je) of the same cell: box overlap in this slice and
  // no class bit in common (the reference point is here), four entries per step with SSE2. The
  // hits are appended branch-free (about one entry in ten is a hit, unpredictably), then those
  // whose boxes overlap in an earlier slice (taken there) are dropped, branch-free as well, and
  // the rest are the narrow phase's candidates.
  const auto test = [&](std::uint32_t i, std::uint32_t jb, std::uint32_t je) {
    out.visits += je - jb;
    if (out.hit.size() < je - jb + 4) out.hit.resize(2 * (je - jb) + 4);
    std::uint32_t* __restrict hit = out.hit.data();
    std::uint32_t n_hit = 0;
    std::uint32_t j = jb;
#if defined(__SSE2__)
    const __m128 lox = _mm_set1_ps(lx[i]), loy = _mm_set1_ps(ly[i]), loz = _mm_set1_ps(lz[i]);
    const __m128 hix = _mm_set1_ps(hx[i]), hiy = _mm_set1_ps(hy[i]), hiz = _mm_set1_ps(hz[i]);
    const __m128i ci = _mm_set1_epi32(static_cast<int>(cls[i])), zero = _mm_setzero_si128();
    // Four lanes per step; the last step's lanes past je (the next cell's entries, or the spare
    // columns) are masked off.
    for (; j < je; j += 4) {
      const __m128 mx = _mm_and_ps(_mm_cmple_ps(_mm_loadu_ps(lx + j), hix),
                                   _mm_cmpge_ps(_mm_loadu_ps(hx + j), lox));
      const __m128 my = _mm_and_ps(_mm_cmple_ps(_mm_loadu_ps(ly + j), hiy),
                                   _mm_cmpge_ps(_mm_loadu_ps(hy + j), loy));
      const __m128 mz = _mm_and_ps(_mm_cmple_ps(_mm_loadu_ps(lz + j), hiz),
                                   _mm_cmpge_ps(_mm_loadu_ps(hz + j), loz));
      const __m128i cj = _mm_loadu_si128(reinterpret_cast<const __m128i*>(cls + j));
      const __m128 mc = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(cj, ci), zero));
      unsigned bits = static_cast<unsigned>(
          _mm_movemask_ps(_mm_and_ps(_mm_and_ps(mx, my), _mm_and_ps(mz, mc))));
      if (je - j < 4) bits &= (1u << (je - j)) - 1;
      const Lanes& l = kLanes[bits];
      const __m128i lanes = _mm_loadu_si128(reinterpret_cast<const __m128i*>(l.lane));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(hit + n_hit),
                       _mm_add_epi32(_mm_set1_epi32(static_cast<int>(j)), lanes));
      n_hit += l.count;
    }
#endif
    for (; j < je; ++j) {
      hit[n_hit] = j;
      n_hit += overlap(k, i, j) & ((cls[j] & cls[i]) == 0);
    }
    if (out.cand_lo.size() < out.n_cand + n_hit) {
      out.cand_lo.resize(out.n_cand + n_hit);
      out.cand_hi.resize(out.n_cand + n_hit);
    }
    std::uint32_t* __restrict cand_lo = out.cand_lo.data();
    std::uint32_t* __restrict cand_hi = out.cand_hi.data();
    std::uint32_t n_cand = out.n_cand;
    const std::uint32_t a = grid.uav[i];
    const std::uint32_t slot_a = slots_[a];
    for (std::uint32_t q = 0; q < n_hit; ++q) {
      const std::uint32_t jq = hit[q];
      bool earlier = false;
      for (std::size_t kk = 0; kk < k; ++kk) earlier |= overlap(kk, i, jq);
      const std::uint32_t b = grid.uav[jq];
      // Lower slot first, exactly as the all-pairs detector evaluates the pair.
      const bool fwd = slot_a < slots_[b];
      cand_lo[n_cand] = fwd ? a : b;
      cand_hi[n_cand] = fwd ? b : a;
      n_cand += !earlier;
    }
    out.candidates += n_cand - out.n_cand;
    out.n_cand = n_cand;
    if (n_cand >= kBatch) flush(out);
  };
  // Every unordered pair of a cell's entries once; the class test keeps the pairs whose
  // reference point is in this cell.
  for (std::size_t c = c0; c < c1; ++c) {
    const std::uint32_t b = grid.begin[c], e = grid.begin[c + 1];
    for (std::uint32_t i = b; i + 1 < e; ++i) test(i, i + 1, e);
  }
  flush(out);
}

std::span<const Conflict> GridConflictDetector::detect(const TrafficView& t) {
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
  if (m < 2 || !valid_zone(sep_)) return {};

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
  stats_.cells = volume * K;
  stats_.cell_h_m = cell_h;
  stats_.cell_v_m = cell_v;

  // Spatial order: the UAVs sorted by the cell of their current position (a stable counting
  // sort, so ties stay in slot order), so that consecutive UAVs touch neighbouring cell lists
  // and states (cache locality). The output is put back in slot order at the end.
  cell_of_.resize(m);
  order_count_.assign(volume + 1, 0);
  for (std::size_t a = 0; a < m; ++a) {
    const Eigen::Vector3d& p = t.pos_m[slots_[a]];
    const std::uint32_t c = static_cast<std::uint32_t>(
        (std::size_t{bin_of(static_cast<float>(p.z() - lo.z()), inv_cell_v_, nz_)} * ny_ +
         bin_of(static_cast<float>(p.y() - lo.y()), inv_cell_h_, ny_)) *
            nx_ +
        bin_of(static_cast<float>(p.x() - lo.x()), inv_cell_h_, nx_));
    cell_of_[a] = c;
    ++order_count_[c + 1];
  }
  for (std::size_t c = 0; c < volume; ++c) order_count_[c + 1] += order_count_[c];
  for (auto& row : state_) row.resize(m);
  order_.resize(m);
  for (std::size_t a = 0; a < m; ++a) {
    const std::uint32_t s = slots_[a];
    const std::uint32_t q = order_count_[cell_of_[a]]++;
    const Eigen::Vector3d& p = t.pos_m[s];
    const Eigen::Vector3d& v = t.vel_mps[s];
    state_[0][q] = p.x();
    state_[1][q] = p.y();
    state_[2][q] = p.z();
    state_[3][q] = v.x();
    state_[4][q] = v.y();
    state_[5][q] = v.z();
    order_[q] = s;
  }
  slots_.swap(order_);

  // Each UAV's slice boxes (float, rounded out by the slack), SoA rows (k, c).
  box_.resize(K * 6 * m);
  for (std::size_t k = 0; k < K; ++k) {
    const double t0 = dt_slice * static_cast<double>(k);
    const double t1 = dt_slice * static_cast<double>(k + 1);
    for (int ax = 0; ax < 3; ++ax) {
      const double* p = state_[ax].data();
      const double* v = state_[ax + 3].data();
      const double half = ax < 2 ? half_h : half_v;
      const double origin = lo[ax];
      float* blo = &box_[(k * 6 + static_cast<std::size_t>(ax)) * m];
      float* bhi = &box_[(k * 6 + static_cast<std::size_t>(ax) + 3) * m];
      for (std::size_t a = 0; a < m; ++a) {
        const double q0 = p[a] + v[a] * t0, q1 = p[a] + v[a] * t1;
        const double rmin = std::min(q0, q1) - origin, rmax = std::max(q0, q1) - origin;
        blo[a] = static_cast<float>(rmin - half - slack(rmin));
        bhi[a] = static_cast<float>(rmax + half + slack(rmax));
      }
    }
  }

  const std::size_t workers =
      pool_ && m >= 1024 ? static_cast<std::size_t>(pool_->size()) : std::size_t{1};
  // Phase 1: the slice grids (independent; worker w builds slices w, w + W, ...).
  grids_.resize(std::max(grids_.size(), K));
  const std::size_t builders = std::min(workers, K);
  if (builders == 1) {
    for (std::size_t k = 0; k < K; ++k) build_slice(k);
  } else {
    pool_->run([&](int w) {
      for (std::size_t k = static_cast<std::size_t>(w); k < K; k += builders) build_slice(k);
    });
  }
  for (std::size_t k = 0; k < K; ++k) stats_.entries += grids_[k].entries;

  // Phase 2: the (slice, cell) scans, in (slice, z, y) rows of nx cells. A pair is taken in one
  // cell of one slice only, so the rows are independent: each worker takes a contiguous run of
  // rows of about equal cost (entries squared).
  scans_.resize(std::max(scans_.size(), workers));
  for (auto& sc : scans_) {
    for (auto& row : sc.rel) row.resize(kBatch + 1);
    sc.cand_lo.resize(kBatch);
    sc.cand_hi.resize(kBatch);
    sc.accepted.resize(kBatch);
    sc.n_cand = 0;
    sc.n_keys = 0;
    sc.visits = sc.candidates = 0;
  }
  const std::size_t rows_per_slice = nz_ * ny_, n_rows = K * rows_per_slice;
  const auto scan_rows = [&](std::size_t r0, std::size_t r1, Scan& sc) {
    for (std::size_t r = r0; r < r1; ++r) {
      const std::size_t k = r / rows_per_slice, row = r % rows_per_slice;
      scan_cells(k, row * nx_, (row + 1) * nx_, sc);
    }
  };
  if (workers == 1) {
    scan_rows(0, n_rows, scans_[0]);
  } else {
    cost_.resize(n_rows + 1);
    cost_[0] = 0;
    for (std::size_t r = 0; r < n_rows; ++r) {
      const std::size_t k = r / rows_per_slice, row = r % rows_per_slice;
      const std::uint32_t* begin = grids_[k].begin.data();
      double c = 0;
      for (std::size_t cell = row * nx_; cell < (row + 1) * nx_; ++cell) {
        const double e = begin[cell + 1] - begin[cell];
        c += 1 + e * e;
      }
      cost_[r + 1] = cost_[r] + c;
    }
    const auto row_at = [&](std::size_t w) {
      if (w == workers) return n_rows;
      const double target = cost_[n_rows] * static_cast<double>(w) / static_cast<double>(workers);
      return static_cast<std::size_t>(std::lower_bound(cost_.begin(), cost_.end(), target) -
                                      cost_.begin());
    };
    pool_->run([&](int w) {
      const auto ws = static_cast<std::size_t>(w);
      scan_rows(w == 0 ? 0 : row_at(ws), row_at(ws + 1), scans_[ws]);
    });
  }

  // Phase 3: the accepted pairs in (slot_a, slot_b) order: a counting sort on slot_a, then each
  // short bucket sorted on the keys themselves. The pairs are unique, so the order does not
  // depend on which worker found what.
  std::size_t total = 0;
  bucket_.assign(n + 1, 0);
  for (std::size_t w = 0; w < workers; ++w) {
    const Scan& sc = scans_[w];
    total += sc.n_keys;
    stats_.candidates += sc.candidates;
    stats_.visits += sc.visits;
    for (std::size_t q = 0; q < sc.n_keys; ++q) ++bucket_[(sc.keys[q] >> 32) + 1];
  }
  for (std::size_t s = 0; s < n; ++s) bucket_[s + 1] += bucket_[s];
  sorted_.resize(total);
  for (std::size_t w = 0; w < workers; ++w)
    for (std::size_t q = 0; q < scans_[w].n_keys; ++q) {
      const std::uint64_t key = scans_[w].keys[q];
      sorted_[bucket_[key >> 32]++] = key;
    }
  std::uint32_t start = 0;
  for (std::size_t s = 0; s < n; ++s) {
    const std::uint32_t end = bucket_[s];
    if (end - start > 1) std::sort(sorted_.begin() + start, sorted_.begin() + end);
    start = end;
  }

  // Phase 4: the output, with each pair's geometry, in contiguous shares. out_ only grows (its
  // first `total` records are this call's), so a warm detector writes each record once.
  if (out_.size() < total) out_.resize(total);
  WorkerPool::for_shares(workers > 1 ? pool_.get() : nullptr, total, 4096,
                         [&](int, std::size_t b, std::size_t e) {
                           for (std::size_t q = b; q < e; ++q) {
                             const std::uint64_t key = sorted_[q];
                             out_[q] = make_conflict(t, static_cast<std::uint32_t>(key >> 32),
                                                     static_cast<std::uint32_t>(key), sep_);
                           }
                         });
  return {out_.data(), total};
}

}  // namespace skylane::traffic
