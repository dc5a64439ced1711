#include "skylane/traffic/conflict_detector.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "narrow_phase.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

namespace skylane::traffic {
using namespace detail;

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
      put_relative(rel, count, t, i, j);
      other_[count] = static_cast<std::uint32_t>(j);
      if (++count == kRows) flush();
    }
    flush();
  }
  return out_;
}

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

// A cell's entries are grouped by class, in the order 0, 1, 6, 2, 5, 4, 3, 7 (kClassRank[cls] is
// the group of class cls), so that the classes each class must be paired with (no bit in common)
// follow it in one run: 0 with every later group, 1 with 6, 2 (and 4; 5 in between is dropped
// by the class test), 2 with 5 and 4, 4 with 3; 3, 5, 6 and 7 pair only with earlier groups.
// Pairs that can never share a reference point (both boxes started in an earlier cell along the
// same axis) are then not visited at all, about 3 in 10 of a cell's pairs.
constexpr std::size_t kClassGroups = 8;
constexpr std::array<std::uint32_t, 8> kClassRank = {0, 1, 3, 6, 5, 4, 2, 7};
constexpr std::array<std::uint32_t, 8> kClassOfRank = {0, 1, 6, 2, 5, 4, 3, 7};  // its inverse

// Spare columns at the end of a slice grid's rows (loads of the 8-wide scan past the last entry).
constexpr std::size_t kPad = 8;

// One slice's box rows and entry classes of a slice grid (SoA over the entries).
// The rows of the earlier slices 0..n_prev-1 start at `prev` (slice kk's row c at
// prev[(6 kk + c) stride]): a pair whose boxes overlap in one of them is taken there, not here.
struct BoxRows {
  const float *lx, *ly, *lz, *hx, *hy, *hz;
  const std::uint32_t* cls;
  const std::uint32_t* uav;  // (stride) each entry's UAV (spatial order), the scan's output
  const float* prev;
  std::size_t stride;
  std::uint32_t n_prev;
};

// The entries j in [jb, je) whose boxes overlap entry i's in the slice of `r`, whose class has
// no bit in common with i's (the pair's reference point is in this cell) and whose boxes overlap
// i's in none of the earlier slices (the pair's first slice is this one): their UAVs appended to
// hit in ascending entry order (hit has room for je - jb + kPad); returns their count. These are
// the narrow phase's candidates (i's UAV with each). Branch-free (about one entry in six is a
// hit, unpredictably): each step stores all lanes' UAVs compacted by the hit mask. The lanes past
// je (the next cell's entries, or the spare columns) are masked off. Exact float compares, so
// every variant returns the same hits.
std::uint32_t box_hits_scalar(const BoxRows& r, std::uint32_t i, std::uint32_t jb, std::uint32_t je,
                              std::uint32_t* __restrict hit) {
  std::uint32_t n_hit = 0;
  for (std::uint32_t j = jb; j < je; ++j) {
    hit[n_hit] = r.uav[j];
    bool earlier = false;
    for (std::uint32_t kk = 0; kk < r.n_prev; ++kk) {
      const float* p = r.prev + 6 * kk * r.stride;
      const std::size_t s = r.stride;
      earlier |= (p[j] <= p[3 * s + i]) & (p[3 * s + j] >= p[i]) & (p[s + j] <= p[4 * s + i]) &
                 (p[4 * s + j] >= p[s + i]) & (p[2 * s + j] <= p[5 * s + i]) &
                 (p[5 * s + j] >= p[2 * s + i]);
    }
    n_hit += (r.lx[j] <= r.hx[i]) & (r.hx[j] >= r.lx[i]) & (r.ly[j] <= r.hy[i]) &
             (r.hy[j] >= r.ly[i]) & (r.lz[j] <= r.hz[i]) & (r.hz[j] >= r.lz[i]) &
             ((r.cls[j] & r.cls[i]) == 0) & !earlier;
  }
  return n_hit;
}

#if defined(__SSE2__)
std::uint32_t box_hits_sse2(const BoxRows& r, std::uint32_t i, std::uint32_t jb, std::uint32_t je,
                            std::uint32_t* __restrict hit) {
  const __m128 lox = _mm_set1_ps(r.lx[i]), loy = _mm_set1_ps(r.ly[i]), loz = _mm_set1_ps(r.lz[i]);
  const __m128 hix = _mm_set1_ps(r.hx[i]), hiy = _mm_set1_ps(r.hy[i]), hiz = _mm_set1_ps(r.hz[i]);
  const __m128i ci = _mm_set1_epi32(static_cast<int>(r.cls[i])), zero = _mm_setzero_si128();
  std::uint32_t n_hit = 0;
  for (std::uint32_t j = jb; j < je; j += 4) {
    const __m128 mx = _mm_and_ps(_mm_cmple_ps(_mm_loadu_ps(r.lx + j), hix),
                                 _mm_cmpge_ps(_mm_loadu_ps(r.hx + j), lox));
    const __m128 my = _mm_and_ps(_mm_cmple_ps(_mm_loadu_ps(r.ly + j), hiy),
                                 _mm_cmpge_ps(_mm_loadu_ps(r.hy + j), loy));
    const __m128 mz = _mm_and_ps(_mm_cmple_ps(_mm_loadu_ps(r.lz + j), hiz),
                                 _mm_cmpge_ps(_mm_loadu_ps(r.hz + j), loz));
    const __m128i cj = _mm_loadu_si128(reinterpret_cast<const __m128i*>(r.cls + j));
    const __m128 mc = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(cj, ci), zero));
    __m128 keep = _mm_and_ps(_mm_and_ps(mx, my), _mm_and_ps(mz, mc));
    for (std::uint32_t kk = 0; kk < r.n_prev; ++kk) {
      const float* p = r.prev + 6 * kk * r.stride;
      const std::size_t s = r.stride;
      const __m128 ox = _mm_and_ps(_mm_cmple_ps(_mm_loadu_ps(p + j), _mm_set1_ps(p[3 * s + i])),
                                   _mm_cmpge_ps(_mm_loadu_ps(p + 3 * s + j), _mm_set1_ps(p[i])));
      const __m128 oy =
          _mm_and_ps(_mm_cmple_ps(_mm_loadu_ps(p + s + j), _mm_set1_ps(p[4 * s + i])),
                     _mm_cmpge_ps(_mm_loadu_ps(p + 4 * s + j), _mm_set1_ps(p[s + i])));
      const __m128 oz =
          _mm_and_ps(_mm_cmple_ps(_mm_loadu_ps(p + 2 * s + j), _mm_set1_ps(p[5 * s + i])),
                     _mm_cmpge_ps(_mm_loadu_ps(p + 5 * s + j), _mm_set1_ps(p[2 * s + i])));
      keep = _mm_andnot_ps(_mm_and_ps(_mm_and_ps(ox, oy), oz), keep);
    }
    unsigned bits = static_cast<unsigned>(_mm_movemask_ps(keep));
    if (je - j < 4) bits &= (1u << (je - j)) - 1;
    const Lanes& l = kLanes[bits];
    for (std::uint32_t b = 0; b < 4; ++b) hit[n_hit + b] = r.uav[j + l.lane[b]];
    n_hit += l.count;
  }
  return n_hit;
}
#endif

