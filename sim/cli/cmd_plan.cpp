// `skylane plan SCENARIO --from LAT,LON --to LAT,LON [--echelon K] [--planner P] [--out FILE]`:
// plans one route over the scenario's airspace, prints its row and writes it as a GeoJSON
// LineString (lon, lat, alt above ground) with its figures as properties.
// Exit 0 planned, 2 bad input or no route (blocked, outside the map, unreachable).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "plan_common.hpp"
#include "skylane/planner/grid_search.hpp"

namespace {

using skylane::cli::kExitBadInput;
using skylane::cli::kExitFailed;
using skylane::cli::kExitOk;

struct Options {
  std::string file;
  std::string from, to;
  int echelon = 0;
  std::string planner = "lining-smoothed";
  std::string out;
  double t_s = 0;
  double speed_mps = 0;
};

// "lat,lon" in degrees; nullopt with a reason when malformed or out of range.
std::optional<std::pair<double, double>> parse_lat_lon(const std::string& s, std::string& why) {
  const auto comma = s.find(',');
  if (comma == std::string::npos) {
    why = "expected LAT,LON in degrees, got '" + s + "'";
    return std::nullopt;
  }
  try {
    std::size_t used1 = 0, used2 = 0;
    const std::string a = s.substr(0, comma), b = s.substr(comma + 1);
    const double lat = std::stod(a, &used1), lon = std::stod(b, &used2);
    if (used1 != a.size() || used2 != b.size() || !std::isfinite(lat) || !std::isfinite(lon)) {
      why = "expected LAT,LON in degrees, got '" + s + "'";
      return std::nullopt;
    }
    if (lat < -90 || lat > 90) {
      why = "latitude " + a + " is outside [-90, 90]";
      return std::nullopt;
    }
    if (lon < -180 || lon > 180) {
      why = "longitude " + b + " is outside [-180, 180]";
      return std::nullopt;
    }
    return std::make_pair(lat, lon);
  } catch (const std::exception&) {
    why = "expected LAT,LON in degrees, got '" + s + "'";
    return std::nullopt;
  }
}

nlohmann::json to_geojson(const skylane::planner::Route& r, const skylane::planner::LocalFrame& f) {
  nlohmann::json coords = nlohmann::json::array();
  for (const auto& p : r.waypoints_m) {
    const auto g = f.to_geodetic(p);
    coords.push_back({g.lon_deg, g.lat_deg, g.alt_m});
  }
  return {{"type", "FeatureCollection"},
          {"features",
           {{{"type", "Feature"},
             {"geometry", {{"type", "LineString"}, {"coordinates", coords}}},
             {"properties",
              {{"planner", r.planner},
               {"echelon", r.echelon},
               {"length_m", r.length_m},
               {"length_enu_m", r.length_enu_m},
               {"waypoints", r.waypoints_m.size()},
               {"expansions", r.expansions},
               {"straight", r.straight},
               {"max_pitch_deg", r.max_pitch_deg},
               {"min_pitch_deg", r.min_pitch_deg}}}}}}};
}

int run(const Options& o) {
  std::string why;
  const auto from = parse_lat_lon(o.from, why);
  if (!from) {
    std::cerr << "error: --from: " << why << "\n";
    return kExitBadInput;
  }
  const auto to = parse_lat_lon(o.to, why);
  if (!to) {
    std::cerr << "error: --to: " << why << "\n";
    return kExitBadInput;
  }
  auto loaded = skylane::cli::load_airspace(o.file);
  if (!loaded) return kExitBadInput;
  skylane::planner::RoutePlanner rp(loaded->airspace,
                                    skylane::cli::planner_options(loaded->scenario));
  const auto a = rp.frame().to_enu(from->first, from->second, 0);
  const auto b = rp.frame().to_enu(to->first, to->second, 0);
  skylane::planner::RouteRequest req;
  req.origin_m = a.head<2>();
  req.destination_m = b.head<2>();
  req.echelon = o.echelon;
  req.planner = o.planner;
  req.t_s = o.t_s;
  req.cruise_speed_mps =
      o.speed_mps > 0 ? o.speed_mps : loaded->scenario.fleet.cruise_speed_max_mps;
  const auto r = rp.plan(req);
  if (r.status != skylane::planner::PlanStatus::kOk) {
    std::cerr << "error: no route (" << skylane::planner::to_string(r.status) << "): " << r.detail
              << "\n";
    return kExitBadInput;
  }
  std::printf(
      "planner          status  length_m  enu_length_m  waypoints  expansions  time_ms  "
      "max_pitch_deg  min_pitch_deg  straight\n");
  std::printf("%-16s %-7s %9.3f %13.3f %10zu %11llu %8.3f %14.3f %14.3f  %s\n", r.planner.c_str(),
              "ok", r.length_m, r.length_enu_m, r.waypoints_m.size(),
              static_cast<unsigned long long>(r.expansions), r.plan_time_s * 1e3, r.max_pitch_deg,
              r.min_pitch_deg, r.straight ? "yes" : "no");
  if (!o.out.empty()) {
    std::ofstream f(o.out);
    f << to_geojson(r, rp.frame()).dump(2) << "\n";
    if (!f) {
      std::cerr << "error: " << o.out << ": cannot write\n";
      return kExitFailed;
    }
  }
  return kExitOk;
}

std::function<int()> setup(CLI::App& app) {
  auto o = std::make_shared<Options>();
  auto* sub = app.add_subcommand("plan", "plan one route over a scenario's airspace");
  sub->add_option("scenario", o->file, "scenario YAML file")->required();
  sub->add_option("--from", o->from, "origin LAT,LON (degrees, on the ground)")->required();
  sub->add_option("--to", o->to, "destination LAT,LON (degrees)")->required();
  sub->add_option("--echelon", o->echelon, "echelon index (0 = lowest)")->capture_default_str();
  sub->add_option("--planner", o->planner,
                  "astar, improved, weighted, bidirectional, lining, "
                  "lining-smoothed")
      ->capture_default_str();
  sub->add_option("--time", o->t_s, "simulation time (s): zones active then are avoided")
      ->capture_default_str();
  sub->add_option("--speed", o->speed_mps, "cruise speed (m/s; default: the fleet's maximum)");
  sub->add_option("--out", o->out, "write the route as a GeoJSON LineString");
  return [o] { return run(*o); };
}

}  // namespace

SKYLANE_COMMAND("plan", 30, setup);
