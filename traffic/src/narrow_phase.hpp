#pragma once
// The conflict detectors' shared narrow phase (internal to skylane_traffic): the intrusion
// interval, the branch-free batch decision and geometry (SSE2 two pairs, AVX four pairs per
// instruction, bit-identical to each other and to the scalar intrusion_core()), and the writing
// of accepted (slot_a, slot_b) keys into Conflict records. GridConflictDetector and
// BruteForceConflictDetector both decide and measure a pair here, so their outputs are identical
// bit for bit.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

#include "skylane/traffic/conflict_detector.hpp"
#include "skylane/traffic/worker_pool.hpp"

namespace skylane::traffic::detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

inline bool finite_state(const Eigen::Vector3d& p, const Eigen::Vector3d& v) {
  return p.allFinite() && v.allFinite();
}

// A protected zone with no extent admits no intrusion (and would make a grid of zero cells).
inline bool valid_zone(const SeparationSpec& sep) { return sep.rpz_m > 0 && sep.hpz_m > 0; }

inline bool slot_active(const TrafficView& t, std::size_t s) {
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

#if defined(__SSE2__)
// intrusion_core() for two pairs at once, branch-free: the same operations in the same order
// (so the same roundings), with the operands of min and max placed so that ties and signed
// zeros resolve as std::min and std::max do (std::max(a, b) is _mm_max_pd(b, a)). The one SSE2
// kernel behind the decision (accept_batch) and the geometry (geometry_batch).
struct Intrusion2 {
  __m128d h2, dist_v, in_h, in_v;     // horizontal distance squared, |dz|, inside now (masks)
  __m128d minus_b, a_safe, moving_h;  // -b, a (1 where a = 0), a > 0 (mask)
  __m128d ok;                         // intrusion_core() would return true (mask)
  __m128d h_ok_v_ok;                  // both axes admit an intrusion (mask)
  __m128d t_in, t_out;                // its interval (meaningful where ok)
};
struct Sse2Consts {
  __m128d zero, one, sign, inf, minus_inf, rpz2, hpz, minus_hpz, horizon;
  explicit Sse2Consts(const SeparationSpec& sep)
      : zero(_mm_setzero_pd()),
        one(_mm_set1_pd(1.0)),
        sign(_mm_set1_pd(-0.0)),
        inf(_mm_set1_pd(kInf)),
        minus_inf(_mm_set1_pd(-kInf)),
        rpz2(_mm_set1_pd(sep.rpz_m * sep.rpz_m)),
        hpz(_mm_set1_pd(sep.hpz_m)),
        minus_hpz(_mm_set1_pd(-sep.hpz_m)),
        horizon(_mm_set1_pd(sep.lookahead_s)) {}
};
// An odd batch gets a copy of its last pair in column n (the rows have room), so the last
// two-pair step reads defined values.
inline void pad_odd_batch(double* const (&rel)[6], std::uint32_t n) {
  if (n % 2 != 0)
    for (int c = 0; c < 6; ++c) rel[c][n] = rel[c][n - 1];
}
inline __m128d blend2(__m128d m, __m128d yes, __m128d no) {
  return _mm_or_pd(_mm_and_pd(m, yes), _mm_andnot_pd(m, no));
}
inline Intrusion2 intrusion2(__m128d dx, __m128d dy, __m128d dz, __m128d dvx, __m128d dvy,
                             __m128d dvz, const Sse2Consts& k) {
  Intrusion2 r;
  r.h2 = _mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy));
  r.dist_v = _mm_andnot_pd(k.sign, dz);
  r.in_h = _mm_cmplt_pd(r.h2, k.rpz2);
  r.in_v = _mm_cmplt_pd(r.dist_v, k.hpz);
  // Horizontal: a t^2 + 2 b t + c < 0.
  const __m128d a = _mm_add_pd(_mm_mul_pd(dvx, dvx), _mm_mul_pd(dvy, dvy));
  const __m128d b = _mm_add_pd(_mm_mul_pd(dx, dvx), _mm_mul_pd(dy, dvy));
  const __m128d c = _mm_sub_pd(r.h2, k.rpz2);
  const __m128d disc = _mm_sub_pd(_mm_mul_pd(b, b), _mm_mul_pd(a, c));
  r.moving_h = _mm_cmpgt_pd(a, k.zero);
  const __m128d sq = _mm_sqrt_pd(_mm_max_pd(disc, k.zero));
  r.a_safe = blend2(r.moving_h, a, k.one);
  r.minus_b = _mm_xor_pd(b, k.sign);
  const __m128d h_in =
      blend2(r.moving_h, _mm_div_pd(_mm_sub_pd(r.minus_b, sq), r.a_safe), k.minus_inf);
  const __m128d h_out = blend2(r.moving_h, _mm_div_pd(_mm_add_pd(r.minus_b, sq), r.a_safe), k.inf);
  const __m128d h_ok = blend2(r.moving_h, _mm_cmpgt_pd(disc, k.zero), _mm_cmplt_pd(c, k.zero));
  // Vertical: |dz + dvz t| < hpz.
  const __m128d moving_v = _mm_cmpneq_pd(dvz, k.zero);
  const __m128d dvz_safe = blend2(moving_v, dvz, k.one);
  const __m128d t1 = _mm_div_pd(_mm_sub_pd(k.minus_hpz, dz), dvz_safe);
  const __m128d t2 = _mm_div_pd(_mm_sub_pd(k.hpz, dz), dvz_safe);
  const __m128d v_in = blend2(moving_v, _mm_min_pd(t2, t1), k.minus_inf);  // std::min(t1, t2)
  const __m128d v_out = blend2(moving_v, _mm_max_pd(t2, t1), k.inf);       // std::max(t1, t2)
  r.h_ok_v_ok = _mm_and_pd(h_ok, _mm_or_pd(moving_v, r.in_v));
  r.t_in = _mm_max_pd(v_in, h_in);     // std::max(h_in, v_in)
  r.t_out = _mm_min_pd(v_out, h_out);  // std::min(h_out, v_out)
  r.ok = _mm_and_pd(r.h_ok_v_ok, _mm_cmplt_pd(r.t_in, r.t_out));
  return r;
}
#endif

