// `skylane run` as a user runs it: the real binary on a small scenario file. Summary, report,
// determinism over --threads, SIGINT mid-run (exit 130, report marked interrupted), bad scenario
// (exit 2, file:line on stderr), trajectories CSV.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "child_process.hpp"
#include "skylane/sim/report.hpp"

namespace {

namespace fs = std::filesystem;
using skylane::test::ChildProcess;

const char* kScenario = R"(name: cli-small
seed: 5
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [600, 600], max_alt_m: 120}
city:
  procedural: {seed: 2, block_m: 80, street_m: 20, lots_per_side: 2, setback_m: 2,
               height_min_m: 10, height_max_m: 80, height_median_m: 25, height_sigma: 0.5,
               fill: 0.7}
zones:
  - {id: pad, center_m: [100, 100], radius_m: 40, floor_m: 0, ceiling_m: 120}
echelons: [[60, 72], [72, 84]]
fleet: {count: 20, seed: 3, departure_window_s: [0, 30], min_trip_m: 200}
sim: {dt_s: 0.1, duration_s: 120}
outputs: {report: default-report.json}
dds: {enabled: false}
)";

class CmdRun : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("skylane-cmd-run-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    std::ofstream(dir_ / "s.yaml") << kScenario;
    // Departures spread over a day: the run cannot end by itself within the test.
    std::string endless = kScenario;
    endless.replace(endless.find("departure_window_s: [0, 30]"), 27,
                    "departure_window_s: [0, 86400]");
    std::ofstream(dir_ / "endless.yaml") << endless;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const char* name) const { return (dir_ / name).string(); }

  skylane::sim::RunReport read_report(const std::string& file) {
    std::ifstream in(file);
    std::stringstream ss;
    ss << in.rdbuf();
    auto r = skylane::sim::parse_report(ss.str());
    EXPECT_TRUE(r.ok()) << file << ": " << (r.ok() ? "" : r.error());
    return r.ok() ? *r : skylane::sim::RunReport{};
  }

  fs::path dir_;
};

// Runs the binary through the shell with stderr folded into stdout; returns the exit code.
int run_shell(const std::string& args, std::string& out) {
  const std::string cmd = std::string(SKYLANE_BINARY) + " " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

std::string without_wall(skylane::sim::RunReport r) {
  r.wall_s = 0;
  r.real_time_factor = 0;
  return skylane::sim::to_json(r);
}

TEST_F(CmdRun, RunsPrintsTheSummaryAndWritesIdenticalReportsForAnyThreadCount) {
  ChildProcess a({"run", path("s.yaml"), "--no-dds", "--threads", "1", "--report", path("a.json"),
                  "--trajectories", path("t.csv"), "--every", "50"});
  ASSERT_EQ(a.wait(120), 0);
  EXPECT_NE(a.output().find("planned"), std::string::npos);
  EXPECT_NE(a.output().find("checksum"), std::string::npos);
  EXPECT_NE(a.output().find(path("a.json")), std::string::npos);
  ChildProcess b({"run", path("s.yaml"), "--no-dds", "--threads", "2", "--report", path("b.json")});
  ASSERT_EQ(b.wait(120), 0);
  const auto ra = read_report(path("a.json"));
  const auto rb = read_report(path("b.json"));
  EXPECT_EQ(without_wall(ra), without_wall(rb));
  EXPECT_EQ(ra.scenario, "cli-small");
  EXPECT_EQ(ra.zone_intrusions, 0u);
  EXPECT_EQ(ra.building_collisions, 0u);
  std::uint64_t unplanned = 0;
  for (const auto& [k, v] : ra.unplanned) unplanned += v;
  EXPECT_EQ(ra.planned + unplanned, 20u);
  EXPECT_EQ(ra.landed + ra.aborted + ra.crashed + ra.still_waiting, ra.planned);
  // Trajectories: a header and rows every 50 ticks with 10 fields.
  std::ifstream csv(path("t.csv"));
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header, "id,tick,t_s,e_m,n_m,u_m,lat_deg,lon_deg,alt_m,phase");
  ASSERT_TRUE(std::getline(csv, line));
  EXPECT_EQ(std::count(line.begin(), line.end(), ','), 9);
  const auto c1 = line.find(','), c2 = line.find(',', c1 + 1);
  EXPECT_EQ(std::stol(line.substr(c1 + 1, c2 - c1 - 1)) % 50, 0);
}

