// Geodesy against independent truth: Karney's GeodTest-short (exact geodesics on WGS84), the
// published Vincenty and Haversine vectors, GeographicLib for edge cases, and closed forms on the
// sphere.
#include "skylane/planner/geodesy.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/Geodesic.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "test_data.hpp"

namespace geo = skylane::planner::geo;

namespace {

constexpr double kPi = std::numbers::pi;

struct GeodLine {
  int line;  // 1-based line number in the file
  double lat1, lon1, azi1, lat2, lon2, azi2, s12;
};

std::vector<GeodLine> load_geodtest() {
  std::vector<GeodLine> out;
  std::ifstream in(skylane::test::shared_data("geodesic/GeodTest-short.dat"));
  std::string text;
  int n = 0;
  while (std::getline(in, text)) {
    ++n;
    std::istringstream ss(text);
    GeodLine g{n, 0, 0, 0, 0, 0, 0, 0};
    ss >> g.lat1 >> g.lon1 >> g.azi1 >> g.lat2 >> g.lon2 >> g.azi2 >> g.s12;
    if (ss) out.push_back(g);
  }
  return out;
}

const std::vector<GeodLine>& geodtest() {
  static const std::vector<GeodLine> lines = load_geodtest();
  return lines;
}

// Difference of two azimuths in degrees, modulo 360, in [0, 180].
double azi_diff_deg(double a, double b) { return std::abs(std::remainder(a - b, 360.0)); }

// Block name of a GeodTest line (SOURCE.md).
int block_of(int line) { return (line - 1) / 1000; }  // 0,1 random; 2 antipodal; 3 short; ...
const char* kBlockNames[] = {"random",        "random",     "nearly antipodal", "short",
                             "one pole",      "two poles",  "meridional",       "equatorial",
                             "vertex-vertex", "near vertex"};

// Distance in metres between two points, by GeographicLib (the independent judge).
double gl_distance_m(double lat1, double lon1, double lat2, double lon2) {
  double s12;
  GeographicLib::Geodesic::WGS84().Inverse(lat1, lon1, lat2, lon2, s12);
  return s12;
}

const std::filesystem::path kGeodTest = skylane::test::shared_data("geodesic/GeodTest-short.dat");
const std::filesystem::path kVectors =
    skylane::test::shared_data("geodesic/vincenty_haversine_vectors.txt");

geo::Ellipsoid ellipsoid_named(const std::string& name) {
  static const std::map<std::string, geo::Ellipsoid> known = {
      {"WGS84", geo::kWgs84},
      {"GRS80", {6378137.0, 1 / 298.257222101}},
      {"Bessel1841", {6377397.155, 1 / 299.1528128}},
      {"International", {6378388.0, 1 / 297.0}}};
  auto it = known.find(name);
  EXPECT_NE(it, known.end()) << "unknown ellipsoid " << name;
  return it == known.end() ? geo::kWgs84 : it->second;
}

// Numeric field of a vectors row: "-" (not given) and "nan" (expect failure) become NaN.
double field(const std::string& s) { return s == "-" || s == "nan" ? NAN : std::stod(s); }

std::vector<std::vector<std::string>> vector_rows(const std::string& tag) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(kVectors);
  std::string text;
  while (std::getline(in, text)) {
    std::istringstream ss(text);
    std::vector<std::string> f;
    for (std::string w; ss >> w;) f.push_back(w);
    if (!f.empty() && f[0] == tag) rows.push_back(f);
  }
  return rows;
}

}  // namespace

// ---- GeodTest-short ---------------------------------------------------------------------------

