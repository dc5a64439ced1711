#include "skylane/sim/procedural_city.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "skylane/traffic/splitmix.hpp"

namespace skylane::sim {
namespace {

// Uniform in [0, 1) from the top 53 bits of one raw draw: identical on every platform.
double uniform01(std::mt19937_64& rng) { return traffic::unit_double(rng()); }

// Standard normal by Box-Muller from two raw draws (one value per call, no cached state).
double standard_normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - uniform01(rng);  // (0, 1]: log stays finite
  const double u2 = uniform01(rng);
  return traffic::box_muller(u1, u2);
}

}  // namespace

std::vector<planner::Building> generate_city(const ProceduralCity& city,
                                             const planner::Area& area) {
  std::vector<planner::Building> out;
  const double pitch_m = city.block_m + city.street_m;
  const double width_m = area.max_e_m - area.min_e_m;
  const double depth_m = area.max_n_m - area.min_n_m;
  if (!(pitch_m > 0) || width_m <= city.street_m || depth_m <= city.street_m) return out;
  // Blocks that fit whole with a half street on each outer side.
  const int cols = static_cast<int>(std::floor((width_m) / pitch_m));
  const int rows = static_cast<int>(std::floor((depth_m) / pitch_m));
  const int lots = std::max(1, city.lots_per_side);
  const double lot_m = city.block_m / lots;
  const double half_bldg_m = 0.5 * lot_m - city.setback_m;
  if (half_bldg_m <= 0) return out;
  // Centre the grid in the area so the leftover margin is split evenly.
  const double e0 = area.min_e_m + 0.5 * (width_m - cols * pitch_m) + 0.5 * city.street_m;
  const double n0 = area.min_n_m + 0.5 * (depth_m - rows * pitch_m) + 0.5 * city.street_m;
  const double log_median = std::log(city.height_median_m);

  std::mt19937_64 rng(city.seed);
  out.reserve(static_cast<std::size_t>(rows) * cols * lots * lots);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double be = e0 + c * pitch_m;
      const double bn = n0 + r * pitch_m;
      for (int k = 0; k < lots * lots; ++k) {
        // Two draws per lot whether built or not, so one lot's outcome never shifts another's.
        const double u = uniform01(rng);
        const double z = standard_normal(rng);
        if (u >= city.fill) continue;
        const double ce = be + (k % lots + 0.5) * lot_m;
        const double cn = bn + (k / lots + 0.5) * lot_m;
        planner::Building b;
        b.id = "b" + std::to_string(r) + "-" + std::to_string(c) + "-" + std::to_string(k);
        b.footprint.outer = {{ce - half_bldg_m, cn - half_bldg_m},
                             {ce + half_bldg_m, cn - half_bldg_m},
                             {ce + half_bldg_m, cn + half_bldg_m},
                             {ce - half_bldg_m, cn + half_bldg_m}};
        const double h = std::exp(log_median + city.height_sigma * z);
        b.height_m = std::clamp(h, city.height_min_m, city.height_max_m);
        out.push_back(std::move(b));
      }
    }
  }
  return out;
}

}  // namespace skylane::sim