// The narrow-phase decision on relative states (d = pos_b - pos_a, dv = vel_b - vel_a; row c of
// pair q at rel[c][q], rows dx, dy, dz, dvx, dvy, dvz): ok[q] = 1 when the pair is in LoS now, or
// its intrusion interval meets [0, lookahead]. The one decision of both detectors and
// evaluate_pair(). It computes what intrusion_core() computes, with the same operations in the
// same order (so the same roundings), but branch-free over a batch: candidates' outcomes are
// unpredictable, and with SSE2 two pairs go through each instruction. The rows must have room for
// n + 1 values (an odd batch is padded with a copy of its last pair).
inline void accept_batch(double* const (&rel)[6], std::uint32_t n, const SeparationSpec& sep,
                         std::uint32_t* __restrict ok) {
  if (n == 0) return;
#if defined(__SSE2__)
  pad_odd_batch(rel, n);
  const Sse2Consts k(sep);
  for (std::uint32_t q = 0; q < n; q += 2) {
    const Intrusion2 r =
        intrusion2(_mm_loadu_pd(rel[0] + q), _mm_loadu_pd(rel[1] + q), _mm_loadu_pd(rel[2] + q),
                   _mm_loadu_pd(rel[3] + q), _mm_loadu_pd(rel[4] + q), _mm_loadu_pd(rel[5] + q), k);
    // Outside the horizontal zone and not closing: both roots <= 0 (its own term, so the decision
    // never rests on the roots' rounding there).
    const __m128d closing = _mm_or_pd(r.in_h, _mm_cmpnge_pd(_mm_xor_pd(r.minus_b, k.sign), k.zero));
    const __m128d future =
        _mm_and_pd(_mm_and_pd(r.ok, closing),
                   _mm_and_pd(_mm_cmplt_pd(r.t_in, k.horizon), _mm_cmpgt_pd(r.t_out, k.zero)));
    const int bits = _mm_movemask_pd(_mm_or_pd(_mm_and_pd(r.in_h, r.in_v), future));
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

// One batch step's geometry rows (t_in, t_out, tcpa, dcpa, dist_h, dist_v, lane by lane) and LoS
// bits into out[q + l].geo, for the lanes l with q + l < n.
template <std::size_t L>
inline void store_lanes(const double (&lane)[6][L], int los, std::uint32_t q, std::uint32_t n,
                        Conflict* __restrict out) {
  for (std::uint32_t l = 0; l < L && q + l < n; ++l) {
    PairGeometry& g = out[q + l].geo;
    g.t_in_s = lane[0][l];
    g.t_out_s = lane[1][l];
    g.tcpa_s = lane[2][l];
    g.dcpa_m = lane[3][l];
    g.dist_h_m = lane[4][l];
    g.dist_v_m = lane[5][l];
    g.los = ((los >> l) & 1) != 0;
  }
}

// pair_geometry() over a batch of accepted pairs (rows as in accept_batch(), room for n + 1),
// written into out[q].geo. Branch-free with SSE2, two pairs per instruction: the same operations
// in the same order as pair_geometry() (no FMA: -ffp-contract=off), with the operands of min and
// max placed so that ties and signed zeros resolve as std::min, std::max and std::clamp do
// (std::max(a, b) is _mm_max_pd(b, a)), so every field is bit-identical to the scalar path.
inline void geometry_batch(double* const (&rel)[6], std::uint32_t n, const SeparationSpec& sep,
                           Conflict* __restrict out) {
  if (n == 0) return;
#if defined(__SSE2__)
  pad_odd_batch(rel, n);
  const Sse2Consts k(sep);
  for (std::uint32_t q = 0; q < n; q += 2) {
    const __m128d dx = _mm_loadu_pd(rel[0] + q), dy = _mm_loadu_pd(rel[1] + q);
    const __m128d dvx = _mm_loadu_pd(rel[3] + q), dvy = _mm_loadu_pd(rel[4] + q);
    const Intrusion2 r =
        intrusion2(dx, dy, _mm_loadu_pd(rel[2] + q), dvx, dvy, _mm_loadu_pd(rel[5] + q), k);
    const int los = _mm_movemask_pd(_mm_and_pd(r.in_h, r.in_v));
    const __m128d dist_h = _mm_sqrt_pd(r.h2);
    // Not an intrusion by the quadratic (LoS by the direct test at the boundary): 0, 0.
    const __m128d g_in = _mm_and_pd(r.ok, r.t_in), g_out = _mm_and_pd(r.ok, r.t_out);
    // std::clamp(-b / a, 0, lookahead) = min(lookahead, max(0, x)) in this operand order.
    const __m128d tcpa = _mm_and_pd(
        r.moving_h, _mm_min_pd(k.horizon, _mm_max_pd(k.zero, _mm_div_pd(r.minus_b, r.a_safe))));
    const __m128d cx = _mm_add_pd(dx, _mm_mul_pd(dvx, tcpa));
    const __m128d cy = _mm_add_pd(dy, _mm_mul_pd(dvy, tcpa));
    const __m128d dcpa = _mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(cx, cx), _mm_mul_pd(cy, cy)));
    alignas(16) double lane[6][2];
    _mm_store_pd(lane[0], g_in);
    _mm_store_pd(lane[1], g_out);
    _mm_store_pd(lane[2], tcpa);
    _mm_store_pd(lane[3], dcpa);
    _mm_store_pd(lane[4], dist_h);
    _mm_store_pd(lane[5], r.dist_v);
    store_lanes(lane, los, q, n, out);
  }
#else
  for (std::uint32_t q = 0; q < n; ++q)
    pair_geometry(rel[0][q], rel[1][q], rel[2][q], rel[3][q], rel[4][q], rel[5][q], sep,
                  out[q].geo);
#endif
}