#if defined(__x86_64__) && defined(__GNUC__)
#define SKYLANE_HAVE_AVX2_SCAN 1
// The set lanes of an 8-bit mask, one byte each, in order (the rest 0).
constexpr std::array<std::uint64_t, 256> kLanes8 = [] {
  std::array<std::uint64_t, 256> t{};
  for (std::uint32_t m = 0; m < 256; ++m) {
    int k = 0;
    for (std::uint32_t b = 0; b < 8; ++b)
      if (m & (1u << b)) t[m] |= std::uint64_t{b} << (8 * k++);
  }
  return t;
}();

// Eight lanes per step, compiled for AVX2 and chosen at run time (box_hits()). kPrev: the
// number of earlier slices, 0, 1 or more (2): a loop of its own for each (slice 1 of the default
// two tests slice 0 only), which keeps the loop's pointers and counters in registers.
template <int kPrev>
__attribute__((target("avx2,popcnt"))) std::uint32_t box_hits_avx2(const BoxRows& r,
                                                                   std::uint32_t i,
                                                                   std::uint32_t jb,
                                                                   std::uint32_t je,
                                                                   std::uint32_t* __restrict hit) {
  const __m256 lox = _mm256_set1_ps(r.lx[i]), loy = _mm256_set1_ps(r.ly[i]);
  const __m256 loz = _mm256_set1_ps(r.lz[i]), hix = _mm256_set1_ps(r.hx[i]);
  const __m256 hiy = _mm256_set1_ps(r.hy[i]), hiz = _mm256_set1_ps(r.hz[i]);
  const __m256i ci = _mm256_set1_epi32(static_cast<int>(r.cls[i]));
  const __m256i zero = _mm256_setzero_si256();
  // Entry i's box in slice 0, broadcast once (with the default two slices, slice 1's scans test
  // only that earlier slice, and six broadcasts per step were a third of the loop's loads);
  // unused when this is slice 0.
  const std::size_t s0 = r.stride;
  const bool has0 = kPrev > 0;
  const float* p0 = r.prev;
  const __m256 p0lx = _mm256_set1_ps(has0 ? p0[i] : 1.0f);
  const __m256 p0ly = _mm256_set1_ps(has0 ? p0[s0 + i] : 1.0f);
  const __m256 p0lz = _mm256_set1_ps(has0 ? p0[2 * s0 + i] : 1.0f);
  const __m256 p0hx = _mm256_set1_ps(has0 ? p0[3 * s0 + i] : 0.0f);
  const __m256 p0hy = _mm256_set1_ps(has0 ? p0[4 * s0 + i] : 0.0f);
  const __m256 p0hz = _mm256_set1_ps(has0 ? p0[5 * s0 + i] : 0.0f);
  const float* __restrict lx = r.lx;
  const float* __restrict ly = r.ly;
  const float* __restrict lz = r.lz;
  const float* __restrict hx = r.hx;
  const float* __restrict hy = r.hy;
  const float* __restrict hz = r.hz;
  const std::uint32_t* __restrict cls = r.cls;
  const std::uint32_t* __restrict uav = r.uav;
  const float* __restrict q0lx = p0;
  const float* __restrict q0ly = p0 + s0;
  const float* __restrict q0lz = p0 + 2 * s0;
  const float* __restrict q0hx = p0 + 3 * s0;
  const float* __restrict q0hy = p0 + 4 * s0;
  const float* __restrict q0hz = p0 + 5 * s0;
  std::uint32_t n_hit = 0;
  for (std::uint32_t j = jb; j < je; j += 8) {
    const __m256 mx = _mm256_and_ps(_mm256_cmp_ps(_mm256_loadu_ps(lx + j), hix, _CMP_LE_OQ),
                                    _mm256_cmp_ps(_mm256_loadu_ps(hx + j), lox, _CMP_GE_OQ));
    const __m256 my = _mm256_and_ps(_mm256_cmp_ps(_mm256_loadu_ps(ly + j), hiy, _CMP_LE_OQ),
                                    _mm256_cmp_ps(_mm256_loadu_ps(hy + j), loy, _CMP_GE_OQ));
    const __m256 mz = _mm256_and_ps(_mm256_cmp_ps(_mm256_loadu_ps(lz + j), hiz, _CMP_LE_OQ),
                                    _mm256_cmp_ps(_mm256_loadu_ps(hz + j), loz, _CMP_GE_OQ));
    const __m256i cj = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(cls + j));
    const __m256 mc = _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(cj, ci), zero));
    __m256 keep = _mm256_and_ps(_mm256_and_ps(mx, my), _mm256_and_ps(mz, mc));
    if (has0) {
      const __m256 ox = _mm256_and_ps(_mm256_cmp_ps(_mm256_loadu_ps(q0lx + j), p0hx, _CMP_LE_OQ),
                                      _mm256_cmp_ps(_mm256_loadu_ps(q0hx + j), p0lx, _CMP_GE_OQ));
      const __m256 oy = _mm256_and_ps(_mm256_cmp_ps(_mm256_loadu_ps(q0ly + j), p0hy, _CMP_LE_OQ),
                                      _mm256_cmp_ps(_mm256_loadu_ps(q0hy + j), p0ly, _CMP_GE_OQ));
      const __m256 oz = _mm256_and_ps(_mm256_cmp_ps(_mm256_loadu_ps(q0lz + j), p0hz, _CMP_LE_OQ),
                                      _mm256_cmp_ps(_mm256_loadu_ps(q0hz + j), p0lz, _CMP_GE_OQ));
      keep = _mm256_andnot_ps(_mm256_and_ps(_mm256_and_ps(ox, oy), oz), keep);
    }
    for (std::uint32_t kk = 1; kPrev > 1 && kk < r.n_prev; ++kk) {
      const float* p = r.prev + 6 * kk * r.stride;
      const std::size_t s = r.stride;
      const __m256 ox = _mm256_and_ps(
          _mm256_cmp_ps(_mm256_loadu_ps(p + j), _mm256_set1_ps(p[3 * s + i]), _CMP_LE_OQ),
          _mm256_cmp_ps(_mm256_loadu_ps(p + 3 * s + j), _mm256_set1_ps(p[i]), _CMP_GE_OQ));
      const __m256 oy = _mm256_and_ps(
          _mm256_cmp_ps(_mm256_loadu_ps(p + s + j), _mm256_set1_ps(p[4 * s + i]), _CMP_LE_OQ),
          _mm256_cmp_ps(_mm256_loadu_ps(p + 4 * s + j), _mm256_set1_ps(p[s + i]), _CMP_GE_OQ));
      const __m256 oz = _mm256_and_ps(
          _mm256_cmp_ps(_mm256_loadu_ps(p + 2 * s + j), _mm256_set1_ps(p[5 * s + i]), _CMP_LE_OQ),
          _mm256_cmp_ps(_mm256_loadu_ps(p + 5 * s + j), _mm256_set1_ps(p[2 * s + i]), _CMP_GE_OQ));
      keep = _mm256_andnot_ps(_mm256_and_ps(_mm256_and_ps(ox, oy), oz), keep);
    }
    unsigned bits = static_cast<unsigned>(_mm256_movemask_ps(keep));
    if (je - j < 8) bits &= (1u << (je - j)) - 1;
    const __m256i lanes =
        _mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(&kLanes8[bits])));
    const __m256i uj = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(uav + j));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(hit + n_hit),
                        _mm256_permutevar8x32_epi32(uj, lanes));
    n_hit += static_cast<std::uint32_t>(__builtin_popcount(bits));
  }
  return n_hit;
}
#endif