TEST_F(CmdRun, OverridesAndTheDefaultReportPathRelativeToTheWorkingDirectory) {
  std::string out;
  const int rc =
      run_shell("run " + path("s.yaml") + " --no-dds --uavs 5 --duration 20 --seed 8", out);
  // The default report lands in the CWD (the test's working directory): move it away.
  ASSERT_EQ(rc, 0) << out;
  ASSERT_TRUE(fs::exists("default-report.json"));
  const auto r = read_report("default-report.json");
  fs::remove("default-report.json");
  std::uint64_t unplanned = 0;
  for (const auto& [k, v] : r.unplanned) unplanned += v;
  EXPECT_EQ(r.planned + unplanned, 5u);
  EXPECT_EQ(r.seed, 8u);
  EXPECT_EQ(r.ticks, 200);
}

TEST_F(CmdRun, SigintStopsAtATickBoundaryAndWritesAnInterruptedReport) {
  ChildProcess c({"run", path("endless.yaml"), "--no-dds", "--uavs", "2000", "--duration", "86400",
                  "--report", path("i.json")});
  ASSERT_TRUE(c.started());
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  c.terminate(SIGINT);
  ASSERT_EQ(c.wait(60), 130);
  const auto r = read_report(path("i.json"));
  EXPECT_TRUE(r.interrupted);
  EXPECT_LT(r.sim_time_s, 86400.0);
  EXPECT_NE(c.output().find("INTERRUPTED"), std::string::npos);
}

TEST_F(CmdRun, SigtermExits143) {
  ChildProcess c({"run", path("endless.yaml"), "--no-dds", "--uavs", "2000", "--duration", "86400",
                  "--report", path("t.json")});
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  c.terminate(SIGTERM);
  ASSERT_EQ(c.wait(60), 143);
  EXPECT_TRUE(read_report(path("t.json")).interrupted);
}

// A signal during route planning (a 3 km city at 2 m: 1,500 x 1,500 cells an echelon, 3,000
// long trips, a walled square of zones in the middle so a third of the trips are unreachable)
// ends the search in progress, not just the planning loop: the run exits at once with the
// flights not yet planned reported as interrupted. Before, a search could not be stopped (the
// 9ed680f build took 2.7 s here, 361 s on the 5 km benchmark fleet, nearly all of it searching).
// The signal is sent once the run logs that planning began, and the time to stop is the CPU the
// child used after the signal: on a loaded machine wall time stretches, the work done does not.
TEST_F(CmdRun, SignalDuringRoutePlanningStopsWithinSeconds) {
  std::ofstream(dir_ / "big.yaml") << R"(name: cli-big-planning
seed: 11
origin: {lat_deg: 52.0116, lon_deg: 4.3571, ground_height_m: 45}
area: {size_m: [3000, 3000], max_alt_m: 120}
city:
  procedural: {block_m: 80, street_m: 20, height_min_m: 10, height_max_m: 100, height_median_m: 25}
resolution_m: 2
zones:
  - {id: wall-s, polygon_m: [[-740, -740], [740, -740], [740, -700], [-740, -700]], floor_m: 0, ceiling_m: 120}
  - {id: wall-n, polygon_m: [[-740, 700], [740, 700], [740, 740], [-740, 740]], floor_m: 0, ceiling_m: 120}
  - {id: wall-w, polygon_m: [[-740, -740], [-700, -740], [-700, 740], [-740, 740]], floor_m: 0, ceiling_m: 120}
  - {id: wall-e, polygon_m: [[700, -740], [740, -740], [740, 740], [700, 740]], floor_m: 0, ceiling_m: 120}
echelons: [[40, 50], [50, 60], [60, 70], [70, 80]]
fleet: {count: 3000, departure_window_s: [0, 1800], min_trip_m: 1500}
sim: {dt_s: 0.1, duration_s: 2700}
dds: {enabled: false}
)";
  for (int sig : {SIGTERM, SIGINT}) {
    const std::string report = path(sig == SIGTERM ? "big-term.json" : "big-int.json");
    ChildProcess c({"run", path("big.yaml"), "--no-dds", "--threads", "1", "--report", report},
                   /*merge_stderr=*/true);
    ASSERT_TRUE(c.started());
    // The airspace and the fleet take seconds (more on a loaded machine); planning 3,000 routes
    // takes minutes. Half a second into planning, a search is in progress.
    ASSERT_TRUE(c.wait_for_output("planning 3000 routes on 1 threads", 120)) << c.output();
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    const double cpu0_s = c.cpu_s();
    c.terminate(sig);
    const int rc = c.wait(60);
    ASSERT_EQ(rc, 128 + sig) << c.output();
    EXPECT_LT(c.cpu_s() - cpu0_s, 1.0)
        << "a signal during planning must stop the search in progress";
    const auto r = read_report(report);
    EXPECT_TRUE(r.interrupted);
    ASSERT_EQ(r.unplanned.count("interrupted"), 1u) << "the signal came during planning";
    EXPECT_GT(r.unplanned.at("interrupted"), 0u);
    EXPECT_EQ(r.ticks, 0);
  }
}

