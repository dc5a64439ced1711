#pragma once
// A procedural city: a Manhattan grid of square blocks separated by streets, each block cut into
// lots, a seeded share of the lots built up with a box whose height follows a clipped lognormal.
// Deterministic from its seed on every build: the RNG arithmetic is our own (raw 64-bit draws
// from std::mt19937_64 turned into uniforms and normals here), never std distributions.
#include <cstdint>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"

namespace skylane::sim {

struct ProceduralCity {
  std::uint64_t seed = 1;     // city stream; derived from the scenario seed unless given
  double block_m = 80;        // block edge (m), > 0
  double street_m = 20;       // street width between blocks (m), > 0
  int lots_per_side = 2;      // a block is cut into lots_per_side^2 square lots, [1, 16]
  double setback_m = 2;       // free margin around each building inside its lot (m), >= 0
  double height_min_m = 10;   // building height distribution: lognormal clipped to
  double height_max_m = 100;  // [min, max] with the given median and log-space sigma
  double height_median_m = 25;
  double height_sigma = 0.5;  // standard deviation of ln(height), >= 0
  double fill = 0.8;          // probability that a lot holds a building, [0, 1]
};

// The buildings of `city` inside `area`: only whole blocks that fit in the area are built; the
// grid is anchored at the area's south-west corner plus half a street, so the area's edges are
// streets. Footprints are counter-clockwise squares (ENU metres); ids "b<row>-<col>-<lot>".
std::vector<planner::Building> generate_city(const ProceduralCity& city, const planner::Area& area);

}  // namespace skylane::sim