std::uint32_t box_hits(int lanes, const BoxRows& r, std::uint32_t i, std::uint32_t jb,
                       std::uint32_t je, std::uint32_t* __restrict hit) {
#if defined(SKYLANE_HAVE_AVX2_SCAN)
  if (lanes == 8) {
    if (r.n_prev == 0) return box_hits_avx2<0>(r, i, jb, je, hit);
    if (r.n_prev == 1) return box_hits_avx2<1>(r, i, jb, je, hit);
    return box_hits_avx2<2>(r, i, jb, je, hit);
  }
#endif
#if defined(__SSE2__)
  if (lanes == 4) return box_hits_sse2(r, i, jb, je, hit);
#endif
  return box_hits_scalar(r, i, jb, je, hit);
}

inline std::uint32_t bin_of(float x, float inv_cell, std::size_t count) {
  const float f = std::floor(x * inv_cell);
  if (!(f > 0)) return 0;
  const float top = static_cast<float>(count - 1);
  return static_cast<std::uint32_t>(f < top ? f : top);
}

// A UAV's state record in state6_: px, py, pz, vx, vy, vz, its slot (as a double, exact), 0;
// 64 bytes, so that the narrow phase's gathers touch one cache line per UAV.
constexpr std::size_t kRecord = 8;
inline void set_record_slot(double* rec, std::uint32_t slot) {
  rec[6] = static_cast<double>(slot);
  rec[7] = 0;
}
inline std::uint32_t record_slot(const double* rec) { return static_cast<std::uint32_t>(rec[6]); }

#if defined(SKYLANE_HAVE_AVX_NARROW)
// Lane indices (as 32-bit halves) that move the doubles of the set lanes of a 4-bit mask to the
// front, in order: compaction by one permute.
constexpr std::array<std::array<std::int32_t, 8>, 16> kCompress4 = [] {
  std::array<std::array<std::int32_t, 8>, 16> t{};
  for (std::uint32_t m = 0; m < 16; ++m) {
    std::uint32_t o = 0;
    for (std::int32_t l = 0; l < 4; ++l)
      if (m & (1u << l)) {
        t[m][2 * o] = 2 * l;
        t[m][2 * o + 1] = 2 * l + 1;
        ++o;
      }
  }
  return t;
}();
__attribute__((target("avx2"))) inline void store_compressed(double* dst, __m256d v, __m256i idx) {
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst),
                      _mm256_permutevar8x32_epi32(_mm256_castpd_si256(v), idx));
}