TEST(GeodesyGeodTest, VincentyInverseWithinTolerancesOrDetectedAndAnsweredByKarney) {
  SKYLANE_REQUIRE_DATA(kGeodTest);
  const auto& lines = geodtest();
  ASSERT_EQ(lines.size(), 10000U);
  double max_ds = 0, max_daz = 0, max_fallback_ds = 0, max_gated_ds = 0;
  int failed = 0, gated = 0;
  std::array<int, 10> failed_per_block{}, gated_per_block{};
  for (const auto& g : lines) {
    auto v = geo::vincenty_inverse(g.lat1, g.lon1, g.lat2, g.lon2);
    auto w = geo::geodesic_inverse(g.lat1, g.lon1, g.lat2, g.lon2);
    ASSERT_TRUE(std::isfinite(w.s12_m) && std::isfinite(w.azi1_deg) && std::isfinite(w.azi2_deg))
        << "line " << g.line;
    if (v.converged) {
      double ds = std::abs(v.s12_m - g.s12);
      double daz = std::max(azi_diff_deg(v.azi1_deg, g.azi1), azi_diff_deg(v.azi2_deg, g.azi2));
      EXPECT_LT(ds, 1e-4) << "line " << g.line;
      EXPECT_LT(daz, 1e-7) << "line " << g.line;
      max_ds = std::max(max_ds, ds);
      max_daz = std::max(max_daz, daz);
      EXPECT_EQ(w.method, geo::GeoMethod::kVincenty);
    } else {
      if (v.ill_conditioned) {
        // Converged but gated out near the antipode: its distance is still Vincenty-good.
        ++gated;
        ++gated_per_block[block_of(g.line)];
        EXPECT_LT(std::abs(v.s12_m - g.s12), 1e-4) << "line " << g.line;
        max_gated_ds = std::max(max_gated_ds, std::abs(v.s12_m - g.s12));
      } else {
        ++failed;
        ++failed_per_block[block_of(g.line)];
        EXPECT_TRUE(std::isnan(v.s12_m)) << "line " << g.line;
      }
      EXPECT_EQ(w.method, geo::GeoMethod::kKarney) << "line " << g.line;
      double ds = std::abs(w.s12_m - g.s12);
      EXPECT_LT(ds, 1e-6) << "line " << g.line;
      max_fallback_ds = std::max(max_fallback_ds, ds);
    }
  }
  std::cout << "[vincenty inverse] accepted " << 10000 - failed - gated << "/10000, max |ds| "
            << max_ds << " m, max |dazi| " << max_daz << " deg; not converged " << failed
            << ", converged but within the antipodal gate " << gated << " (their max |ds| "
            << max_gated_ds << " m); fallback (karney) max |ds| " << max_fallback_ds << " m\n";
  for (int b = 0; b < 10; ++b) {
    if (failed_per_block[b] + gated_per_block[b] != 0) {
      std::cout << "  block " << b + 1 << " (" << kBlockNames[b] << "): not converged "
                << failed_per_block[b] << ", gated " << gated_per_block[b] << "\n";
    }
  }
}

TEST(GeodesyGeodTest, VincentyDirectWithinTolerancesOrAnsweredByKarney) {
  SKYLANE_REQUIRE_DATA(kGeodTest);
  double max_dpos = 0, max_daz = 0, max_fallback = 0;
  int failed = 0;
  for (const auto& g : geodtest()) {
    auto v = geo::vincenty_direct(g.lat1, g.lon1, g.azi1, g.s12);
    auto w = geo::geodesic_direct(g.lat1, g.lon1, g.azi1, g.s12);
    ASSERT_TRUE(std::isfinite(w.lat2_deg) && std::isfinite(w.lon2_deg) && std::isfinite(w.azi2_deg))
        << "line " << g.line;
    if (v.converged) {
      double dpos = gl_distance_m(v.lat2_deg, v.lon2_deg, g.lat2, g.lon2);
      double daz = azi_diff_deg(v.azi2_deg, g.azi2);
      EXPECT_LT(dpos, 1e-4) << "line " << g.line;
      EXPECT_LT(daz, 1e-7) << "line " << g.line;
      max_dpos = std::max(max_dpos, dpos);
      max_daz = std::max(max_daz, daz);
    } else {
      ++failed;
      EXPECT_TRUE(v.ill_conditioned) << "line " << g.line;  // sigma always converges
      EXPECT_LT(gl_distance_m(v.lat2_deg, v.lon2_deg, g.lat2, g.lon2), 1e-4) << "line " << g.line;
      EXPECT_EQ(w.method, geo::GeoMethod::kKarney);
      double dpos = gl_distance_m(w.lat2_deg, w.lon2_deg, g.lat2, g.lon2);
      EXPECT_LT(dpos, 1e-6) << "line " << g.line;
      max_fallback = std::max(max_fallback, dpos);
    }
  }
  std::cout << "[vincenty direct] accepted " << 10000 - failed << "/10000, max end-point error "
            << max_dpos << " m, max |dazi2| " << max_daz << " deg; gated near a pole " << failed
            << ", answered by karney within " << max_fallback << " m\n";
}

