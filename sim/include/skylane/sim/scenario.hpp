#pragma once
// A scenario: everything one run needs, validated, in SI units and the local ENU frame.
// Loaded from YAML by load_scenario(); every error names file:line:column, the field and the rule.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/planner/result.hpp"
#include "skylane/traffic/traffic_spec.hpp"

namespace skylane::sim {

// How the city's buildings came to be (after loading, airspace.buildings holds them all).
struct ProceduralCity {
  std::uint64_t seed = 1;
  double block_m = 80;           // block edge
  double street_m = 20;          // street width
  double height_min_m = 10;      // building height distribution: lognormal clipped to
  double height_max_m = 100;     // [min, max] with the given median
  double height_median_m = 25;
  double fill = 0.8;             // fraction of a block's lots that hold a building
};

struct SimSpec {
  double dt_s = 0.1;
  double duration_s = 1800;
  double gps_sigma_h_m = 0;  // GPS error model on the position the controller sees
  double gps_sigma_v_m = 0;
  Eigen::Vector3d wind_mps{0, 0, 0};
};

struct OutputSpec {
  std::filesystem::path report = "skylane-report.json";
  std::filesystem::path trajectories;  // empty: none
  int trajectory_every_ticks = 10;
  std::filesystem::path geojson;  // empty: none
};

struct DdsSpec {
  bool enabled = true;
  int domain = 0;
  std::string interface;      // empty: loopback only
  int state_every_ticks = 1;  // in `run`; `serve` publishes every tick
};

struct Scenario {
  std::filesystem::path file;  // where it was loaded from (paths inside resolve relative to it)
  std::string name;
  std::uint64_t seed = 1;
  planner::AirspaceSpec airspace;
  bool procedural = false;
  ProceduralCity city;  // when procedural
  traffic::FleetSpec fleet;
  traffic::UavModel uav;
  traffic::SeparationSpec separation;
  traffic::EchelonPolicy echelon_policy = traffic::EchelonPolicy::kConflictAware;
  traffic::AvoidanceSpec avoidance;
  std::vector<traffic::MovingObstacleSpec> obstacles;
  SimSpec sim;
  OutputSpec outputs;
  DdsSpec dds;
};

// Reads, validates and fully resolves a scenario file (GeoJSON imports read, procedural city
// generated). Errors read "file:line:column: field.path: what is wrong".
Result<Scenario> load_scenario(const std::filesystem::path& file);

}  // namespace skylane::sim
