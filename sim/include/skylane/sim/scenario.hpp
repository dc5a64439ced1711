#pragma once
// A scenario: everything one run needs, validated, in SI units and the local ENU frame.
// Loaded from YAML by load_scenario(); every error names file:line:column, the field and the rule.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"
#include "skylane/planner/result.hpp"
#include "skylane/sim/procedural_city.hpp"
#include "skylane/traffic/moving_target.hpp"
#include "skylane/traffic/traffic_spec.hpp"

namespace skylane::sim {

struct SimSpec {
  double dt_s = 0.1;
  double duration_s = 1800;
  double gps_sigma_h_m = 0;  // GPS error model on the position the controller sees
  double gps_sigma_v_m = 0;
  std::uint64_t gps_seed = 1;  // GPS error stream; derived from the scenario seed unless given
  Eigen::Vector3d wind_mps{0, 0, 0};  // ENU, constant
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
  ProceduralCity city;                    // when procedural
  std::filesystem::path city_file;        // when from GeoJSON or OSM (resolved path)
  double default_building_height_m = 10;  // imported footprints with neither height nor levels
  double level_height_m = 3;              // metres per `building:levels`
  traffic::FleetSpec fleet;
  traffic::UavModel uav;
  traffic::SeparationSpec separation;
  traffic::EchelonPolicy echelon_policy = traffic::EchelonPolicy::kConflictAware;
  traffic::AvoidanceSpec avoidance;
  std::vector<traffic::MovingObstacleSpec> obstacles;
  // Moving landing targets (`targets`), how flights track them (`target_tracking`), and the
  // targets the fleet's flights land on (`fleet.destination_targets`, indices into `targets`;
  // flight i lands on fleet_targets[i % size]; empty: static destinations).
  std::vector<traffic::MovingTargetSpec> targets;
  traffic::TargetTrackingSpec target_tracking;
  std::vector<std::size_t> fleet_targets;
  SimSpec sim;
  OutputSpec outputs;
  DdsSpec dds;
  // What the loader changed or dropped on import (features outside the area, ...), one line each;
  // also logged at info level.
  std::vector<std::string> notes;
};

// `key.path=value` settings applied to the YAML tree before validation (the CLI's --set and
// sweep): the value is parsed as YAML (so `[[60, 120]]` is a list); sequence items are addressed
// by index (`zones.0.floor_m`). Errors in an overridden value name the override.
using Overrides = std::vector<std::pair<std::string, std::string>>;

// Splits command-line "KEY=VALUE" strings (--set, golden files' "overrides") at the first '=';
// an entry without '=' or without a key is an error naming it.
Result<Overrides> parse_overrides(const std::vector<std::string>& sets);

// Seed of one consumer's stream ("fleet", "city", "gps", ...) derived from the scenario seed:
// splitmix64 of the seed mixed with a 64-bit FNV-1a hash of the name. Stable across builds.
std::uint64_t derive_seed(std::uint64_t scenario_seed, std::string_view stream);

// Why a no-fly zone built outside a scenario file (a DDS zone-add command, say) is unusable, or
// nullopt: non-finite values, more than kMaxZoneVertices vertices, a ring that is not simple
// (planner::ring_problem, outer and holes), radius <= 0, floor < 0 or not below the ceiling, an
// empty or inverted time window, or a zone wholly outside `area`. The same rules as the loader's.
inline constexpr std::size_t kMaxZoneVertices = 100000;
std::optional<std::string> zone_problem(const planner::NoFlyZone& zone, const planner::Area& area);

// At most kMaxErrors are listed (then "... and N more"), one per line in the message.
inline constexpr int kMaxErrors = 50;

// Reads, validates and fully resolves a scenario file (GeoJSON / OSM / ED-269 imports read,
// procedural city generated). Errors read "file:line:column: field.path: what is wrong", in
// file order; a file that cannot be opened gives "file: cannot open ...".
Result<Scenario> load_scenario(const std::filesystem::path& file, const Overrides& overrides = {});

// Same from YAML text; `file` names it in messages and its folder resolves relative paths.
Result<Scenario> load_scenario_text(const std::string& yaml, const std::filesystem::path& file,
                                    const Overrides& overrides = {});

}  // namespace skylane::sim
