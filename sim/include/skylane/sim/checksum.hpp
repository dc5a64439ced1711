#pragma once
// The run checksum: a 64-bit FNV-1a over 64-bit words (instead of bytes), with a splitmix
// finaliser per tick. States are quantised first (mm, mm/s) so the hash says "same trajectory to
// the millimetre", and two runs compare at a glance.
#include <Eigen/Core>
#include <cmath>
#include <cstdint>

#include "skylane/traffic/splitmix.hpp"

namespace skylane::sim {

class Checksum {
 public:
  static constexpr std::uint64_t kOffset = 0xcbf29ce484222325ull;
  static constexpr std::uint64_t kPrime = 0x100000001b3ull;

  void word(std::uint64_t w) { h_ = (h_ ^ w) * kPrime; }
  // Quantised to 1/scale (scale 1000: mm for metres), rounded half away from zero.
  void quantised(double x, double scale = 1000.0) { word(quantise(x, scale)); }
  // The word quantised() folds in (for callers that quantise in parallel and fold in order).
  // std::llround(x * scale) exactly, without the library call where |x * scale| < 2^52 (every
  // state of the run): there the truncation t and the fraction y - t are exact, and half away from
  // zero is one comparison of the fraction. Larger, infinite or NaN values go to std::llround.
  static std::uint64_t quantise(double x, double scale = 1000.0) {
    const double y = x * scale;
    if (std::fabs(y) < 4503599627370496.0) {
      const auto t = static_cast<std::int64_t>(y);
      const double f = y - static_cast<double>(t);
      return static_cast<std::uint64_t>(t + (f >= 0.5) - (f <= -0.5));
    }
    return static_cast<std::uint64_t>(std::llround(y));
  }
  void vec(const Eigen::Vector3d& v, double scale = 1000.0) {
    quantised(v.x(), scale);
    quantised(v.y(), scale);
    quantised(v.z(), scale);
  }
  // Closes a tick: avalanche so that a change in tick k spreads into every later value.
  void seal() { h_ = traffic::splitmix64(h_); }
  std::uint64_t value() const { return h_; }

 private:
  std::uint64_t h_ = kOffset;
};

}  // namespace skylane::sim