// `sweep --seeds 1 --seed-base N` is the run of `run --seed N`: the same checksum and figures.
// The scenario sets its fleet seed and leaves the city's to be derived: before, sweep rewrote
// the file's `seed`, which kept the fleet (explicit) and regenerated the city, while `run --seed`
// redraws the fleet over the same city, so neither the traffic nor the city matched.
TEST_F(CmdRun, SweepSeedNGivesTheFiguresOfRunSeedN) {
  std::string yaml = kScenario;
  yaml.replace(yaml.find("procedural: {seed: 2, "), 22, "procedural: {");
  std::ofstream(dir_ / "seeded.yaml") << yaml;
  std::string out;
  ASSERT_EQ(
      run_shell("run " + path("seeded.yaml") + " --no-dds --seed 9 --report " + path("run9.json"),
                out),
      0)
      << out;
  const auto run9 = read_report(path("run9.json"));
  out.clear();
  ASSERT_EQ(run_shell("sweep " + path("seeded.yaml") + " --seeds 1 --seed-base 9 --jobs 1 --out " +
                          path("sweep9.csv"),
                      out),
            0)
      << out;
  std::ifstream csv(path("sweep9.csv"));
  std::string header, row;
  ASSERT_TRUE(std::getline(csv, header));
  ASSERT_TRUE(std::getline(csv, row));
  std::map<std::string, std::string> col;
  std::istringstream hs(header), rs(row);
  for (std::string h, v; std::getline(hs, h, ',') && std::getline(rs, v, ',');) col[h] = v;
  EXPECT_EQ(col.at("seed"), "9");
  EXPECT_EQ(col.at("status"), "ok");
  EXPECT_EQ(run9.seed, 9u);
  EXPECT_EQ(col.at("checksum"), skylane::sim::checksum_hex(run9.checksum));
  EXPECT_EQ(std::stoull(col.at("planned")), run9.planned);
  EXPECT_EQ(std::stoull(col.at("landed")), run9.landed);
  EXPECT_EQ(std::stoull(col.at("conflicts")), run9.conflicts);
  EXPECT_EQ(std::stoull(col.at("los")), run9.los);
  EXPECT_EQ(std::stod(col.at("flown_length_m")), run9.flown_length_m);
  // And the seed matters: seed 10 is another traffic sample.
  out.clear();
  ASSERT_EQ(
      run_shell("run " + path("seeded.yaml") + " --no-dds --seed 10 --report " + path("run10.json"),
                out),
      0)
      << out;
  EXPECT_NE(read_report(path("run10.json")).checksum, run9.checksum);
}

TEST_F(CmdRun, BadScenarioExits2WithFileAndLine) {
  std::ofstream(dir_ / "bad.yaml") << "name: bad\narea: {size_m: [600, 600]}\nsim: {dt_s: -1}\n";
  std::string out;
  EXPECT_EQ(run_shell("run " + path("bad.yaml") + " --no-dds", out), 2);
  EXPECT_NE(out.find(path("bad.yaml") + ":3:"), std::string::npos) << out;
  EXPECT_NE(out.find("dt_s"), std::string::npos) << out;
  out.clear();
  EXPECT_EQ(run_shell("run " + path("missing.yaml") + " --no-dds", out), 2);
}

}  // namespace