TEST(GeodesyGeodTest, KarneyInverseAndDirectMatchTheSet) {
  SKYLANE_REQUIRE_DATA(kGeodTest);
  for (const auto& g : geodtest()) {
    auto k = geo::karney_inverse(g.lat1, g.lon1, g.lat2, g.lon2);
    EXPECT_LT(std::abs(k.s12_m - g.s12), 1e-6) << "line " << g.line;
    auto d = geo::karney_direct(g.lat1, g.lon1, g.azi1, g.s12);
    EXPECT_LT(azi_diff_deg(d.azi2_deg, g.azi2), 1e-7) << "line " << g.line;
  }
}

TEST(GeodesyGeodTest, LowerBoundNeverExceedsTheGeodesic) {
  SKYLANE_REQUIRE_DATA(kGeodTest);
  double min_ratio = 1, sum_ratio = 0, max_ratio = 0;
  int n = 0, worst_line = 0;
  for (const auto& g : geodtest()) {
    double lb = geo::geodesic_lower_bound_m(g.lat1, g.lon1, g.lat2, g.lon2);
    ASSERT_LE(lb, g.s12) << "line " << g.line;
    ASSERT_GE(lb, 0);
    if (g.s12 > 0) {
      double r = lb / g.s12;
      if (r < min_ratio) {
        min_ratio = r;
        worst_line = g.line;
      }
      max_ratio = std::max(max_ratio, r);
      sum_ratio += r;
      ++n;
    }
  }
  // The derivation says the ratio is at least b/a.
  EXPECT_GE(min_ratio, (1 - geo::kWgs84.f) * (1 - 1e-12));
  std::cout << "[lower bound] holds on all " << geodtest().size() << " lines; bound/s12 min "
            << min_ratio << " (line " << worst_line << "), mean " << sum_ratio / n << ", max "
            << max_ratio << "\n";
}

// ---- Published vectors -----------------------------------------------------------------------

TEST(GeodesyVectors, VincentyInverseRows) {
  SKYLANE_REQUIRE_DATA(kVectors);
  auto rows = vector_rows("V");
  ASSERT_GE(rows.size(), 15U);
  for (const auto& f : rows) {
    ASSERT_EQ(f.size(), 12U) << f[1];
    const std::string& id = f[1];
    geo::Ellipsoid e = ellipsoid_named(f[2]);
    double lat1 = field(f[3]), lon1 = field(f[4]), lat2 = field(f[5]), lon2 = field(f[6]);
    double s_exp = field(f[7]), az1_exp = field(f[8]), az2_exp = field(f[9]);
    double tol_s = field(f[10]), tol_az_deg = field(f[11]) / 3600;
    auto v = geo::vincenty_inverse(lat1, lon1, lat2, lon2, e);
    auto w = geo::geodesic_inverse(lat1, lon1, lat2, lon2, e);
    ASSERT_TRUE(std::isfinite(w.s12_m)) << id;
    if (f[7] == "nan") {
      // The source expects Vincenty to fail: it must be detected and answered by Karney.
      EXPECT_FALSE(v.converged) << id;
      EXPECT_EQ(w.method, geo::GeoMethod::kKarney) << id;
      double s_gl, az1_gl, az2_gl;
      GeographicLib::Geodesic(e.a_m, e.f).Inverse(lat1, lon1, lat2, lon2, s_gl, az1_gl, az2_gl);
      EXPECT_LT(std::abs(w.s12_m - s_gl), 1e-6) << id;
      continue;
    }
    EXPECT_NEAR(w.s12_m, s_exp, tol_s) << id << " answered by " << geo::to_string(w.method);
    // The source rounds (to 1 mm): judge the bound by GeographicLib on the same ellipsoid.
    double s_gl;
    GeographicLib::Geodesic(e.a_m, e.f).Inverse(lat1, lon1, lat2, lon2, s_gl);
    EXPECT_LE(geo::geodesic_lower_bound_m(lat1, lon1, lat2, lon2, e), s_gl) << id;
    if (!std::isnan(az1_exp)) {
      EXPECT_LE(azi_diff_deg(w.azi1_deg, az1_exp), tol_az_deg) << id;
    }
    if (!std::isnan(az2_exp)) {
      EXPECT_LE(azi_diff_deg(w.azi2_deg, az2_exp), tol_az_deg) << id;
    }
  }
}

