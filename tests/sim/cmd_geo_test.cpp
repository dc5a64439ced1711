// `skylane geo`: runs the real binary on a few lines (good and bad) and judges the answers with
// GeographicLib (its headers are on the system path; the library comes in with
// skylane::planner) and with closed forms on the sphere.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <GeographicLib/Geodesic.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct GeoRun {
  int exit_code = -1;
  std::vector<std::string> out;  // stdout lines
  std::string err;               // all of stderr
};

// Runs `skylane geo <args>` with `input` on stdin.
GeoRun run_geo(const std::string& args, const std::string& input) {
  auto dir = std::filesystem::temp_directory_path();
  std::string tag = std::to_string(::getpid()) + "_" +
                    ::testing::UnitTest::GetInstance()->current_test_info()->name();
  auto in_path = dir / ("skylane_geo_in_" + tag);
  auto err_path = dir / ("skylane_geo_err_" + tag);
  std::ofstream(in_path) << input;
  std::string cmd = std::string("'") + SKYLANE_BINARY + "' geo " + args + " < '" +
                    in_path.string() + "' 2> '" + err_path.string() + "'";
  GeoRun r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  std::string all;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) all.append(buf, n);
  int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::istringstream lines(all);
  for (std::string l; std::getline(lines, l);) r.out.push_back(l);
  std::ifstream e(err_path);
  r.err.assign(std::istreambuf_iterator<char>(e), {});
  std::filesystem::remove(in_path);
  std::filesystem::remove(err_path);
  return r;
}

std::vector<std::string> words(const std::string& line) {
  std::istringstream ss(line);
  std::vector<std::string> w;
  for (std::string x; ss >> x;) w.push_back(x);
  return w;
}

double azi_diff_deg(double a, double b) { return std::abs(std::remainder(a - b, 360.0)); }

const GeographicLib::Geodesic& wgs84() { return GeographicLib::Geodesic::WGS84(); }

}  // namespace

