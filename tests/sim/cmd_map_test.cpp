// `skylane map`, run as its own process: the .bt file it writes carries OctoMap's header, the
// counts are printed, and bad input exits 2, an unwritable output 1.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "test_data.hpp"

namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Exit code of `skylane map ARGS`, stdout into *out.
int run_map(const std::string& args, std::string* out) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("skylane-cmd-map-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto out_file = dir / "stdout.txt";
  const std::string cmd = std::string(SKYLANE_BINARY) + " map " + args + " >" + out_file.string() +
                          " 2>" + (dir / "stderr.txt").string();
  const int status = std::system(cmd.c_str());
  *out = slurp(out_file);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(CmdMap, WritesAnOctomapBinaryFileAndPrintsItsCounts) {
  const auto bt = std::filesystem::temp_directory_path() /
                  ("skylane-cmd-map-test-" + std::to_string(::getpid())) / "city.bt";
  std::filesystem::remove(bt);
  std::string out;
  const auto scenario = skylane::test::source_dir("scenarios/geojson-city.yaml");
  ASSERT_EQ(run_map(scenario.string() + " --out " + bt.string(), &out), 0) << out;
  EXPECT_NE(out.find("occupied leaves"), std::string::npos) << out;
  EXPECT_NE(out.find("MiB, built in"), std::string::npos) << out;
  const std::string file = slurp(bt);
  // OctoMap's binary format: this first line, then "id OcTree", "res", "size", "data".
  EXPECT_EQ(file.rfind("# Octomap OcTree binary file", 0), 0u);
  EXPECT_NE(file.find("\nid OcTree\n"), std::string::npos);
  EXPECT_NE(file.find("\nres 2\n"), std::string::npos);
  EXPECT_NE(file.find("\ndata\n"), std::string::npos);
}

TEST(CmdMap, BadScenarioExits2AndUnwritableOutputExits1) {
  std::string out;
  EXPECT_EQ(run_map("/nonexistent/scenario.yaml --out /tmp/x.bt", &out), 2);
  const auto scenario = skylane::test::source_dir("scenarios/geojson-city.yaml");
  EXPECT_EQ(run_map(scenario.string() + " --out /nonexistent/dir/city.bt", &out), 1);
}

}  // namespace
