#pragma once
// Counter-based random numbers for the simulation: a draw is a pure function of its key (seed,
// entity, tick, stream), so results do not depend on slot order or thread count. Built on the
// shared splitmix64 core (traffic/splitmix.hpp), like the seeded streams of the fleet and city.
#include <cstdint>

#include "skylane/traffic/splitmix.hpp"

namespace skylane::sim {

inline std::uint64_t key64(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  using traffic::splitmix64;
  return splitmix64(splitmix64(splitmix64(seed ^ splitmix64(a)) ^ b) ^ (c * 0xd6e8feb86659fd93ull));
}

// Standard normal from two independent keys (Box-Muller, cosine branch).
inline double normal01(std::uint64_t k1, std::uint64_t k2) {
  const double u1 = traffic::open_unit_double(traffic::splitmix64(k1));
  const double u2 = traffic::open_unit_double(traffic::splitmix64(k2 ^ 0x5851f42d4c957f2dull));
  return traffic::box_muller(u1, u2);
}

}  // namespace skylane::sim
