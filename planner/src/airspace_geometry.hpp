#pragma once
// Private to planner/: the airspace's obstacles as inflated prisms, exact distances, the
// box classification and the hierarchical rasteriser shared by the octree and the dense grids.
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"

namespace skylane::planner::detail {

// A building or a zone as one inflated vertical prism.
struct Prism {
  bool is_zone = false;  // false: building (3D inflation, rounded top); true: zone (horizontal)
  int index = -1;        // into AirspaceSpec::buildings or ::zones
  bool circle = false;
  Polygon poly;                    // !circle
  Eigen::Vector2d center_m{0, 0};  // circle
  double radius_m = 0;             // circle
  double floor_m = 0, top_m = 0;   // raw vertical extent
  double inflate_m = 0;  // building: uav radius + building margin (3D); zone: buffer (horizontal)
  Eigen::Vector2d lo_m{0, 0}, hi_m{0, 0};  // raw footprint bounding box
};

Prism make_building(const Building& b, int index, double inflate_m);
Prism make_zone(const NoFlyZone& z, int index, double buffer_m);

// Signed horizontal distance to the raw footprint (m): < 0 inside (minus the distance to the
// boundary), > 0 outside.
double signed_hdist(const Prism& p, const Eigen::Vector2d& q);
// Exact distance from the closed rectangle [lo, hi] to the raw footprint (0 when they meet).
double rect_hdist(const Prism& p, const Eigen::Vector2d& lo, const Eigen::Vector2d& hi);

// Exact distance from the segment [a, b] to the raw footprint (0 when they meet).
double segment_hdist(const Prism& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b);
// Point-segment and segment-segment distances in the plane (m).
double point_segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                              const Eigen::Vector2d& b);
double segment_segment_distance(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                const Eigen::Vector2d& c, const Eigen::Vector2d& d);

// Is q inside the prism's inflated volume (closed)?
bool contains(const Prism& p, const Eigen::Vector3d& q);
// Margin (m): distance to the raw volume (0 inside) minus the inflation; for a zone +inf when z
// is outside [floor, ceiling].
double margin(const Prism& p, const Eigen::Vector3d& q);

enum class Overlap : std::uint8_t { kOut, kIn, kPartial };
// The closed box [lo, hi] against the inflated volume: kIn when every point is inside, kOut when
// none is, else kPartial. Uses the centre's signed distance (1-Lipschitz bounds); conservative in
// both directions (kIn and kOut are always right; kPartial may be said of an In or Out box).
Overlap classify(const Prism& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);
// Does any point of the closed box lie in the inflated volume (exact rectangle distance)?
bool box_touches(const Prism& p, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);

// Hierarchical rasteriser over the octree lattice: lattice cell i spans [i, i+1) * res_m along
// each axis. Visits aligned power-of-two blocks from `top_size` cells down to single cells,
// drops prisms that cannot reach a block, and emits a block as soon as one prism covers it whole
// (kIn) and the block lies inside the limits; a single cell is emitted when the leaf rule says so.
enum class LeafRule : std::uint8_t {
  kCentre,        // octree: the cell's centre is inside
  kConservative,  // grids: any point of the closed cell, grown by grow_m on each side, is inside
};

struct RasterJob {
  const std::vector<Prism>* prisms = nullptr;
  double res_m = 1;
  Eigen::Vector3i lo = Eigen::Vector3i::Zero(), hi = Eigen::Vector3i::Zero();  // cells [lo, hi)
  LeafRule rule = LeafRule::kCentre;
  // kConservative only: every box test (blocks and cells) uses the box grown by grow_m on each
  // side, metres (>= 0). A block's grown box holds every cell's grown box, so kOut still prunes
  // and kIn still fills exactly.
  double grow_m = 0;
};

// Sink interface (static): `void enter(int depth, int child)` before visiting a child of the
// block at depth-1, `void fill(const Eigen::Vector3i& cell_lo, int size, int depth)` for a blocked
// block, `void leave(int depth)` after a child. depth 0 is the top block.
template <class Sink>
class Rasteriser {
 public:
  Rasteriser(const RasterJob& job, Sink& sink) : job_(job), sink_(sink) {}

  // Rasterise the aligned block of `size` cells (a power of two) with min corner `cell_lo`.
  void run(const Eigen::Vector3i& cell_lo, int size, const std::vector<int>& candidates) {
    scratch_.assign(40, {});
    scratch_[0] = candidates;
    visit(cell_lo, size, 0);
  }

 private:
  // Returns true when anything was emitted inside the block.
  bool visit(const Eigen::Vector3i& c, int size, int depth) {
    bool inside_limits = true;
    for (int a = 0; a < 3; ++a) {
      if (c[a] + size <= job_.lo[a] || c[a] >= job_.hi[a]) return false;
      if (c[a] < job_.lo[a] || c[a] + size > job_.hi[a]) inside_limits = false;
    }
    const double g = job_.rule == LeafRule::kConservative ? job_.grow_m : 0.0;
    const Eigen::Vector3d lo = job_.res_m * c.cast<double>() - Eigen::Vector3d::Constant(g);
    const Eigen::Vector3d hi =
        job_.res_m * c.cast<double>() + Eigen::Vector3d::Constant(job_.res_m * size + g);
    const std::vector<int>& in = scratch_[depth];
    std::vector<int>& out = scratch_[depth + 1];
    out.clear();
    const auto& prisms = *job_.prisms;
    if (size == 1) {
      const Eigen::Vector3d mid = 0.5 * (lo + hi);
      for (int i : in) {
        const bool hit = job_.rule == LeafRule::kCentre ? contains(prisms[i], mid)
                                                        : box_touches(prisms[i], lo, hi);
        if (hit) {
          sink_.fill(c, 1, depth);
          return true;
        }
      }
      return false;
    }
    for (int i : in) {
      const Overlap o = classify(prisms[i], lo, hi);
      if (o == Overlap::kOut) continue;
      if (o == Overlap::kIn && inside_limits) {
        sink_.fill(c, size, depth);
        return true;
      }
      out.push_back(i);
    }
    if (out.empty()) return false;
    const int half = size / 2;
    bool any = false;
    for (int child = 0; child < 8; ++child) {
      const Eigen::Vector3i cc =
          c + half * Eigen::Vector3i(child & 1, (child >> 1) & 1, (child >> 2) & 1);
      sink_.enter(depth + 1, child);
      // scratch_[depth + 1] is the children's input; each child writes scratch_[depth + 2].
      if (visit(cc, half, depth + 1)) any = true;
      sink_.leave(depth + 1);
    }
    return any;
  }

  const RasterJob& job_;
  Sink& sink_;
  std::vector<std::vector<int>> scratch_;  // per depth: the prisms still in play
};

}  // namespace skylane::planner::detail
