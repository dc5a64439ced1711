#include "skylane/traffic/random_stream.hpp"

#include <gtest/gtest.h>

using skylane::traffic::RandomStream;
using skylane::traffic::splitmix64;

TEST(RandomStream, SplitMix64ReferenceValues) {
  // First outputs of the reference SplitMix64 generator (Vigna) from state 0: each output is
  // splitmix64(state) with state advanced by the golden gamma.
  EXPECT_EQ(splitmix64(0), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(splitmix64(0x9E3779B97F4A7C15ull), 0x6E789E6AA1B965F4ull);
}

TEST(RandomStream, Mt19937_64IsTheStandardEngine) {
  // The standard fixes mt19937_64's 10000th output for the default seed 5489.
  std::mt19937_64 ref;
  ref.discard(9999);
  EXPECT_EQ(ref(), 9981545732273789042ull);
}

TEST(RandomStream, UniformFromTheTop53Bits) {
  RandomStream a(42), b(42);
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t bits = b.bits();
    const double u = a.uniform();
    EXPECT_EQ(u, static_cast<double>(bits >> 11) / 9007199254740992.0);
    EXPECT_GE(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
}

TEST(RandomStream, BelowIsInRangeAndCoversIt) {
  RandomStream r(3);
  int seen[7] = {};
  for (int i = 0; i < 7000; ++i) {
    const auto k = r.below(7);
    ASSERT_LT(k, 7u);
    ++seen[k];
  }
  for (int c : seen) EXPECT_NEAR(c, 1000, 150);
}

TEST(RandomStream, ExponentialMean) {
  RandomStream r(9);
  double s = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) s += r.exponential(2.5);
  EXPECT_NEAR(s / n, 2.5, 4 * 2.5 / std::sqrt(n));
}