TEST(GeodesyVectors, VincentyDirectRows) {
  SKYLANE_REQUIRE_DATA(kVectors);
  auto rows = vector_rows("D");
  ASSERT_GE(rows.size(), 2U);
  for (const auto& f : rows) {
    ASSERT_EQ(f.size(), 12U);
    geo::Ellipsoid e = ellipsoid_named(f[2]);
    auto d = geo::vincenty_direct(field(f[3]), field(f[4]), field(f[5]), field(f[6]), e);
    ASSERT_TRUE(d.converged) << f[1];
    double tol_pos = field(f[10]) / 3600, tol_az = field(f[11]) / 3600;
    EXPECT_NEAR(d.lat2_deg, field(f[7]), tol_pos) << f[1];
    EXPECT_NEAR(d.lon2_deg, field(f[8]), tol_pos) << f[1];
    EXPECT_LE(azi_diff_deg(d.azi2_deg, field(f[9])), tol_az) << f[1];
  }
}

TEST(GeodesyVectors, VincentyTabulatedDirectInputsOf1975) {
  // Vincenty (1975) lines (a)-(e) read as direct problems: from P1, alpha1 and s, reach P2.
  SKYLANE_REQUIRE_DATA(kVectors);
  for (const auto& f : vector_rows("V")) {
    if (f[1].rfind("V1975", 0) != 0) continue;
    geo::Ellipsoid e = ellipsoid_named(f[2]);
    auto d = geo::vincenty_direct(field(f[3]), field(f[4]), field(f[8]), field(f[7]), e);
    ASSERT_TRUE(d.converged) << f[1];
    // The paper rounds s to 1 mm and angles to 1e-5 arcsec: 1e-4 arcsec covers both.
    EXPECT_NEAR(d.lat2_deg, field(f[5]), 1e-4 / 3600) << f[1];
    EXPECT_NEAR(d.lon2_deg, field(f[6]), 1e-4 / 3600) << f[1];
    EXPECT_LE(azi_diff_deg(d.azi2_deg, field(f[9])), 1e-3 / 3600) << f[1];
  }
}

