#pragma once
// Counter-based random numbers for the simulation: a draw is a pure function of its key (seed,
// entity, tick, stream), so results do not depend on slot order or thread count. Built from
// raw bits (splitmix64 finaliser), never from std:: distributions whose output is
// implementation-defined.
#include <cmath>
#include <cstdint>

namespace skylane::sim {

// splitmix64's finaliser: a bijective 64-bit mix with full avalanche.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

inline std::uint64_t key64(std::uint64_t seed, std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return mix64(mix64(mix64(seed ^ mix64(a)) ^ b) ^ (c * 0xd6e8feb86659fd93ull));
}

// Uniform in (0, 1): 53 random bits, never exactly 0 (safe for log).
inline double uniform_open01(std::uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

// Standard normal from two independent keys (Box-Muller, cosine branch).
inline double normal01(std::uint64_t k1, std::uint64_t k2) {
  const double u1 = uniform_open01(mix64(k1));
  const double u2 = uniform_open01(mix64(k2 ^ 0x5851f42d4c957f2dull));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace skylane::sim
