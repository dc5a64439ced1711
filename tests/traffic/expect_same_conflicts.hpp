#pragma once
// Test helper shared by the conflict detectors' tests: two outputs are the same conflict list,
// record for record, every field bit for bit (signed zeros included): the detectors' batched
// geometry must be the all-pairs detector's exactly.
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <span>

#include "skylane/traffic/conflict_detector.hpp"

inline void expect_same(std::span<const skylane::traffic::Conflict> a,
                        std::span<const skylane::traffic::Conflict> b) {
  ASSERT_EQ(a.size(), b.size());
  const auto bits = [](double x) { return std::bit_cast<std::uint64_t>(x); };
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].slot_a, b[k].slot_a) << k;
    ASSERT_EQ(a[k].slot_b, b[k].slot_b) << k;
    ASSERT_EQ(a[k].id_a, b[k].id_a);
    ASSERT_EQ(a[k].id_b, b[k].id_b);
    ASSERT_EQ(bits(a[k].geo.t_in_s), bits(b[k].geo.t_in_s)) << k;
    ASSERT_EQ(bits(a[k].geo.t_out_s), bits(b[k].geo.t_out_s)) << k;
    ASSERT_EQ(bits(a[k].geo.tcpa_s), bits(b[k].geo.tcpa_s)) << k;
    ASSERT_EQ(bits(a[k].geo.dcpa_m), bits(b[k].geo.dcpa_m)) << k;
    ASSERT_EQ(bits(a[k].geo.dist_h_m), bits(b[k].geo.dist_h_m)) << k;
    ASSERT_EQ(bits(a[k].geo.dist_v_m), bits(b[k].geo.dist_v_m)) << k;
    ASSERT_EQ(a[k].geo.los, b[k].geo.los);
  }
}