TEST(GeodesyVectors, HaversineRows) {
  SKYLANE_REQUIRE_DATA(kVectors);
  auto rows = vector_rows("H");
  ASSERT_GE(rows.size(), 1U);
  for (const auto& f : rows) {
    ASSERT_EQ(f.size(), 12U);
    double r_m = field(f[2]);
    auto h = geo::haversine_inverse(field(f[3]), field(f[4]), field(f[5]), field(f[6]), r_m);
    EXPECT_NEAR(h.s12_m, field(f[7]), field(f[10])) << f[1];
    EXPECT_LE(azi_diff_deg(h.azi1_deg, field(f[8])), field(f[11])) << f[1];
    EXPECT_LE(azi_diff_deg(h.azi2_deg, field(f[9])), field(f[11])) << f[1];
    EXPECT_LE(
        azi_diff_deg(geo::initial_bearing_deg(field(f[3]), field(f[4]), field(f[5]), field(f[6])),
                     field(f[8])),
        field(f[11]))
        << f[1];
    EXPECT_DOUBLE_EQ(geo::haversine_m(field(f[3]), field(f[4]), field(f[5]), field(f[6]), r_m),
                     h.s12_m);
  }
  auto dest = vector_rows("HD");
  ASSERT_GE(dest.size(), 1U);
  for (const auto& f : dest) {
    ASSERT_EQ(f.size(), 10U);
    auto d = geo::haversine_direct(field(f[3]), field(f[4]), field(f[5]), field(f[6]), field(f[2]));
    EXPECT_NEAR(d.lat2_deg, field(f[7]), field(f[9])) << f[1];
    EXPECT_NEAR(d.lon2_deg, field(f[8]), field(f[9])) << f[1];
  }
}

// ---- Sphere: closed forms ---------------------------------------------------------------------

TEST(GeodesyHaversine, ClosedFormsOnTheSphere) {
  const double r = geo::kMeanEarthRadius_m;
  EXPECT_DOUBLE_EQ(geo::haversine_m(0, 0, 0, 90), r * kPi / 2);
  EXPECT_DOUBLE_EQ(geo::haversine_m(0, 0, 90, 0), r * kPi / 2);
  EXPECT_DOUBLE_EQ(geo::haversine_m(0, 0, 0, 180), r * kPi);
  EXPECT_DOUBLE_EQ(geo::haversine_m(90, 0, -90, 0), r * kPi);
  // Off-axis antipodes: h rounds to just below 1 and asin near 1 turns one ulp of h into
  // ~sqrt(2e-16) of angle: Haversine's known weakness, ~0.1 m on the Earth.
  EXPECT_NEAR(geo::haversine_m(10, 20, -10, -160), r * kPi, 0.3);
  EXPECT_EQ(geo::haversine_m(45, 7, 45, 7), 0.0);
  EXPECT_DOUBLE_EQ(geo::haversine_m(0, 0, 0, 1, 1.0), kPi / 180);
  // Across the antimeridian: 0.2 degrees of equator, not 359.8.
  EXPECT_NEAR(geo::haversine_m(0, 179.9, 0, -179.9), r * 0.2 * kPi / 180, 1e-6);
  // Bearings: due east on the equator, due north, and from the north pole along lon2.
  EXPECT_DOUBLE_EQ(geo::initial_bearing_deg(0, 0, 0, 10), 90);
  EXPECT_DOUBLE_EQ(geo::initial_bearing_deg(0, 0, 10, 0), 0);
  EXPECT_DOUBLE_EQ(std::abs(geo::initial_bearing_deg(10, 0, 0, 0)), 180);
  EXPECT_DOUBLE_EQ(geo::initial_bearing_deg(90, 0, 0, 30), 150);  // GeographicLib convention
  EXPECT_DOUBLE_EQ(geo::initial_bearing_deg(0, 179.9, 0, -179.9), 90);
  // Direct then inverse on the sphere returns the start: round trip to rounding.
  auto d = geo::haversine_direct(30, 40, 60, 5e6);
  auto back = geo::haversine_inverse(30, 40, d.lat2_deg, d.lon2_deg);
  EXPECT_NEAR(back.s12_m, 5e6, 1e-6);
  EXPECT_NEAR(back.azi1_deg, 60, 1e-10);
  EXPECT_NEAR(azi_diff_deg(back.azi2_deg, d.azi2_deg), 0, 1e-10);
  // With f = 0 Vincenty's direct is the spherical one: an independent path to the same point.
  auto v = geo::vincenty_direct(30, 40, 60, 5e6, {geo::kMeanEarthRadius_m, 0.0});
  EXPECT_NEAR(v.lat2_deg, d.lat2_deg, 1e-12);
  EXPECT_NEAR(v.lon2_deg, d.lon2_deg, 1e-12);
  EXPECT_NEAR(azi_diff_deg(v.azi2_deg, d.azi2_deg), 0, 1e-12);
}

