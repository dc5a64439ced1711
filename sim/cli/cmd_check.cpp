// `skylane check SCENARIO [--set KEY=VALUE ...]`: validate a scenario and print a one-screen
// summary (area, city, zones, echelons, fleet). Exit 0 valid, 2 invalid (errors on stderr).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "command.hpp"
#include "skylane/planner/polygon.hpp"
#include "skylane/sim/scenario.hpp"
#include "skylane/traffic/names.hpp"

namespace {

struct Options {
  std::string file;
  std::vector<std::string> sets;
};

std::string num(double v, int prec = 1) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

void print_summary(const skylane::sim::Scenario& s) {
  using skylane::planner::NoFlyZone;
  const auto& a = s.airspace;
  std::cout << "scenario   " << s.name << " (" << s.file.string() << "), seed " << s.seed << "\n";
  std::cout << "origin     lat " << num(a.origin.lat_deg, 6) << " lon " << num(a.origin.lon_deg, 6)
            << ", ground " << num(a.origin.ground_height_m) << " m\n";
  std::cout << "area       E [" << num(a.area.min_e_m) << ", " << num(a.area.max_e_m) << "] N ["
            << num(a.area.min_n_m) << ", " << num(a.area.max_n_m) << "] m, up to "
            << num(a.area.max_alt_m) << " m, resolution " << num(a.resolution_m, 2) << " m\n";
  double footprint_m2 = 0, hmin = 0, hmax = 0, hsum = 0;
  for (std::size_t i = 0; i < a.buildings.size(); ++i) {
    const auto& b = a.buildings[i];
    double area_m2 = std::abs(skylane::planner::signed_area(b.footprint.outer));
    for (const auto& h : b.footprint.holes) area_m2 -= std::abs(skylane::planner::signed_area(h));
    footprint_m2 += area_m2;
    hmin = i ? std::min(hmin, b.height_m) : b.height_m;
    hmax = i ? std::max(hmax, b.height_m) : b.height_m;
    hsum += b.height_m;
  }
  const double area_m2 = (a.area.max_e_m - a.area.min_e_m) * (a.area.max_n_m - a.area.min_n_m);
  std::cout << "buildings  " << a.buildings.size() << " ("
            << (s.procedural          ? "procedural, city seed " + std::to_string(s.city.seed)
                : s.city_file.empty() ? "none"
                                      : s.city_file.filename().string())
            << ")";
  if (!a.buildings.empty()) {
    std::cout << ", heights " << num(hmin) << "-" << num(hmax) << " m (mean "
              << num(hsum / a.buildings.size()) << "), footprint "
              << num(100 * footprint_m2 / area_m2) << "% of the area";
  }
  std::cout << "\n";
  std::size_t circles = 0, timed = 0;
  for (const auto& z : a.zones) {
    circles += z.shape == NoFlyZone::Shape::kCircle;
    timed += z.active.has_value();
  }
  std::cout << "zones      " << a.zones.size() << " (" << a.zones.size() - circles << " polygons, "
            << circles << " circles, " << timed << " with a time window), buffer "
            << num(a.zone_buffer_m) << " m\n";
  for (std::size_t i = 0; i < a.zones.size() && i < 8; ++i) {
    const auto& z = a.zones[i];
    std::cout << "  " << z.id << ": "
              << (z.shape == NoFlyZone::Shape::kCircle
                      ? "circle r " + num(z.radius_m) + " m"
                      : std::to_string(z.polygon.outer.size()) + "-gon")
              << ", " << num(z.floor_m) << "-" << num(z.ceiling_m) << " m";
    if (z.active)
      std::cout << ", active " << num(z.active->start_s) << "-" << num(z.active->end_s) << " s";
    std::cout << "\n";
  }
  if (a.zones.size() > 8) std::cout << "  ... " << a.zones.size() - 8 << " more\n";
  std::cout << "echelons   " << a.echelons.size() << ":";
  for (const auto& e : a.echelons)
    std::cout << " [" << num(e.floor_m, 0) << ", " << num(e.ceiling_m, 0) << "]";
  std::cout << " m, policy " << skylane::traffic::to_string(s.echelon_policy) << "\n";
  const auto& f = s.fleet;
  std::cout << "fleet      " << f.count << " flights, seed " << f.seed << ", departures "
            << skylane::traffic::to_string(f.departures) << " in [" << num(f.departure_start_s, 0)
            << ", " << num(f.departure_end_s, 0) << "] s, cruise " << num(f.cruise_speed_min_mps)
            << "-" << num(f.cruise_speed_max_mps) << " m/s, trips >= " << num(f.min_trip_m, 0)
            << " m, planner " << f.planner << "\n";
  std::cout << "uav        radius " << num(s.uav.radius_m, 2) << " m, max "
            << num(s.uav.max_speed_mps) << " m/s, pitch "
            << num(s.uav.max_path_pitch_rad * 57.29577951308232) << " deg\n";
  std::cout << "separation rpz " << num(s.separation.rpz_m) << " m, hpz "
            << num(s.separation.hpz_m, 2) << " m, look-ahead " << num(s.separation.lookahead_s)
            << " s; avoidance " << skylane::traffic::to_string(s.avoidance.mode) << "; "
            << s.obstacles.size() << " moving obstacles\n";
  if (!s.targets.empty()) {
    std::size_t circles = 0;
    for (const auto& t : s.targets) circles += t.circular() ? 1 : 0;
    std::cout << "targets    " << s.targets.size() << " moving (" << s.targets.size() - circles
              << " straight, " << circles << " circular); the fleet lands on "
              << s.fleet_targets.size() << " of them; replan every "
              << num(s.target_tracking.replan_interval_s) << " s or after "
              << num(s.target_tracking.replan_distance_m) << " m\n";
  }
  std::cout << "sim        dt " << num(s.sim.dt_s, 3) << " s, duration " << num(s.sim.duration_s, 0)
            << " s; dds " << (s.dds.enabled ? "on, domain " + std::to_string(s.dds.domain) : "off")
            << "; report " << s.outputs.report.string() << "\n";
  for (const auto& n : s.notes) std::cout << "note       " << n << "\n";
}

std::function<int()> setup(CLI::App& app) {
  auto opts = std::make_shared<Options>();
  auto* sub = app.add_subcommand("check",
                                 "validate a scenario and print its summary (exit 2 when "
                                 "invalid, with file:line:column errors on stderr)");
  sub->add_option("scenario", opts->file, "scenario YAML file")->required();
  sub->add_option("--set", opts->sets,
                  "override a setting before validation: KEY=VALUE, e.g. "
                  "fleet.count=50 (repeatable)");
  return [opts] {
    auto overrides = skylane::sim::parse_overrides(opts->sets);
    if (!overrides) {
      std::cerr << "error: " << overrides.error() << "\n";
      return skylane::cli::kExitBadInput;
    }
    auto sc = skylane::sim::load_scenario(opts->file, *overrides);
    if (!sc) {
      std::cerr << sc.error() << "\n";
      return skylane::cli::kExitBadInput;
    }
    print_summary(*sc);
    return skylane::cli::kExitOk;
  };
}

}  // namespace

SKYLANE_COMMAND("check", 10, setup);
