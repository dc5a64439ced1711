#pragma once
// The one-layer scene of the rejoin's flown-path tests (flown_path_test.cpp, and the traffic
// layer's rejoin in traffic_hook_test.cpp): layer [40, 50] (cruise 45 m) over open ground
// 600 m x 600 m, 2 m cells, buildings planned 2 m out (UAV radius 0.5 m + margin 1.5 m). Each
// test appends its own name, avoidance, sim and obstacles keys.

namespace skylane::test {

inline constexpr const char* kTowerLayerYaml = R"(
seed: 1
origin: {lat_deg: 52.0, lon_deg: 4.0, ground_height_m: 0}
area: {size_m: [600, 600], max_alt_m: 100}
resolution_m: 2
building_margin_m: 1.5
echelons: [[40, 50]]
fleet: {count: 0}
echelon_policy: single
dds: {enabled: false}
)";

}  // namespace skylane::test