// ---- Edge cases against GeographicLib --------------------------------------------------------

TEST(GeodesyEdges, CoincidentPointsGiveZeroAndNoNaN) {
  for (auto [lat, lon] : {std::pair{0.0, 0.0},
                          {45.0, 45.0},
                          {90.0, 0.0},
                          {-90.0, 123.0},
                          {12.0, 180.0},
                          {-33.0, -180.0}}) {
    auto v = geo::vincenty_inverse(lat, lon, lat, lon);
    EXPECT_TRUE(v.converged);
    EXPECT_EQ(v.s12_m, 0.0);
    EXPECT_FALSE(std::isnan(v.azi1_deg) || std::isnan(v.azi2_deg));
    EXPECT_EQ(geo::haversine_m(lat, lon, lat, lon), 0.0);
    EXPECT_EQ(geo::geodesic_lower_bound_m(lat, lon, lat, lon), 0.0);
    auto d = geo::vincenty_direct(lat, lon, 30, 0);
    EXPECT_NEAR(d.lat2_deg, lat, 1e-12);
    auto s = geo::step_enu(lat, lon, 0, 0);
    EXPECT_EQ(s.lat_deg, lat);
  }
  // 180 and -180 are the same meridian.
  EXPECT_EQ(geo::vincenty_inverse(10, 180, 10, -180).s12_m, 0.0);
}

TEST(GeodesyEdges, PolesAntimeridianAndEquatorAgreeWithGeographicLib) {
  struct Case {
    double lat1, lon1, lat2, lon2;
  };
  const Case cases[] = {
      {90, 0, 45, 30},        {-90, 0, -10, -170},   {89.9999, 10, 89.9999, -170},
      {90, 0, 89, 0},         {0, 179.5, 0, -179.5}, {10, 179.999, -10, -179.999},
      {0, 0, 0, 90},          {0, -10, 0, 100},      {0, 0, 0, 179},
      {0.0, 0.0, 1e-9, 1e-9}, {0, 0, 1e-6, 0},       {50, 1, 50.000001, 1},
      {-45, -180, 45, 180},   {89, 180, -89, 0},
  };
  for (const auto& c : cases) {
    double s, a1, a2;
    GeographicLib::Geodesic::WGS84().Inverse(c.lat1, c.lon1, c.lat2, c.lon2, s, a1, a2);
    auto w = geo::geodesic_inverse(c.lat1, c.lon1, c.lat2, c.lon2);
    std::ostringstream where;
    where << c.lat1 << " " << c.lon1 << " " << c.lat2 << " " << c.lon2 << " ("
          << geo::to_string(w.method) << ")";
    EXPECT_NEAR(w.s12_m, s, 1e-4) << where.str();
    // Azimuths at a pole depend on the convention; GeographicLib's is followed.
    EXPECT_LT(azi_diff_deg(w.azi1_deg, a1), 1e-7) << where.str();
    EXPECT_LT(azi_diff_deg(w.azi2_deg, a2), 1e-7) << where.str();
    EXPECT_LE(geo::geodesic_lower_bound_m(c.lat1, c.lon1, c.lat2, c.lon2), s) << where.str();
  }
}

TEST(GeodesyEdges, ExactlyAntipodalAndPoleToPoleFallBack) {
  for (auto [lat1, lon1, lat2, lon2] : {std::array{0.0, 0.0, 0.0, 180.0},
                                        {90.0, 0.0, -90.0, 0.0},
                                        {30.0, 20.0, -30.0, -160.0},
                                        {0.0, 0.0, 0.5, 179.7}}) {
    auto v = geo::vincenty_inverse(lat1, lon1, lat2, lon2);
    EXPECT_FALSE(v.converged);
    EXPECT_LE(v.iterations, 200);
    auto w = geo::geodesic_inverse(lat1, lon1, lat2, lon2);
    EXPECT_EQ(w.method, geo::GeoMethod::kKarney);
    EXPECT_NEAR(w.s12_m, gl_distance_m(lat1, lon1, lat2, lon2), 1e-6);
  }
}

