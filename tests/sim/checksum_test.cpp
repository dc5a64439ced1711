#include "skylane/sim/checksum.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace skylane::sim {
namespace {

std::uint64_t library(double x, double scale = 1000.0) {
  return static_cast<std::uint64_t>(std::llround(x * scale));
}

// Checksum::quantise is std::llround(x * scale) bit for bit: halves (both signs), the doubles next
// to them, zeros, the 2^52 boundary where the fast path hands over, and random states.
TEST(Checksum, QuantiseIsLlroundExactly) {
  std::vector<double> xs = {0.0, -0.0, 0.0005, -0.0005, 0.0015, -0.0015, 2.5e-3, -2.5e-3,
                            1e-300, -1e-300, 123.4565, -123.4565, 1e12, -1e12};
  for (double h = 0.5; h < 1e6; h = h * 3 + 1) {
    const double y = h + 0.5;  // a half in quantised units
    for (double v : {y, -y}) {
      xs.push_back(v / 1000);
      xs.push_back(std::nextafter(v, 0.0) / 1000);
      xs.push_back(std::nextafter(v, 2 * v) / 1000);
    }
  }
  const double two52 = 4503599627370496.0;
  for (double v : {two52, -two52, std::nextafter(two52, 0.0), -std::nextafter(two52, 0.0),
                   two52 / 2 + 0.5, -(two52 / 2 + 0.5)})
    xs.push_back(v / 1000);
  std::mt19937_64 rng(7);
  for (int i = 0; i < 200000; ++i) {
    const std::uint64_t bits = rng();
    // Metres and m/s of a run (|x| < 2^20 m), with every mantissa.
    const double x = std::ldexp(static_cast<double>(bits >> 11) / 9007199254740992.0,
                                static_cast<int>(bits % 41) - 20);
    xs.push_back((bits & 1) ? x : -x);
  }
  for (double x : xs) {
    EXPECT_EQ(Checksum::quantise(x), library(x)) << x;
    EXPECT_EQ(Checksum::quantise(x, 1.0), library(x, 1.0)) << x;
  }
  // Hand-computed: half away from zero.
  EXPECT_EQ(static_cast<std::int64_t>(Checksum::quantise(0.0025)), 3);  // 2.5 mm (0.0025 * 1000 = 2.5)
  EXPECT_EQ(static_cast<std::int64_t>(Checksum::quantise(-2.5, 1.0)), -3);
  EXPECT_EQ(static_cast<std::int64_t>(Checksum::quantise(1.4999999, 1.0)), 1);
}

}  // namespace
}  // namespace skylane::sim
