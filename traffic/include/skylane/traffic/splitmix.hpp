#pragma once
// The one core of skylane's seeded randomness, shared by every generator: the splitmix64 mix
// (Steele, Lea and Flood 2014; Vigna's reference constants), the raw-bits-to-double conversions
// and Box-Muller. Both designs build on it:
//   - streams (traffic::RandomStream, the fleet and the procedural city): std::mt19937_64 raw
//     words, seeded through splitmix64;
//   - counter-based draws (sim/random.hpp, the GPS error): splitmix64 of a key (seed, entity,
//     tick, axis), independent of slot order and thread count.
// Everything is integer arithmetic plus IEEE double operations that are exact or correctly
// rounded (and std::log / std::cos in Box-Muller), never std:: distributions, whose output is
// implementation-defined.
#include <cmath>
#include <cstdint>

namespace skylane::traffic {

inline constexpr std::uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ull;

// One SplitMix64 step from state x: add the golden gamma, then the finaliser. A bijective 64-bit
// mix with full avalanche; splitmix64(0) = 0xe220a8397b1dcdaf.
constexpr std::uint64_t splitmix64(std::uint64_t x) {
  x += kGoldenGamma;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

// [0, 1): the top 53 bits scaled by 2^-53 (exact; never 1).
constexpr double unit_double(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * 0x1.0p-53;
}

// (0, 1]: the top 53 bits plus one half, scaled by 2^-53: never 0 (safe for log); the largest
// 2^-54 below 1 is not a double and rounds (to even) to exactly 1.
constexpr double open_unit_double(std::uint64_t bits) {
  return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53;
}

// A standard normal from two uniforms, u1 in (0, 1] (log finite) and u2 in [0, 1): Box-Muller,
// cosine branch.
inline double box_muller(double u1, double u2) {
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace skylane::traffic