TEST(GeodesyEdges, LowerBoundOnShortMeridionalStepsAtTheEquator) {
  // Where the bound has no slack (meridians at the equator) rounding must not break it.
  // Truth for steps up to 1e-3 degrees: the meridian arc by the midpoint rule, M(lat_mid) dlat,
  // M = a (1 - e^2) / (1 - e^2 sin^2 lat)^1.5 (hand formula). M is convex near the equator, so
  // the midpoint rule UNDER-estimates the arc (by ~e^2 dlat^2 / 8 relative, < 1e-13 here),
  // which makes the check stricter. Longer steps are judged by GeographicLib.
  const double a = geo::kWgs84.a_m, f = geo::kWgs84.f, e2 = f * (2 - f);
  for (double step : {1e-9, 1e-7, 1e-5, 1e-3, 0.1, 1.0}) {
    for (double lat0 : {-1e-3, 0.0, 1e-6, -0.5}) {
      double s;
      if (step <= 1e-3) {
        double sm = std::sin((lat0 + step / 2) * kPi / 180);
        s = a * (1 - e2) / std::pow(1 - e2 * sm * sm, 1.5) * (step * kPi / 180);
      } else {
        s = gl_distance_m(lat0, 5, lat0 + step, 5);
      }
      double lb = geo::geodesic_lower_bound_m(lat0, 5, lat0 + step, 5);
      EXPECT_LE(lb, s) << step << " from " << lat0;
      EXPECT_GE(lb, s * (1 - 1e-6)) << step << " from " << lat0;  // and tight: no slack here
    }
  }
}

TEST(GeodesyEdges, LowerBoundOnSeededRandomPairs) {
  std::mt19937_64 rng(20260613);
  auto uniform = [&](double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  };
  for (int i = 0; i < 20000; ++i) {
    double lat1 = uniform(-90, 90), lon1 = uniform(-180, 180);
    // Half local (a city), half global.
    double lat2 = i % 2 ? std::clamp(lat1 + uniform(-0.05, 0.05), -90.0, 90.0) : uniform(-90, 90);
    double lon2 = i % 2 ? lon1 + uniform(-0.05, 0.05) : uniform(-180, 180);
    double s = gl_distance_m(lat1, lon1, lat2, lon2);
    double lb = geo::geodesic_lower_bound_m(lat1, lon1, lat2, lon2);
    ASSERT_LE(lb, s) << lat1 << " " << lon1 << " " << lat2 << " " << lon2;
    ASSERT_GE(lb, s * (1 - geo::kWgs84.f) * (1 - 1e-9));
  }
}

TEST(GeodesyEdges, StepEnuFollowsTheGeodesic) {
  double lat2, lon2;
  GeographicLib::Geodesic::WGS84().Direct(48.1, 11.5, 36.86989764584402, 500, lat2, lon2);
  auto p = geo::step_enu(48.1, 11.5, 300, 400);  // azimuth atan2(3, 4), 500 m
  EXPECT_LT(gl_distance_m(p.lat_deg, p.lon_deg, lat2, lon2), 1e-6);
  auto q = geo::step_enu(0, 179.9999, 100, 0);
  EXPECT_LT(q.lon_deg, -179.0);  // crossed the antimeridian, normalised
}

TEST(GeodesyEdges, MethodNames) {
  EXPECT_STREQ(geo::to_string(geo::GeoMethod::kVincenty), "vincenty");
  EXPECT_STREQ(geo::to_string(geo::GeoMethod::kKarney), "karney");
  EXPECT_STREQ(geo::to_string(geo::GeoMethod::kHaversine), "haversine");
}