#if defined(__x86_64__) && defined(__GNUC__)
#define SKYLANE_HAVE_AVX_NARROW 1
// The narrow phase four pairs at a time (AVX, 256-bit doubles), chosen at run time with the
// 8-lane box scan: intrusion2(), accept_batch() and geometry_batch() lane for lane, the same
// operations in the same order on the same IEEE doubles (no FMA), the min/max operands placed
// the same way and each SSE2 compare replaced by the AVX predicate of the same meaning
// (cmplt = LT_OS, cmpgt = GT_OS, cmpneq = NEQ_UQ, cmpnge = NGE_US), so every decision and every
// field is bit-identical to the 2-lane path (the tests compare both with the all-pairs detector).
struct Intrusion4 {
  __m256d h2, dist_v, in_h, in_v, minus_b, a_safe, moving_h, ok, t_in, t_out;
};
struct AvxConsts {
  __m256d zero, one, sign, inf, minus_inf, rpz2, hpz, minus_hpz, horizon;
  __attribute__((target("avx"))) explicit AvxConsts(const SeparationSpec& sep)
      : zero(_mm256_setzero_pd()),
        one(_mm256_set1_pd(1.0)),
        sign(_mm256_set1_pd(-0.0)),
        inf(_mm256_set1_pd(kInf)),
        minus_inf(_mm256_set1_pd(-kInf)),
        rpz2(_mm256_set1_pd(sep.rpz_m * sep.rpz_m)),
        hpz(_mm256_set1_pd(sep.hpz_m)),
        minus_hpz(_mm256_set1_pd(-sep.hpz_m)),
        horizon(_mm256_set1_pd(sep.lookahead_s)) {}
};
// Pads a batch to a multiple of four with copies of its last pair (the rows have room).
inline void pad_batch4(double* const (&rel)[6], std::uint32_t n) {
  for (std::uint32_t q = n; q % 4 != 0; ++q)
    for (int c = 0; c < 6; ++c) rel[c][q] = rel[c][n - 1];
}
__attribute__((target("avx"))) inline __m256d blend4(__m256d m, __m256d yes, __m256d no) {
  return _mm256_or_pd(_mm256_and_pd(m, yes), _mm256_andnot_pd(m, no));
}
__attribute__((target("avx"))) inline Intrusion4 intrusion4(__m256d dx, __m256d dy, __m256d dz,
                                                            __m256d dvx, __m256d dvy, __m256d dvz,
                                                            const AvxConsts& k) {
  Intrusion4 r;
  r.h2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
  r.dist_v = _mm256_andnot_pd(k.sign, dz);
  r.in_h = _mm256_cmp_pd(r.h2, k.rpz2, _CMP_LT_OS);
  r.in_v = _mm256_cmp_pd(r.dist_v, k.hpz, _CMP_LT_OS);
  const __m256d a = _mm256_add_pd(_mm256_mul_pd(dvx, dvx), _mm256_mul_pd(dvy, dvy));
  const __m256d b = _mm256_add_pd(_mm256_mul_pd(dx, dvx), _mm256_mul_pd(dy, dvy));
  const __m256d c = _mm256_sub_pd(r.h2, k.rpz2);
  const __m256d disc = _mm256_sub_pd(_mm256_mul_pd(b, b), _mm256_mul_pd(a, c));
  r.moving_h = _mm256_cmp_pd(a, k.zero, _CMP_GT_OS);
  const __m256d sq = _mm256_sqrt_pd(_mm256_max_pd(disc, k.zero));
  r.a_safe = blend4(r.moving_h, a, k.one);
  r.minus_b = _mm256_xor_pd(b, k.sign);
  const __m256d h_in =
      blend4(r.moving_h, _mm256_div_pd(_mm256_sub_pd(r.minus_b, sq), r.a_safe), k.minus_inf);
  const __m256d h_out =
      blend4(r.moving_h, _mm256_div_pd(_mm256_add_pd(r.minus_b, sq), r.a_safe), k.inf);
  const __m256d h_ok = blend4(r.moving_h, _mm256_cmp_pd(disc, k.zero, _CMP_GT_OS),
                              _mm256_cmp_pd(c, k.zero, _CMP_LT_OS));
  const __m256d moving_v = _mm256_cmp_pd(dvz, k.zero, _CMP_NEQ_UQ);
  const __m256d dvz_safe = blend4(moving_v, dvz, k.one);
  const __m256d t1 = _mm256_div_pd(_mm256_sub_pd(k.minus_hpz, dz), dvz_safe);
  const __m256d t2 = _mm256_div_pd(_mm256_sub_pd(k.hpz, dz), dvz_safe);
  const __m256d v_in = blend4(moving_v, _mm256_min_pd(t2, t1), k.minus_inf);
  const __m256d v_out = blend4(moving_v, _mm256_max_pd(t2, t1), k.inf);
  const __m256d h_ok_v_ok = _mm256_and_pd(h_ok, _mm256_or_pd(moving_v, r.in_v));
  r.t_in = _mm256_max_pd(v_in, h_in);
  r.t_out = _mm256_min_pd(v_out, h_out);
  r.ok = _mm256_and_pd(h_ok_v_ok, _mm256_cmp_pd(r.t_in, r.t_out, _CMP_LT_OS));
  return r;
}
// accept_batch4()'s decision for four pairs given as the lane vectors of their relative states:
// bit l of the result is pair l's flag.
__attribute__((target("avx"))) inline int accept4(__m256d dx, __m256d dy, __m256d dz, __m256d dvx,
                                                  __m256d dvy, __m256d dvz, const AvxConsts& k) {
  const Intrusion4 r = intrusion4(dx, dy, dz, dvx, dvy, dvz, k);
  const __m256d closing =
      _mm256_or_pd(r.in_h, _mm256_cmp_pd(_mm256_xor_pd(r.minus_b, k.sign), k.zero, _CMP_NGE_US));
  const __m256d future = _mm256_and_pd(_mm256_and_pd(r.ok, closing),
                                       _mm256_and_pd(_mm256_cmp_pd(r.t_in, k.horizon, _CMP_LT_OS),
                                                     _mm256_cmp_pd(r.t_out, k.zero, _CMP_GT_OS)));
  return _mm256_movemask_pd(_mm256_or_pd(_mm256_and_pd(r.in_h, r.in_v), future));
}
// accept4()'s division- and root-free part, for four pairs, from the same operations on the same
// values (so the same roundings): bit l of `sure` is set when pair l is in LoS now (accept4()
// sets its bit then), bit l of `need` when pair l is not and accept4() may still set its bit
// (two horizontal roots or inside horizontally, the vertical zone reachable, closing or inside).
// A pair with neither bit is one accept4() rejects. Only `need` pairs have to go through
// accept4(), with its four divisions and root: about a third of the candidates.
struct Prefilter4 {
  int sure, need;
};
__attribute__((target("avx"))) inline Prefilter4 prefilter4(__m256d dx, __m256d dy, __m256d dz,
                                                            __m256d dvx, __m256d dvy, __m256d dvz,
                                                            const AvxConsts& k) {
  const __m256d h2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
  const __m256d in_h = _mm256_cmp_pd(h2, k.rpz2, _CMP_LT_OS);
  const __m256d in_v = _mm256_cmp_pd(_mm256_andnot_pd(k.sign, dz), k.hpz, _CMP_LT_OS);
  const __m256d a = _mm256_add_pd(_mm256_mul_pd(dvx, dvx), _mm256_mul_pd(dvy, dvy));
  const __m256d b = _mm256_add_pd(_mm256_mul_pd(dx, dvx), _mm256_mul_pd(dy, dvy));
  const __m256d c = _mm256_sub_pd(h2, k.rpz2);
  const __m256d disc = _mm256_sub_pd(_mm256_mul_pd(b, b), _mm256_mul_pd(a, c));
  const __m256d h_ok =
      blend4(_mm256_cmp_pd(a, k.zero, _CMP_GT_OS), _mm256_cmp_pd(disc, k.zero, _CMP_GT_OS),
             _mm256_cmp_pd(c, k.zero, _CMP_LT_OS));
  const __m256d v_ok = _mm256_or_pd(_mm256_cmp_pd(dvz, k.zero, _CMP_NEQ_UQ), in_v);
  const __m256d closing = _mm256_or_pd(in_h, _mm256_cmp_pd(b, k.zero, _CMP_NGE_US));
  const __m256d sure = _mm256_and_pd(in_h, in_v);
  const __m256d need = _mm256_andnot_pd(sure, _mm256_and_pd(_mm256_and_pd(h_ok, v_ok), closing));
  return {_mm256_movemask_pd(sure), _mm256_movemask_pd(need)};
}
// accept_batch() four pairs at a time; the rows must have room for n rounded up to 4.
__attribute__((target("avx"))) inline void accept_batch4(double* const (&rel)[6], std::uint32_t n,
                                                         const SeparationSpec& sep,
                                                         std::uint32_t* __restrict ok) {
  if (n == 0) return;
  pad_batch4(rel, n);
  const AvxConsts k(sep);
  for (std::uint32_t q = 0; q < n; q += 4) {
    const int bits = accept4(_mm256_loadu_pd(rel[0] + q), _mm256_loadu_pd(rel[1] + q),
                             _mm256_loadu_pd(rel[2] + q), _mm256_loadu_pd(rel[3] + q),
                             _mm256_loadu_pd(rel[4] + q), _mm256_loadu_pd(rel[5] + q), k);
    for (std::uint32_t l = 0; l < 4 && q + l < n; ++l)
      ok[q + l] = static_cast<std::uint32_t>((bits >> l) & 1);
  }
}
// geometry_batch() four pairs at a time; the rows must have room for n rounded up to 4.
__attribute__((target("avx"))) inline void geometry_batch4(double* const (&rel)[6], std::uint32_t n,
                                                           const SeparationSpec& sep,
                                                           Conflict* __restrict out) {
  if (n == 0) return;
  pad_batch4(rel, n);
  const AvxConsts k(sep);
  for (std::uint32_t q = 0; q < n; q += 4) {
    const __m256d dx = _mm256_loadu_pd(rel[0] + q), dy = _mm256_loadu_pd(rel[1] + q);
    const __m256d dvx = _mm256_loadu_pd(rel[3] + q), dvy = _mm256_loadu_pd(rel[4] + q);
    const Intrusion4 r =
        intrusion4(dx, dy, _mm256_loadu_pd(rel[2] + q), dvx, dvy, _mm256_loadu_pd(rel[5] + q), k);
    const int los = _mm256_movemask_pd(_mm256_and_pd(r.in_h, r.in_v));
    const __m256d dist_h = _mm256_sqrt_pd(r.h2);
    const __m256d g_in = _mm256_and_pd(r.ok, r.t_in), g_out = _mm256_and_pd(r.ok, r.t_out);
    const __m256d tcpa = _mm256_and_pd(
        r.moving_h,
        _mm256_min_pd(k.horizon, _mm256_max_pd(k.zero, _mm256_div_pd(r.minus_b, r.a_safe))));
    const __m256d cx = _mm256_add_pd(dx, _mm256_mul_pd(dvx, tcpa));
    const __m256d cy = _mm256_add_pd(dy, _mm256_mul_pd(dvy, tcpa));
    const __m256d dcpa =
        _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(cx, cx), _mm256_mul_pd(cy, cy)));
    alignas(32) double lane[6][4];
    _mm256_store_pd(lane[0], g_in);
    _mm256_store_pd(lane[1], g_out);
    _mm256_store_pd(lane[2], tcpa);
    _mm256_store_pd(lane[3], dcpa);
    _mm256_store_pd(lane[4], dist_h);
    _mm256_store_pd(lane[5], r.dist_v);
    store_lanes(lane, los, q, n, out);
  }
}
#endif

