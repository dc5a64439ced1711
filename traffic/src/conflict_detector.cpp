#include "skylane/traffic/conflict_detector.hpp"

#include <algorithm>
#include <cmath>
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
}

std::span<const Conflict> GridConflictDetector::detect(const TrafficView& t) {
  out_.clear();
  found_.clear();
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

  const int K = opt_.time_slices;
  const double T = std::max(0.0, sep_.lookahead_s);
  const double dt_slice = T / K;
  // Outward slack so that rounding in the narrow phase can never find a pair the bins missed.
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
  std::size_t nx = 0, ny = 0, nz = 0;
  for (;;) {
    nx = static_cast<std::size_t>((hi.x() - lo.x()) / cell_h) + 1;
    ny = static_cast<std::size_t>((hi.y() - lo.y()) / cell_h) + 1;
    nz = static_cast<std::size_t>((hi.z() - lo.z()) / cell_v) + 1;
    const double cells = static_cast<double>(nx) * ny * nz * K;
    if (cells <= static_cast<double>(opt_.max_cells)) break;
    const double grow = std::cbrt(cells / static_cast<double>(opt_.max_cells)) * 1.01;
    cell_h *= grow;
    cell_v *= grow;
  }
  const std::size_t n_cells = nx * ny * nz * static_cast<std::size_t>(K);
  stats_.cells = n_cells;
  stats_.cell_h_m = cell_h;
  stats_.cell_v_m = cell_v;
  const auto bin = [](double x, double cell, std::size_t count) {
    const double f = std::floor(x / cell);
    return static_cast<std::size_t>(std::clamp(f, 0.0, static_cast<double>(count - 1)));
  };

  // Spatial order: the UAVs sorted by the cell of their current position (ties by slot), so that
  // consecutive UAVs touch neighbouring cell lists and states (cache locality). The output is
  // put back in slot order at the end.
  order_key_.resize(m);
  for (std::size_t a = 0; a < m; ++a) {
    const Eigen::Vector3d& p = t.pos_m[slots_[a]];
    const std::uint64_t c =
        (bin(p.z() - lo.z(), cell_v, nz) * ny + bin(p.y() - lo.y(), cell_h, ny)) * nx +
        bin(p.x() - lo.x(), cell_h, nx);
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

  // Entries: each UAV's slice boxes, binned.
  entry_begin_.assign(m + 1, 0);
  entry_cell_.clear();
  entry_box_.clear();
  for (std::size_t a = 0; a < m; ++a) {
    entry_begin_[a] = static_cast<std::uint32_t>(entry_cell_.size());
    const Eigen::Vector3d& p = pos_[a];
    const Eigen::Vector3d& v = vel_[a];
    for (int k = 0; k < K; ++k) {
      const Eigen::Vector3d q0 = p + v * (dt_slice * k), q1 = p + v * (dt_slice * (k + 1));
      std::size_t b0[3], b1[3];
      Box box{};
      for (int ax = 0; ax < 3; ++ax) {
        const double half = ax < 2 ? half_h : half_v;
        const double cmin = std::min(q0[ax], q1[ax]), cmax = std::max(q0[ax], q1[ax]);
        // Relative to the grid origin; the slack (>= 16 float ulps) also covers the rounding of
        // the float copy kept for the overlap test.
        const double rmin = cmin - lo[ax], rmax = cmax - lo[ax];
        const double bmin = rmin - half - slack(rmin), bmax = rmax + half + slack(rmax);
        const double cell = ax < 2 ? cell_h : cell_v;
        const std::size_t cnt = ax == 0 ? nx : ax == 1 ? ny : nz;
        b0[ax] = bin(bmin, cell, cnt);
        b1[ax] = bin(bmax, cell, cnt);
        box.lo[ax] = static_cast<float>(bmin);
        box.hi[ax] = static_cast<float>(bmax);
      }
      for (std::size_t iz = b0[2]; iz <= b1[2]; ++iz)
        for (std::size_t iy = b0[1]; iy <= b1[1]; ++iy)
          for (std::size_t ix = b0[0]; ix <= b1[0]; ++ix) {
            entry_cell_.push_back(static_cast<std::uint32_t>(
                ((static_cast<std::size_t>(k) * nz + iz) * ny + iy) * nx + ix));
            entry_box_.push_back(box);
          }
    }
  }
  entry_begin_[m] = static_cast<std::uint32_t>(entry_cell_.size());
  const std::size_t n_entries = entry_cell_.size();
  stats_.entries = n_entries;

  // Counting sort of the entries by cell; items inside a cell stay in ascending UAV order.
  cell_begin_.assign(n_cells + 1, 0);
  for (std::uint32_t c : entry_cell_) ++cell_begin_[c + 1];
  for (std::size_t c = 0; c < n_cells; ++c) cell_begin_[c + 1] += cell_begin_[c];
  for (auto& v : cell_box_) v.resize(n_entries);
  cell_uav_.resize(n_entries);
  entry_pos_.resize(n_entries);
  // cell_begin_[c] is used as the fill cursor, then restored by shifting.
  for (std::size_t a = 0; a < m; ++a) {
    for (std::uint32_t e = entry_begin_[a]; e < entry_begin_[a + 1]; ++e) {
      const std::uint32_t q = cell_begin_[entry_cell_[e]]++;
      for (int c = 0; c < 3; ++c) {
        cell_box_[c][q] = entry_box_[e].lo[c];
        cell_box_[c + 3][q] = entry_box_[e].hi[c];
      }
      cell_uav_[q] = static_cast<std::uint32_t>(a);
      entry_pos_[e] = q;
    }
  }
  for (std::size_t c = n_cells; c > 0; --c) cell_begin_[c] = cell_begin_[c - 1];
  cell_begin_[0] = 0;

  // Candidate pairs a < b sharing a cell with overlapping slice boxes, each evaluated once.
  mark_.assign(m, 0);
  std::size_t candidates = 0, visits = 0;
  for (std::size_t a = 0; a < m; ++a) {
    const std::uint32_t sa = slots_[a];
    const std::uint32_t tag = static_cast<std::uint32_t>(a) + 1;
    for (std::uint32_t e = entry_begin_[a]; e < entry_begin_[a + 1]; ++e) {
      const std::uint32_t end = cell_begin_[entry_cell_[e] + 1];
      const Box& mine = entry_box_[e];
      const std::uint32_t begin = entry_pos_[e] + 1;
      if (begin >= end) continue;
      visits += end - begin;
      // Overlap flags of the cell's later items (a vectorisable loop), then the rare hits go
      // through the marker and the narrow phase.
      if (hit_mask_.size() < end - begin) hit_mask_.resize(end - begin);
      overlap_mask(cell_box_, begin, end, mine.lo, mine.hi, hit_mask_.data());
      for (std::uint32_t h = 0; h < end - begin; ++h) {
        if (!hit_mask_[h]) continue;
        const std::uint32_t b = cell_uav_[begin + h];
        if (mark_[b] == tag) continue;
        mark_[b] = tag;
        ++candidates;
        const std::uint32_t sb = slots_[b];
        // Lower slot first, exactly as the all-pairs detector evaluates the pair.
        const bool fwd = sa < sb;
        const std::size_t lo_a = fwd ? a : b, hi_a = fwd ? b : a;
        PairGeometry g;
        if (narrow_phase(pos_[lo_a], vel_[lo_a], pos_[hi_a], vel_[hi_a], sep_, g)) {
          const std::uint32_t s0 = slots_[lo_a], s1 = slots_[hi_a];
          found_.push_back({s0, s1, t.ids[s0], t.ids[s1], g});
        }
      }
    }
  }

  // Back to slot order: a counting sort on slot_a, then each (short) bucket by slot_b.
  bucket_.assign(n + 1, 0);
  for (const Conflict& c : found_) ++bucket_[c.slot_a + 1];
  for (std::size_t s = 0; s < n; ++s) bucket_[s + 1] += bucket_[s];
  perm_.resize(found_.size());
  for (std::uint32_t i = 0; i < found_.size(); ++i) perm_[bucket_[found_[i].slot_a]++] = i;
  std::uint32_t start = 0;
  for (std::size_t s = 0; s < n; ++s) {
    const std::uint32_t end = bucket_[s];
    std::sort(perm_.begin() + start, perm_.begin() + end, [&](std::uint32_t x, std::uint32_t y) {
      return found_[x].slot_b < found_[y].slot_b;
    });
    start = end;
  }
  out_.resize(found_.size());
  for (std::size_t i = 0; i < perm_.size(); ++i) out_[i] = found_[perm_[i]];
  stats_.candidates = candidates;
  stats_.visits = visits;
  return out_;
}

}  // namespace skylane::traffic