TEST(CmdGeo, InverseAnswersEveryLineAndReportsBadOnes) {
  struct Good {
    double lat1, lon1, lat2, lon2;
    const char* method;
  };
  const Good good[] = {
      {40.6, -73.8, 49.01666667, 2.55, "vincenty"},  // JFK to CDG (GeodSolve's example)
      {0, 0, 0.5, 179.7, "karney"},                  // Vincenty fails here (Veness's vector)
      {-37.951033416667, 144.424867888889, -37.652821138889, 143.926495527778, "vincenty"},
      {10, 179.9, 10, -179.9, "vincenty"},  // across the antimeridian
  };
  std::string input;
  for (const auto& g : good)
    input += std::to_string(g.lat1) + " " + std::to_string(g.lon1) + " " + std::to_string(g.lat2) +
             " " + std::to_string(g.lon2) + "\n";
  // Lines 5..9: wrong count, not a number, latitude out of range, NaN, then a good one again.
  input += "1 2 3\n12 abc 3 4\n91 0 0 0\n0 0 nan 1\n  +1.5\t2 -3 4  \n";
  GeoRun r = run_geo("inverse", input);
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(r.out.size(), 9U) << r.err;
  for (size_t i = 0; i < 4; ++i) {
    auto w = words(r.out[i]);
    ASSERT_EQ(w.size(), 4U) << r.out[i];
    double s12, azi1, azi2;
    // The binary reads the same decimal strings that std::to_string produced.
    wgs84().Inverse(std::stod(std::to_string(good[i].lat1)),
                    std::stod(std::to_string(good[i].lon1)),
                    std::stod(std::to_string(good[i].lat2)),
                    std::stod(std::to_string(good[i].lon2)), s12, azi1, azi2);
    EXPECT_NEAR(std::stod(w[0]), s12, 1e-4) << r.out[i];  // Vincenty: 0.1 mm
    EXPECT_LT(azi_diff_deg(std::stod(w[1]), azi1), 1e-7) << r.out[i];
    EXPECT_LT(azi_diff_deg(std::stod(w[2]), azi2), 1e-7) << r.out[i];
    EXPECT_EQ(w[3], good[i].method) << r.out[i];
    // Metres to 1e-6, degrees to 1e-9.
    EXPECT_EQ(w[0].size() - w[0].find('.'), 7U) << w[0];
    EXPECT_EQ(w[1].size() - w[1].find('.'), 10U) << w[1];
  }
  for (size_t i = 4; i < 8; ++i) EXPECT_EQ(r.out[i], "nan nan nan");
  EXPECT_NE(r.err.find("error: line 5: expected 4 fields"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("error: line 6: lon1: 'abc' is not a number"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("error: line 7: lat1 = 91 is outside [-90, 90]"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("error: line 8: lat2: 'nan' is not a finite number"), std::string::npos)
      << r.err;
  double s12, azi1, azi2;
  wgs84().Inverse(1.5, 2, -3, 4, s12, azi1, azi2);
  auto last = words(r.out[8]);
  ASSERT_EQ(last.size(), 4U);
  EXPECT_NEAR(std::stod(last[0]), s12, 1e-4);
}

TEST(CmdGeo, KarneyMethodMatchesGeographicLibToThePrintedDigits) {
  GeoRun r = run_geo("inverse --method karney", "40.6 -73.8 49.01666667 2.55\n5 0 -5.1 179.4\n");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(r.out.size(), 2U);
  const double in[2][4] = {{40.6, -73.8, 49.01666667, 2.55}, {5, 0, -5.1, 179.4}};
  for (int i = 0; i < 2; ++i) {
    double s12, azi1, azi2;
    wgs84().Inverse(in[i][0], in[i][1], in[i][2], in[i][3], s12, azi1, azi2);
    auto w = words(r.out[i]);
    ASSERT_EQ(w.size(), 4U);
    EXPECT_NEAR(std::stod(w[0]), s12, 5.1e-7);
    EXPECT_NEAR(std::stod(w[1]), azi1, 5.1e-10);
    EXPECT_NEAR(std::stod(w[2]), azi2, 5.1e-10);
    EXPECT_EQ(w[3], "karney");
  }
}

TEST(CmdGeo, DirectVincentyAndKarneyAgreeWithGeographicLib) {
  const std::string input =
      "40.6 -73.8 51.4 5850000\n-37.95 144.42 306.87 54972.271\n"
      "0 179.99 90 5000\n12 13\n";
  for (const char* method : {"vincenty", "karney"}) {
    GeoRun r = run_geo(std::string("direct --method ") + method, input);
    EXPECT_EQ(r.exit_code, 1) << method;
    ASSERT_EQ(r.out.size(), 4U) << method << r.err;
    const double in[3][4] = {
        {40.6, -73.8, 51.4, 5850000}, {-37.95, 144.42, 306.87, 54972.271}, {0, 179.99, 90, 5000}};
    for (int i = 0; i < 3; ++i) {
      double lat2, lon2, azi2;
      wgs84().Direct(in[i][0], in[i][1], in[i][2], in[i][3], lat2, lon2, azi2);
      auto w = words(r.out[i]);
      ASSERT_EQ(w.size(), 3U) << r.out[i];
      double miss_m;
      wgs84().Inverse(std::stod(w[0]), std::stod(w[1]), lat2, lon2, miss_m);
      EXPECT_LT(miss_m, 1e-4) << method << " " << r.out[i];  // printed to 1e-9 deg = 0.1 mm
      EXPECT_LT(azi_diff_deg(std::stod(w[2]), azi2), 1e-7) << method << " " << r.out[i];
    }
    EXPECT_EQ(r.out[3], "nan nan nan");
    EXPECT_NE(r.err.find("error: line 4: expected 4 fields (lat1 lon1 azi1 s12), got 2"),
              std::string::npos)
        << r.err;
  }
}

TEST(CmdGeo, HaversineMethodOnTheMeanSphere) {
  const double r_m = 6371008.8;
  GeoRun inv = run_geo("inverse --method haversine", "0 0 0 90\n0 0 90 0\n");
  EXPECT_EQ(inv.exit_code, 0);
  ASSERT_EQ(inv.out.size(), 2U);
  auto w = words(inv.out[0]);
  ASSERT_EQ(w.size(), 4U);
  EXPECT_NEAR(std::stod(w[0]), r_m * std::numbers::pi / 2, 1e-6);
  EXPECT_NEAR(std::stod(w[1]), 90, 1e-9);
  EXPECT_EQ(w[3], "haversine");
  EXPECT_NEAR(std::stod(words(inv.out[1])[0]), r_m * std::numbers::pi / 2, 1e-6);

  GeoRun dir = run_geo("direct --method haversine",
                       "0 0 90 " + std::to_string(r_m * 1.5707963267948966) + "\n");
  EXPECT_EQ(dir.exit_code, 0);
  ASSERT_EQ(dir.out.size(), 1U);
  auto d = words(dir.out[0]);
  ASSERT_EQ(d.size(), 3U);
  EXPECT_NEAR(std::stod(d[0]), 0, 1e-9);
  EXPECT_NEAR(std::stod(d[1]), 90, 1e-9);
  EXPECT_NEAR(std::stod(d[2]), 90, 1e-9);
}

TEST(CmdGeo, BadMethodIsBadInput) {
  GeoRun r = run_geo("inverse --method flat", "0 0 1 1\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("flat"), std::string::npos) << r.err;
}
