// `skylane check`, run as its own process: exit codes, the summary on stdout, errors on stderr.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "test_data.hpp"

namespace {

struct Run {
  int code;
  std::string out, err;
};

Run run_check(const std::string& args) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("skylane-cmd-check-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto out = dir / "out.txt", err = dir / "err.txt";
  const std::string cmd =
      std::string(SKYLANE_BINARY) + " check " + args + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
}

TEST(CmdCheck, DefaultScenarioIsValidAndSummarised) {
  const auto r = run_check(skylane::test::source_dir("scenarios/default.yaml").string());
  EXPECT_EQ(r.code, 0) << r.err;
  for (const char* line : {"scenario   default", "buildings  ",
                           "zones      3 (2 polygons, 1 circles, 1 with a time window)",
                           "echelons   5: [60, 72] [72, 84] [84, 96] [96, 108] [108, 120] m",
                           "fleet      200 flights"}) {
    EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
  }
}

TEST(CmdCheck, InvalidScenarioExits2WithLocatedErrors) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("skylane-cmd-check-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto f = dir / "bad.yaml";
  std::ofstream(f) << "origin: {lat_deg: 123, lon_deg: 4}\narea: {size_m: 2000}\nsim: {dt_s: -1}\n";
  const auto r = run_check(f.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_NE(r.err.find(f.string() + ":1:19: origin.lat_deg: must be [-90, 90], got 123"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find(f.string() + ":3:13: sim.dt_s: must be (0, 10], got -1"), std::string::npos)
      << r.err;
}

TEST(CmdCheck, SetOverridesAndBadSet) {
  const auto file = skylane::test::source_dir("scenarios/default.yaml").string();
  const auto r = run_check(file + " --set fleet.count=7 --set echelons='[[60, 120]]'");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("fleet      7 flights"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("echelons   1: [60, 120] m"), std::string::npos) << r.out;
  EXPECT_EQ(run_check(file + " --set nonsense").code, 2);
  const auto r2 = run_check(file + " --set uav.acceptance_radius_m=3");
  EXPECT_EQ(r2.code, 2);
  EXPECT_NE(r2.err.find("override uav.acceptance_radius_m=3"), std::string::npos) << r2.err;
  EXPECT_EQ(run_check("/nonexistent/scenario.yaml").code, 2);
}

}  // namespace