// The narrow phase of a batch of candidates (UAV pairs (cand_a[q], cand_b[q]), q < n, either
// order) with AVX, four at a time: each pair's relative state from the two records, lower slot
// first (selected by the records' slots, exactly as the all-pairs detector evaluates the pair),
// transposed into lane vectors. prefilter4() decides most pairs without a division; the rest are
// compacted (relative states into rows, keys into need_key; room for n + 4 each) and go through
// accept_batch4() at the end. The accepted pairs' keys (slot_lo << 32 | slot_hi) are appended
// branch-free to keys[n_keys...] (room for n + 4 more); returns the new key count. The same
// subtractions and the same decision as the row-wise path, so the same pairs (their order in
// keys differs, and the keys are sorted afterwards). The records are fetched a few candidates
// ahead: they are scattered.
__attribute__((target("avx2,popcnt"))) std::size_t decide_avx(
    const double* __restrict st, const std::uint32_t* __restrict cand_a,
    const std::uint32_t* __restrict cand_b, std::uint32_t n, const SeparationSpec& sep,
    double* const (&rows)[6], std::uint64_t* __restrict need_key, std::uint32_t* __restrict ok,
    std::uint64_t* __restrict keys, std::size_t n_keys) {
  const AvxConsts k(sep);
  constexpr std::uint32_t kAhead = 8;
  std::uint32_t n_need = 0;
  for (std::uint32_t q = 0; q < n; q += 4) {
#pragma GCC unroll 4
    for (std::uint32_t l = 0; l < 4; ++l)
      if (q + kAhead + l < n)
        __builtin_prefetch(st + kRecord * std::size_t{cand_b[q + kAhead + l]});
    __m256d p[4];
    __m128d v[4];
    std::uint64_t key[4];
#pragma GCC unroll 4
    for (std::uint32_t l = 0; l < 4; ++l) {
      const std::uint32_t c = std::min(q + l, n - 1);  // the last pair again past n
      const std::uint32_t ia = cand_a[c], ib = cand_b[c];
      const std::uint32_t sa = record_slot(st + kRecord * std::size_t{ia});
      const std::uint32_t sb = record_slot(st + kRecord * std::size_t{ib});
      const std::uint32_t fwd = 0u - static_cast<std::uint32_t>(sa < sb);
      const std::uint32_t i_lo = ib ^ ((ia ^ ib) & fwd), s_lo = sb ^ ((sa ^ sb) & fwd);
      const double* lo = st + kRecord * std::size_t{i_lo};
      const double* hi = st + kRecord * std::size_t{ia ^ ib ^ i_lo};
      p[l] = _mm256_sub_pd(_mm256_loadu_pd(hi), _mm256_loadu_pd(lo));
      v[l] = _mm_sub_pd(_mm_loadu_pd(hi + 4), _mm_loadu_pd(lo + 4));
      key[l] = (std::uint64_t{s_lo} << 32) | (sa ^ sb ^ s_lo);
    }
    const __m256d t0 = _mm256_unpacklo_pd(p[0], p[1]), t1 = _mm256_unpackhi_pd(p[0], p[1]);
    const __m256d t2 = _mm256_unpacklo_pd(p[2], p[3]), t3 = _mm256_unpackhi_pd(p[2], p[3]);
    const __m256d dx = _mm256_permute2f128_pd(t0, t2, 0x20);
    const __m256d dy = _mm256_permute2f128_pd(t1, t3, 0x20);
    const __m256d dz = _mm256_permute2f128_pd(t0, t2, 0x31);
    const __m256d dvx = _mm256_permute2f128_pd(t1, t3, 0x31);
    const __m256d dvy = _mm256_set_m128d(_mm_unpacklo_pd(v[2], v[3]), _mm_unpacklo_pd(v[0], v[1]));
    const __m256d dvz = _mm256_set_m128d(_mm_unpackhi_pd(v[2], v[3]), _mm_unpackhi_pd(v[0], v[1]));
    const Prefilter4 f = prefilter4(dx, dy, dz, dvx, dvy, dvz, k);
    const unsigned valid = n - q < 4 ? (1u << (n - q)) - 1 : 15u;
    const unsigned sure = static_cast<unsigned>(f.sure) & valid;
    const unsigned need = static_cast<unsigned>(f.need) & valid;
#pragma GCC unroll 4
    for (std::uint32_t l = 0; l < 4; ++l) {
      keys[n_keys] = key[l];
      n_keys += (sure >> l) & 1u;
    }
    const __m256i idx =
        _mm256_loadu_si256(reinterpret_cast<const __m256i*>(kCompress4[need].data()));
    store_compressed(rows[0] + n_need, dx, idx);
    store_compressed(rows[1] + n_need, dy, idx);
    store_compressed(rows[2] + n_need, dz, idx);
    store_compressed(rows[3] + n_need, dvx, idx);
    store_compressed(rows[4] + n_need, dvy, idx);
    store_compressed(rows[5] + n_need, dvz, idx);
    _mm256_storeu_si256(
        reinterpret_cast<__m256i*>(need_key + n_need),
        _mm256_permutevar8x32_epi32(
            _mm256_set_epi64x(static_cast<long long>(key[3]), static_cast<long long>(key[2]),
                              static_cast<long long>(key[1]), static_cast<long long>(key[0])),
            idx));
    n_need += static_cast<std::uint32_t>(__builtin_popcount(need));
  }
  accept_batch4(rows, n_need, sep, ok);
  for (std::uint32_t q = 0; q < n_need; ++q) {
    keys[n_keys] = need_key[q];
    n_keys += ok[q];
  }
  return n_keys;
}
#endif

}  // namespace

