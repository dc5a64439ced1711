#pragma once
// A seeded random stream whose doubles are bit-identical on every standard library: raw 64-bit
// words from std::mt19937_64 (fully specified by the standard), seeded through splitmix64 and
// turned into doubles by the shared core (splitmix.hpp), never by
// std::uniform_real_distribution (implementation-defined).
#include <cmath>
#include <cstdint>
#include <random>

#include "skylane/traffic/splitmix.hpp"

namespace skylane::traffic {

class RandomStream {
 public:
  explicit RandomStream(std::uint64_t seed) : gen_(splitmix64(seed)) {}
  std::uint64_t bits() { return gen_(); }
  // Uniform on [0, 1): the top 53 bits scaled by 2^-53 (exact, no rounding to 1).
  double uniform() { return unit_double(gen_()); }
  // Uniform on [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Exponential with the given mean (> 0), by inversion; 1 - u is in (0, 1].
  double exponential(double mean) { return -mean * std::log(1.0 - uniform()); }
  // Uniform integer in [0, n), n > 0, without modulo bias (Lemire's rejection on 64 bits).
  std::uint64_t below(std::uint64_t n) {
    const std::uint64_t limit = (0 - n) % n;  // 2^64 mod n
    for (;;) {
      const std::uint64_t x = gen_();
      const unsigned __int128 prod = static_cast<unsigned __int128>(x) * n;
      if (static_cast<std::uint64_t>(prod) >= limit) return static_cast<std::uint64_t>(prod >> 64);
    }
  }

 private:
  std::mt19937_64 gen_;
};

}  // namespace skylane::traffic
