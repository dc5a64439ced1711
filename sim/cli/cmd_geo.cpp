// `skylane geo inverse|direct [--method vincenty|haversine|karney]`: a batch geodesic solver in
// the manner of GeographicLib's GeodSolve. Reads whitespace-separated lines on stdin and writes
// one line per input line on stdout:
//   inverse  in: lat1 lon1 lat2 lon2        out: s12 azi1 azi2 method
//   direct   in: lat1 lon1 azi1 s12         out: lat2 lon2 azi2
// Degrees and metres; metres printed to 1e-6, degrees to 1e-9; azi2 is the forward azimuth at
// point 2. A bad line prints `error: line N: reason` on stderr and `nan nan nan` on stdout, the
// following lines continue, and the exit code is 1 if any line failed.
#include <CLI/CLI.hpp>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "command.hpp"
#include "skylane/planner/geodesy.hpp"

namespace {

namespace geo = skylane::planner::geo;

enum class Problem { kInverse, kDirect };

struct Options {
  std::string method = "vincenty";
};

struct LineFormat {
  std::array<const char*, 4> names;
  std::array<bool, 4> is_lat;  // fields that must lie in [-90, 90]
};
constexpr LineFormat kInverseFormat{{"lat1", "lon1", "lat2", "lon2"}, {true, false, true, false}};
constexpr LineFormat kDirectFormat{{"lat1", "lon1", "azi1", "s12"}, {true, false, false, false}};

// Parses the four numbers of one line; on failure returns false with `reason` set.
bool parse_line(std::string_view text, const LineFormat& format, std::array<double, 4>& out,
                std::string& reason) {
  const auto& names = format.names;
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    size_t start = i;
    while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i > start) words.push_back(text.substr(start, i - start));
  }
  if (words.size() != names.size()) {
    reason = "expected 4 fields (" + std::string(names[0]) + " " + names[1] + " " + names[2] + " " +
             names[3] + "), got " + std::to_string(words.size());
    return false;
  }
  for (size_t k = 0; k < words.size(); ++k) {
    std::string_view w = words[k];
    // from_chars takes no leading '+'; accept it as GeodSolve does.
    std::string_view digits = (w.size() > 1 && w[0] == '+') ? w.substr(1) : w;
    double v = 0;
    auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    if (ec != std::errc() || end != digits.data() + digits.size()) {
      reason = std::string(names[k]) + ": '" + std::string(w) + "' is not a number";
      return false;
    }
    if (!std::isfinite(v)) {
      reason = std::string(names[k]) + ": '" + std::string(w) + "' is not a finite number";
      return false;
    }
    out[k] = v;
  }
  for (size_t k = 0; k < names.size(); ++k) {
    if (format.is_lat[k] && (out[k] < -90 || out[k] > 90)) {
      reason =
          std::string(names[k]) + " = " + std::string(words[k]) + " is outside [-90, 90] degrees";
      return false;
    }
  }
  return true;
}

// Fixed-point with the given decimals; -0 printed as 0.
std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v + 0.0);
  std::string s(buf);
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);
  return s;
}

// Calls the solver named by --method with the line's four numbers.
template <class Haversine, class Karney, class Vincenty>
auto solve(const std::array<double, 4>& in, const std::string& method, Haversine haversine,
           Karney karney, Vincenty vincenty) {
  if (method == "haversine") return haversine(in[0], in[1], in[2], in[3], geo::kMeanEarthRadius_m);
  if (method == "karney") return karney(in[0], in[1], in[2], in[3], geo::kWgs84);
  return vincenty(in[0], in[1], in[2], in[3], geo::kWgs84);  // falls back to Karney
}

std::string solve_inverse(const std::array<double, 4>& in, const std::string& method) {
  geo::InverseSolution r =
      solve(in, method, geo::haversine_inverse, geo::karney_inverse, geo::geodesic_inverse);
  return fixed(r.s12_m, 6) + " " + fixed(r.azi1_deg, 9) + " " + fixed(r.azi2_deg, 9) + " " +
         geo::to_string(r.method);
}

std::string solve_direct(const std::array<double, 4>& in, const std::string& method) {
  geo::DirectSolution r =
      solve(in, method, geo::haversine_direct, geo::karney_direct, geo::geodesic_direct);
  return fixed(r.lat2_deg, 9) + " " + fixed(r.lon2_deg, 9) + " " + fixed(r.azi2_deg, 9);
}

int run(Problem problem, const Options& opt) {
  const LineFormat& format = problem == Problem::kInverse ? kInverseFormat : kDirectFormat;
  std::string text, reason;
  std::array<double, 4> in{};
  long line = 0;
  bool any_failed = false;
  while (std::getline(std::cin, text)) {
    ++line;
    if (!parse_line(text, format, in, reason)) {
      std::cerr << "error: line " << line << ": " << reason << "\n";
      std::cout << "nan nan nan\n";
      any_failed = true;
      continue;
    }
    std::cout << (problem == Problem::kInverse ? solve_inverse(in, opt.method)
                                               : solve_direct(in, opt.method))
              << "\n";
  }
  std::cout.flush();
  return any_failed ? skylane::cli::kExitFailed : skylane::cli::kExitOk;
}

std::function<int()> setup(CLI::App& app) {
  auto* geo_cmd = app.add_subcommand(
      "geo",
      "batch geodesic solver on WGS84 (like GeodSolve): one problem per stdin line, one answer "
      "per stdout line; degrees and metres");
  geo_cmd->require_subcommand(1);
  auto opt = std::make_shared<Options>();
  auto* inverse = geo_cmd->add_subcommand(
      "inverse",
      "read 'lat1 lon1 lat2 lon2' lines, print 's12 azi1 azi2 method' (s12 in m to 1e-6, "
      "azimuths in degrees to 1e-9, azi2 the forward azimuth at point 2; method: which "
      "solver answered)");
  auto* direct = geo_cmd->add_subcommand(
      "direct", "read 'lat1 lon1 azi1 s12' lines, print 'lat2 lon2 azi2' (degrees to 1e-9)");
  for (auto* sub : {inverse, direct}) {
    sub->add_option("--method", opt->method,
                    "vincenty (Vincenty 1975, falling back to Karney where it does not "
                    "converge or is ill-conditioned), karney (GeographicLib), haversine "
                    "(sphere of radius 6371008.8 m)")
        ->check(CLI::IsMember({"vincenty", "haversine", "karney"}))
        ->capture_default_str();
  }
  return [opt, inverse] {
    return run(inverse->parsed() ? Problem::kInverse : Problem::kDirect, *opt);
  };
}

}  // namespace

SKYLANE_COMMAND("geo", 60, setup);