GridConflictDetector::GridConflictDetector(SeparationSpec sep, GridOptions opt)
    : sep_(sep), opt_(opt) {
  opt_.time_slices = std::max(1, opt_.time_slices);
  opt_.threads = std::max(1, opt_.threads);
  if (opt_.pool)  // shared: a pointer that owns nothing
    pool_ = std::shared_ptr<WorkerPool>(std::shared_ptr<WorkerPool>(), opt_.pool);
  else if (opt_.threads > 1)
    pool_ = std::make_unique<WorkerPool>(opt_.threads);
  lanes_ = scan_lanes_for(opt_.scan_lanes);
}

GridConflictDetector::~GridConflictDetector() = default;

void GridConflictDetector::build_slice(std::size_t k) {
  const std::size_t m = slots_.size();
  const std::size_t n_groups = nx_ * ny_ * nz_ * kClassGroups;
  const float* bk = &box_[k * 6 * m];  // row c of UAV a at bk[c * m + a]
  SliceGrid& grid = grids_[k];
  // Each UAV's cell range on each axis, once (one flat loop per row, which GCC vectorises).
  grid.bins.resize(6 * m);
  std::uint32_t* __restrict bins = grid.bins.data();
  for (std::size_t c = 0; c < 6; ++c) {
    const float inv = c % 3 < 2 ? inv_cell_h_ : inv_cell_v_;
    const std::size_t cnt = c % 3 == 0 ? nx_ : c % 3 == 1 ? ny_ : nz_;
    const float* __restrict src = bk + c * m;
    std::uint32_t* __restrict dst = bins + c * m;
    for (std::size_t a = 0; a < m; ++a) dst[a] = bin_of(src[a], inv, cnt);
  }
  // The entries' count first (branch-free), then one walk over each UAV's cells that records
  // every entry's (cell, class) group and counts the groups, then a flat pass that places the
  // entries (a counting sort; a group's entries stay in ascending UAV order). One walk, not two:
  // its trip counts (1-3 cells per axis) mispredict.
  std::size_t n_entries = 0;
  for (std::size_t a = 0; a < m; ++a)
    n_entries += std::size_t{bins[3 * m + a] - bins[a] + 1} * (bins[4 * m + a] - bins[m + a] + 1) *
                 (bins[5 * m + a] - bins[2 * m + a] + 1);
  grid.group.resize(std::max(grid.group.size(), n_entries));
  grid.owner.resize(std::max(grid.owner.size(), n_entries));
  auto& begin = grid.begin;
  begin.assign(n_groups + 1, 0);
  std::uint32_t* __restrict group = grid.group.data();
  std::uint32_t* __restrict owner = grid.owner.data();
  std::uint32_t* __restrict count = begin.data() + 1;
  std::size_t e = 0;
  for (std::size_t a = 0; a < m; ++a) {
    const std::uint32_t x0 = bins[a], y0 = bins[m + a], z0 = bins[2 * m + a];
    const std::uint32_t x1 = bins[3 * m + a], y1 = bins[4 * m + a], z1 = bins[5 * m + a];
    for (std::uint32_t iz = z0; iz <= z1; ++iz)
      for (std::uint32_t iy = y0; iy <= y1; ++iy) {
        const std::size_t row = (std::size_t{iz} * ny_ + iy) * nx_;
        const std::uint32_t cls_yz = (iy != y0 ? 2u : 0u) | (iz != z0 ? 4u : 0u);
        for (std::uint32_t ix = x0; ix <= x1; ++ix) {
          const std::uint32_t cls = (ix != x0 ? 1u : 0u) | cls_yz;
          const auto g = static_cast<std::uint32_t>((row + ix) * kClassGroups + kClassRank[cls]);
          group[e] = g;
          owner[e] = static_cast<std::uint32_t>(a);
          ++count[g];
          ++e;
        }
      }
  }
  for (std::size_t g = 0; g < n_groups; ++g) begin[g + 1] += begin[g];
  grid.entries = n_entries;
  // The rows of slices 0..k are the first 6 (k + 1) rows of box_. Each row has kPad spare
  // columns at its end so that the 4-wide scan may load past a cell's last entry.
  const std::size_t rows = 6 * (k + 1);
  const std::size_t stride = n_entries + kPad;
  grid.stride = stride;
  grid.box.resize(rows * stride);
  grid.uav.resize(stride);
  std::fill(grid.uav.begin() + static_cast<std::ptrdiff_t>(n_entries), grid.uav.end(), 0u);
  grid.cls.resize(stride);
  std::fill(grid.cls.begin() + static_cast<std::ptrdiff_t>(n_entries), grid.cls.end(), 0u);
  // begin[g] is the fill cursor, restored by shifting afterwards.
  std::uint32_t* __restrict uav = grid.uav.data();
  std::uint32_t* __restrict cls_of = grid.cls.data();
  std::uint32_t* __restrict cursor = begin.data();
  for (std::size_t q0 = 0; q0 < n_entries; ++q0) {
    const std::uint32_t g = group[q0], a = owner[q0];
    const std::uint32_t q = cursor[g]++;
    uav[q] = a;
    cls_of[q] = kClassOfRank[g % kClassGroups];
  }
  for (std::size_t g = n_groups; g > 0; --g) begin[g] = begin[g - 1];
  begin[0] = 0;
}

void GridConflictDetector::fill_box_row(std::size_t k, std::size_t c) {
  // Row c of slice k's grid: sequential writes, gathers from one row of box_ (m floats).
  SliceGrid& grid = grids_[k];
  const std::size_t m = slots_.size();
  const float* __restrict src = &box_[c * m];
  float* __restrict dst = &grid.box[c * grid.stride];
  const std::uint32_t* __restrict uav = grid.uav.data();
  for (std::size_t q = 0; q < grid.entries; ++q) dst[q] = src[uav[q]];
  for (std::size_t q = grid.entries; q < grid.stride; ++q) dst[q] = 0;
}