// Column q of a batch's relative-state rows: slot b relative to slot a of the view.
inline void put_relative(double* const (&rel)[6], std::uint32_t q, const TrafficView& t,
                         std::size_t a, std::size_t b) {
  const Eigen::Vector3d& pa = t.pos_m[a];
  const Eigen::Vector3d& pb = t.pos_m[b];
  const Eigen::Vector3d& va = t.vel_mps[a];
  const Eigen::Vector3d& vb = t.vel_mps[b];
  rel[0][q] = pb.x() - pa.x();
  rel[1][q] = pb.y() - pa.y();
  rel[2][q] = pb.z() - pa.z();
  rel[3][q] = vb.x() - va.x();
  rel[4][q] = vb.y() - va.y();
  rel[5][q] = vb.z() - va.z();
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

// The narrow-phase decision over a batch with the widest kernel `lanes` allows (8: AVX, four
// pairs per instruction; else SSE2 or scalar); every width decides the same (rows as in
// accept_batch(), room for n rounded up to 4).
inline void accept_any(int lanes, double* const (&rel)[6], std::uint32_t n,
                       const SeparationSpec& sep, std::uint32_t* __restrict ok) {
#if defined(SKYLANE_HAVE_AVX_NARROW)
  if (lanes == 8) {
    accept_batch4(rel, n, sep, ok);
    return;
  }
#endif
  accept_batch(rel, n, sep, ok);
}

// Records [b, e) of the output: the conflicts of the accepted pairs keys[b, e) (each
// (slot_a << 32) | slot_b of the view, slot_a < slot_b) with their geometry, written into
// out[b, e). rel: one worker's scratch rows (room for kWriteBatch + 4 values each).
inline constexpr std::uint32_t kWriteBatch = 256;
inline void write_conflicts(const std::uint64_t* __restrict keys, std::size_t b, std::size_t e,
                            const TrafficView& t, const SeparationSpec& sep, int lanes,
                            double* const (&rel)[6], Conflict* __restrict out) {
  for (std::size_t q0 = b; q0 < e; q0 += kWriteBatch) {
    const auto cnt = static_cast<std::uint32_t>(std::min<std::size_t>(kWriteBatch, e - q0));
    // From the view in slot order: slot_a runs are sequential, only slot_b jumps.
    for (std::uint32_t q = 0; q < cnt; ++q) {
      const std::uint64_t key = keys[q0 + q];
      put_relative(rel, q, t, key >> 32, static_cast<std::uint32_t>(key));
    }
    Conflict* __restrict dst = out + q0;
#if defined(SKYLANE_HAVE_AVX_NARROW)
    if (lanes == 8)
      geometry_batch4(rel, cnt, sep, dst);
    else
#endif
      geometry_batch(rel, cnt, sep, dst);
    for (std::uint32_t q = 0; q < cnt; ++q) {
      const std::uint64_t key = keys[q0 + q];
      const auto sa = static_cast<std::uint32_t>(key >> 32);
      const auto sb = static_cast<std::uint32_t>(key);
      dst[q].slot_a = sa;
      dst[q].slot_b = sb;
      dst[q].id_a = t.ids[sa];
      dst[q].id_b = t.ids[sb];
    }
  }
}

// The widest SIMD variant this CPU runs, at most `cap` lanes wide (GridOptions::scan_lanes; 0 =
// no cap): 8 (AVX2 box scan, AVX narrow phase), 4 (SSE2) or 1 (scalar).
inline int scan_lanes_for(int cap) {
  int lanes = 1;
#if defined(__SSE2__)
  lanes = 4;
#endif
#if defined(__x86_64__) && defined(__GNUC__)
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt")) lanes = 8;
#endif
  while (cap > 0 && lanes > cap) lanes /= 2;
  return lanes >= 4 ? lanes : 1;
}

}  // namespace skylane::traffic::detail
