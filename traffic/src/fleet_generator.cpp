#include "skylane/traffic/fleet_generator.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "skylane/traffic/random_stream.hpp"

namespace skylane::traffic {
namespace {

constexpr std::uint64_t kDepartureStream = 0x6465706172747572ull;  // "departur"
constexpr std::uint64_t kFlightStream = 0x666c696768747331ull;     // "flights1"

Region resolve(const Region& r, const planner::Area& area) {
  if (!r.empty()) return r;
  return {area.min_e_m, area.min_n_m, area.max_e_m, area.max_n_m};
}

Eigen::Vector2d draw_point(RandomStream& rng, const Region& r) {
  const double e = rng.uniform(r.min_e_m, r.max_e_m);
  const double n = rng.uniform(r.min_n_m, r.max_n_m);
  return {e, n};
}

std::optional<std::string> check(const FleetSpec& s, const planner::Area& area,
                                 const FleetDrawOptions& opt) {
  if (s.count < 0) return "fleet.count: must be >= 0";
  if (!(std::isfinite(s.departure_start_s) && std::isfinite(s.departure_end_s)))
    return "fleet.departure window: must be finite";
  if (!(s.departure_end_s >= s.departure_start_s))
    return "fleet.departure_end_s: must be >= departure_start_s";
  if (!(s.cruise_speed_min_mps > 0)) return "fleet.cruise_speed_min_mps: must be > 0";
  if (!(s.cruise_speed_max_mps >= s.cruise_speed_min_mps))
    return "fleet.cruise_speed_max_mps: must be >= cruise_speed_min_mps";
  if (!(s.min_trip_m >= 0)) return "fleet.min_trip_m: must be >= 0";
  if (!(area.max_e_m > area.min_e_m && area.max_n_m > area.min_n_m))
    return "area: must have max > min on both axes";
  if (opt.max_attempts < 1) return "max_attempts: must be >= 1";
  return std::nullopt;
}

}  // namespace

Result<FleetDraw> generate_fleet(const FleetSpec& spec, const planner::Area& area,
                                 const GroundFree& ground_free, const FleetDrawOptions& opt) {
  if (auto why = check(spec, area, opt)) return Error{*why};
  const Region from = resolve(spec.spawn_region, area), to = resolve(spec.destination_region, area);
  const std::size_t n = static_cast<std::size_t>(spec.count);
  const double w = spec.departure_end_s - spec.departure_start_s;

  std::vector<double> dep(n);
  RandomStream drng(splitmix64(spec.seed ^ kDepartureStream));
  if (spec.departures == DepartureProcess::kUniform) {
    for (double& t : dep) t = spec.departure_start_s + w * drng.uniform();
    std::sort(dep.begin(), dep.end());
  } else {
    double sum = 0;
    for (double& t : dep) {
      sum += drng.exponential(1.0);
      t = sum;
    }
    sum += drng.exponential(1.0);  // the gap after the last departure, to the window's end
    for (double& t : dep) t = spec.departure_start_s + w * (t / sum);
  }

  FleetDraw out;
  const double min_trip2 = spec.min_trip_m * spec.min_trip_m;
  for (std::size_t i = 0; i < n; ++i) {
    RandomStream rng(splitmix64(spec.seed ^ kFlightStream) + i);
    FlightIntent f;
    f.index = static_cast<std::uint32_t>(i);
    f.departure_s = dep[i];
    f.cruise_speed_mps = rng.uniform(spec.cruise_speed_min_mps, spec.cruise_speed_max_mps);
    bool found = false;
    for (int k = 0; k < opt.max_attempts && !found; ++k) {
      ++out.attempts;
      f.origin_m = draw_point(rng, from);
      found = ground_free(f.origin_m);
    }
    if (!found) {
      out.failures.push_back({f.index, DrawFailure::kNoOrigin,
                              "flight " + std::to_string(i) + ": no free origin in " +
                                  std::to_string(opt.max_attempts) + " attempts"});
      continue;
    }
    found = false;
    for (int k = 0; k < opt.max_attempts && !found; ++k) {
      ++out.attempts;
      f.destination_m = draw_point(rng, to);
      found =
          (f.destination_m - f.origin_m).squaredNorm() >= min_trip2 && ground_free(f.destination_m);
    }
    if (!found) {
      out.failures.push_back({f.index, DrawFailure::kNoDestination,
                              "flight " + std::to_string(i) + ": no free destination >= " +
                                  std::to_string(static_cast<long long>(spec.min_trip_m)) +
                                  " m away in " + std::to_string(opt.max_attempts) + " attempts"});
      continue;
    }
    out.flights.push_back(f);
  }
  return out;
}

}  // namespace skylane::traffic