void GridConflictDetector::flush(Scan& out) const {
  // The batch's relative states (gathers), then the branch-free decision over the batch as one
  // loop the compiler vectorises, then the accepted pairs' keys.
  const std::uint32_t n = out.n_cand;
  if (n == 0) return;
  if (out.keys.size() < out.n_keys + n + 4)
    out.keys.resize(std::max(2 * out.keys.size(), out.n_keys + n + 4));
#if defined(SKYLANE_HAVE_AVX_NARROW)
  out.reserve_batch(n);
  const std::size_t first_key = out.n_keys;
  if (lanes_ == 8) {
    double* const rows[6] = {out.rel[0].data(), out.rel[1].data(), out.rel[2].data(),
                             out.rel[3].data(), out.rel[4].data(), out.rel[5].data()};
    out.n_keys = decide_avx(state6_.data(), out.cand_a.data(), out.cand_b.data(), n, sep_, rows,
                            out.cand_key.data(), out.accepted.data(), out.keys.data(), out.n_keys);
    out.n_cand = 0;
    count_slot_b(out, first_key);
    return;
  }
#endif
  double* const rel[6] = {out.rel[0].data(), out.rel[1].data(), out.rel[2].data(),
                          out.rel[3].data(), out.rel[4].data(), out.rel[5].data()};
  // From the per-UAV records (one cache line per UAV, not one per row), fetched a few
  // candidates ahead: the records are scattered and the loop otherwise waits on each. Each pair
  // is put lower slot first (the slot is in the record), exactly as the all-pairs detector
  // evaluates it; selected with masks, not a branch: which of the two is lower is a coin toss.
  const double* __restrict st = state6_.data();
  const std::uint32_t* __restrict cand_a = out.cand_a.data();
  const std::uint32_t* __restrict cand_b = out.cand_b.data();
  std::uint64_t* __restrict cand_key = out.cand_key.data();
  double* __restrict r0 = rel[0];
  double* __restrict r1 = rel[1];
  double* __restrict r2 = rel[2];
  double* __restrict r3 = rel[3];
  double* __restrict r4 = rel[4];
  double* __restrict r5 = rel[5];
  constexpr std::uint32_t kAhead = 8;
  for (std::uint32_t q = 0; q < n; ++q) {
    if (q + kAhead < n) __builtin_prefetch(st + kRecord * std::size_t{cand_b[q + kAhead]});
    const std::uint32_t a = cand_a[q], b = cand_b[q];
    const std::uint32_t slot_a = record_slot(st + kRecord * std::size_t{a});
    const std::uint32_t slot_b = record_slot(st + kRecord * std::size_t{b});
    const std::uint32_t fwd = 0u - static_cast<std::uint32_t>(slot_a < slot_b);
    const std::uint32_t i_lo = b ^ ((a ^ b) & fwd);
    const double* __restrict lo = st + kRecord * std::size_t{i_lo};
    const double* __restrict hi = st + kRecord * std::size_t{a ^ b ^ i_lo};
    r0[q] = hi[0] - lo[0];
    r1[q] = hi[1] - lo[1];
    r2[q] = hi[2] - lo[2];
    r3[q] = hi[3] - lo[3];
    r4[q] = hi[4] - lo[4];
    r5[q] = hi[5] - lo[5];
    const std::uint32_t slo = slot_b ^ ((slot_a ^ slot_b) & fwd);
    cand_key[q] = (std::uint64_t{slo} << 32) | (slot_a ^ slot_b ^ slo);
  }
  std::uint32_t* __restrict ok = out.accepted.data();
  accept_any(lanes_, rel, n, sep_, ok);
  // Branch-free append (about a third of the candidates are accepted, unpredictably).
  std::uint64_t* __restrict keys = out.keys.data();
  std::size_t n_keys = out.n_keys;
  for (std::uint32_t q = 0; q < n; ++q) {
    keys[n_keys] = cand_key[q];
    n_keys += ok[q];
  }
  out.n_keys = n_keys;
  out.n_cand = 0;
  count_slot_b(out, first_key);
}

void GridConflictDetector::count_slot_b(Scan& out, std::size_t first_key) {
  // The key sort's first histogram (on slot_b), counted while the new keys are in cache.
  std::uint32_t* __restrict h = out.hist.data();
  const std::uint64_t* __restrict keys = out.keys.data();
  for (std::size_t q = first_key; q < out.n_keys; ++q) ++h[static_cast<std::uint32_t>(keys[q])];
}

void GridConflictDetector::Scan::reserve_batch(std::size_t n) {
  if (accepted.size() >= n + 4) return;
  for (auto& row : rel) row.resize(n + 4);
  accepted.resize(n + 4);
  cand_key.resize(n + 4);
}

void GridConflictDetector::scan_cells(std::size_t k, std::size_t c0, std::size_t c1, Scan& out) {
  const SliceGrid& grid = grids_[k];
  const std::size_t stride = grid.stride;
  const float* __restrict box = grid.box.data();
  const std::uint32_t* __restrict cls = grid.cls.data();
  const float* __restrict lx = box + 6 * k * stride;
  const float* __restrict ly = lx + stride;
  const float* __restrict lz = lx + 2 * stride;
  const float* __restrict hx = lx + 3 * stride;
  const float* __restrict hy = lx + 4 * stride;
  const float* __restrict hz = lx + 5 * stride;
  // Tests entry i against the entries [jb, je) of the same cell: box overlap in this slice, no
  // class bit in common (the reference point is here) and no overlap in an earlier slice (taken
  // there), 8 entries per step with AVX2. The hits' UAVs, appended branch-free (about one entry
  // in six, unpredictably), pair with i's UAV as the narrow phase's candidates; flush() orders
  // each pair by slot.
  const std::uint32_t* __restrict uav = grid.uav.data();
  const BoxRows rows{lx, ly, lz, hx, hy, hz, cls, uav, box, stride, static_cast<std::uint32_t>(k)};
  const auto test = [&](std::uint32_t i, std::uint32_t jb, std::uint32_t je) {
    out.visits += je - jb;
    const std::uint32_t n_cand = out.n_cand;
    if (out.cand_b.size() < n_cand + (je - jb) + kPad) {
      out.cand_a.resize(2 * (n_cand + (je - jb)) + kPad);
      out.cand_b.resize(2 * (n_cand + (je - jb)) + kPad);
    }
    const std::uint32_t n_hit = box_hits(lanes_, rows, i, jb, je, out.cand_b.data() + n_cand);
    std::fill_n(out.cand_a.data() + n_cand, n_hit, uav[i]);
    out.candidates += n_hit;
    out.n_cand = n_cand + n_hit;
    if (out.n_cand >= kBatch) flush(out);
  };
  // Every unordered pair of a cell's entries whose classes have no bit in common, once (see
  // kClassRank): class 0 against every later entry, class 1 against ranks 2-5, class 2 against
  // ranks 4-5, class 4 against rank 6; the class test in the scan drops the one incompatible
  // class in those ranges (5 for class 1).
  for (std::size_t c = c0; c < c1; ++c) {
    const std::uint32_t* g = grid.begin.data() + c * kClassGroups;
    const std::uint32_t e = g[kClassGroups];
    for (std::uint32_t i = g[0]; i < g[1]; ++i)
      if (i + 1 < e) test(i, i + 1, e);
    if (g[2] < g[6])
      for (std::uint32_t i = g[1]; i < g[2]; ++i) test(i, g[2], g[6]);
    if (g[4] < g[6])
      for (std::uint32_t i = g[3]; i < g[4]; ++i) test(i, g[4], g[6]);
    if (g[6] < g[7])
      for (std::uint32_t i = g[5]; i < g[6]; ++i) test(i, g[6], g[7]);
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
  double cell_v = opt_.cell_v_m > 0 ? opt_.cell_v_m : 2 * sep_.hpz_m;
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
  state6_.resize(kRecord * m);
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
    double* rec = &state6_[kRecord * std::size_t{q}];
    rec[0] = p.x();
    rec[1] = p.y();
    rec[2] = p.z();
    rec[3] = v.x();
    rec[4] = v.y();
    rec[5] = v.z();
    set_record_slot(rec, s);
    order_[q] = s;
  }
  slots_.swap(order_);

  const std::size_t workers =
      pool_ && m >= 1024 ? static_cast<std::size_t>(pool_->size()) : std::size_t{1};
  // Each UAV's slice boxes (float, rounded out by the slack), SoA rows (k, c), in contiguous
  // shares of the UAVs.
  box_.resize(K * 6 * m);
  WorkerPool::for_shares(
      workers > 1 ? pool_.get() : nullptr, m, 2048, [&](int, std::size_t b, std::size_t e) {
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
            for (std::size_t a = b; a < e; ++a) {
              const double q0 = p[a] + v[a] * t0, q1 = p[a] + v[a] * t1;
              const double rmin = std::min(q0, q1) - origin, rmax = std::max(q0, q1) - origin;
              blo[a] = static_cast<float>(rmin - half - slack(rmin));
              bhi[a] = static_cast<float>(rmax + half + slack(rmax));
            }
          }
        }
      });

  // Phase 1: the slice grids (independent; worker w builds slices w, w + W, ...), then their box
  // rows (slice k has 6 (k + 1): the later slices have more, so the rows are dealt out one by one
  // across the workers, which balances the gathers).
  grids_.resize(std::max(grids_.size(), K));
  const std::size_t builders = std::min(workers, K);
  const std::size_t n_box_rows = 6 * K * (K + 1) / 2;
  const auto box_row = [&](std::size_t r) {  // r-th row overall: slice k, row c
    std::size_t k = 0;
    while (r >= 6 * (k + 1)) r -= 6 * (k++ + 1);
    fill_box_row(k, r);
  };
  if (builders == 1) {
    for (std::size_t k = 0; k < K; ++k) build_slice(k);
    for (std::size_t r = 0; r < n_box_rows; ++r) box_row(r);
  } else {
    pool_->run([&](int w) {
      for (std::size_t k = static_cast<std::size_t>(w); k < K; k += builders) build_slice(k);
    });
    pool_->run([&](int w) {
      for (std::size_t r = static_cast<std::size_t>(w); r < n_box_rows; r += workers) box_row(r);
    });
  }
  for (std::size_t k = 0; k < K; ++k) stats_.entries += grids_[k].entries;

  // Phase 2: the (slice, cell) scans, in (slice, z, y) rows of nx cells. A pair is taken in one
  // cell of one slice only, so the rows are independent: each worker takes a contiguous run of
  // rows of about equal cost (entries squared).
  scans_.resize(std::max(scans_.size(), workers));
  for (auto& sc : scans_) {
    sc.reserve_batch(kBatch);
    if (sc.cand_b.size() < kBatch + kPad) {
      sc.cand_a.resize(kBatch + kPad);
      sc.cand_b.resize(kBatch + kPad);
    }
    sc.hist.assign(n, 0);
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
        const double e = begin[(cell + 1) * kClassGroups] - begin[cell * kClassGroups];
        c += 1 + e * e;
      }
      cost_[r + 1] = cost_[r] + c;
    }
    // Runs of about equal estimated cost, 8 per worker, taken in turn by whichever worker is
    // free: the estimate misses the narrow phase's share (hits per cell), and a static split
    // left one worker idle for a fifth of the phase. The keys are sorted afterwards and are
    // unique, so which worker scans a run changes nothing in the output.
    const std::size_t runs = 8 * workers;
    const auto row_at = [&](std::size_t r) {
      if (r == 0) return std::size_t{0};
      if (r >= runs) return n_rows;
      const double target = cost_[n_rows] * static_cast<double>(r) / static_cast<double>(runs);
      return static_cast<std::size_t>(std::lower_bound(cost_.begin(), cost_.end(), target) -
                                      cost_.begin());
    };
    std::atomic<std::size_t> next{0};
    pool_->run([&](int w) {
      for (std::size_t r = next.fetch_add(1); r < runs; r = next.fetch_add(1))
        scan_rows(row_at(r), row_at(r + 1), scans_[static_cast<std::size_t>(w)]);
    });
  }

  // Phase 3: the accepted pairs in (slot_a, slot_b) order: a two-pass LSD counting sort (on
  // slot_b, then stably on slot_a; no comparison sort, whose branches on short unpredictable
  // buckets cost more). The pairs are unique, so the order does not depend on which worker found
  // what. Each worker's slot_b counts were taken as its keys were appended (count_slot_b()), and
  // pass 1 counts the slot_a buckets as it places the keys, so the sort reads the keys twice.
  // With several workers both passes run in parallel: pass 1 on each worker's own keys, pass 2
  // on contiguous shares of pass 1's output (stable: share w's keys of a bucket go after shares
  // 0..w-1's); pass 1 counts slot_a per (its worker, the share a key lands in).
  std::size_t total = 0;
  for (std::size_t w = 0; w < workers; ++w) {
    const Scan& sc = scans_[w];
    total += sc.n_keys;
    stats_.candidates += sc.candidates;
    stats_.visits += sc.visits;
  }
  sorted_.resize(total);
  by_b_.resize(total);
  std::uint64_t* __restrict by_b = by_b_.data();
  std::uint64_t* __restrict sorted = sorted_.data();
  const std::size_t sorters = workers > 1 && total >= 16384 ? workers : 1;
  // Per-(worker, bucket) counts to offsets, in place: bucket s of worker w starts after buckets
  // < s of every worker and bucket s of workers < w.
  const auto offsets = [&](std::size_t parts, const auto& count_of) {
    std::uint32_t run = 0;
    for (std::size_t s = 0; s < n; ++s)
      for (std::size_t w = 0; w < parts; ++w) {
        std::uint32_t& h = count_of(w, s);
        const std::uint32_t c = h;
        h = run;
        run += c;
      }
  };
  if (sorters == 1) {
    offsets(workers,
            [&](std::size_t w, std::size_t s) -> std::uint32_t& { return scans_[w].hist[s]; });
    bucket_.assign(n + 1, 0);
    std::uint32_t* __restrict count_a = bucket_.data();
    for (std::size_t w = 0; w < workers; ++w) {
      std::uint32_t* __restrict h = scans_[w].hist.data();
      const std::uint64_t* __restrict keys = scans_[w].keys.data();
      for (std::size_t q = 0; q < scans_[w].n_keys; ++q) {
        by_b[h[static_cast<std::uint32_t>(keys[q])]++] = keys[q];
        ++count_a[(keys[q] >> 32) + 1];
      }
    }
    for (std::size_t s = 0; s < n; ++s) count_a[s + 1] += count_a[s];
    for (std::size_t q = 0; q < total; ++q) sorted[count_a[by_b[q] >> 32]++] = by_b[q];
  } else {
    const auto bound = [&](std::size_t w) { return total * w / workers; };  // pass 2's shares
    offsets(workers,
            [&](std::size_t w, std::size_t s) -> std::uint32_t& { return scans_[w].hist[s]; });
    pool_->run([&](int w) {
      Scan& sc = scans_[static_cast<std::size_t>(w)];
      sc.hist_a.assign(workers * n, 0);
      std::uint32_t* __restrict h = sc.hist.data();
      std::uint32_t* __restrict ha = sc.hist_a.data();
      const std::uint64_t* __restrict keys = sc.keys.data();
      for (std::size_t q = 0; q < sc.n_keys; ++q) {
        const std::uint32_t pos = h[static_cast<std::uint32_t>(keys[q])]++;
        by_b[pos] = keys[q];
        std::size_t share = 0;
        for (std::size_t v = 1; v < workers; ++v) share += pos >= bound(v);
        ++ha[share * n + (keys[q] >> 32)];
      }
    });
    // Share v's pass-2 counts (over every worker's pass 1) into offsets in scans_[v].hist.
    std::uint32_t run = 0;
    for (std::size_t s = 0; s < n; ++s)
      for (std::size_t v = 0; v < workers; ++v) {
        std::uint32_t c = 0;
        for (std::size_t w = 0; w < workers; ++w) c += scans_[w].hist_a[v * n + s];
        scans_[v].hist[s] = run;
        run += c;
      }
    pool_->run([&](int v) {
      std::uint32_t* __restrict h = scans_[static_cast<std::size_t>(v)].hist.data();
      const std::size_t b = bound(static_cast<std::size_t>(v));
      const std::size_t e = bound(static_cast<std::size_t>(v) + 1);
      for (std::size_t q = b; q < e; ++q) sorted[h[by_b[q] >> 32]++] = by_b[q];
    });
  }

  // Phase 4: the output, with each pair's geometry, in contiguous shares: batches of relative
  // states, then the branch-free geometry. out_ only
  // grows (its first `total` records are this call's), so a warm detector writes each record
  // once.
  if (out_.size() < total) out_.resize(total);
  WorkerPool::for_shares(
      workers > 1 ? pool_.get() : nullptr, total, 4096, [&](int w, std::size_t b, std::size_t e) {
        Scan& sc = scans_[static_cast<std::size_t>(w)];
        double* const rel[6] = {sc.rel[0].data(), sc.rel[1].data(), sc.rel[2].data(),
                                sc.rel[3].data(), sc.rel[4].data(), sc.rel[5].data()};
        write_conflicts(sorted_.data(), b, e, t, sep_, lanes_, rel, out_.data());
      });
  return {out_.data(), total};
}

}  // namespace skylane::traffic
