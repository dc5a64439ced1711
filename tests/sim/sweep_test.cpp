#include "skylane/sim/sweep.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "test_data.hpp"

namespace {

using skylane::sim::cross_product;
using skylane::sim::parse_sweep_axis;
using skylane::sim::RunReport;
using skylane::sim::SweepAxis;
using skylane::sim::SweepRun;

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::size_t fields(const std::string& csv_line) {
  std::size_t n = 1;
  bool quoted = false;
  for (char c : csv_line) {
    if (c == '"') quoted = !quoted;
    n += c == ',' && !quoted;
  }
  return n;
}

TEST(SweepAxis, SplitsAtTopLevelCommasOnly) {
  auto a = parse_sweep_axis("echelon_policy=single,heading,length");
  ASSERT_TRUE(a.ok()) << a.error();
  EXPECT_EQ(a->key, "echelon_policy");
  EXPECT_EQ(a->values, (std::vector<std::string>{"single", "heading", "length"}));
  auto lists = parse_sweep_axis("echelons=[[60, 90]],[[60, 75], [75, 90]]");
  ASSERT_TRUE(lists.ok()) << lists.error();
  EXPECT_EQ(lists->values, (std::vector<std::string>{"[[60, 90]]", "[[60, 75], [75, 90]]"}));
  auto quoted = parse_sweep_axis("name='a,b',c");
  ASSERT_TRUE(quoted.ok());
  EXPECT_EQ(quoted->values, (std::vector<std::string>{"'a,b'", "c"}));
  EXPECT_EQ(parse_sweep_axis("fleet.count=50")->values, std::vector<std::string>{"50"});
  EXPECT_FALSE(parse_sweep_axis("fleet.count").ok());
  EXPECT_FALSE(parse_sweep_axis("=1,2").ok());
  EXPECT_FALSE(parse_sweep_axis("fleet.count=1,,2").ok());
  EXPECT_HAS(parse_sweep_axis("echelons=[[60, 90]").error(), "unbalanced");
}

TEST(SweepCrossProduct, FirstAxisSlowestAllCombinations) {
  const std::vector<SweepAxis> axes = {{"a", {"1", "2"}}, {"b", {"x", "y", "z"}}};
  const auto combos = cross_product(axes);
  ASSERT_EQ(combos.size(), 6u);
  const std::vector<std::pair<std::string, std::string>> expect_first = {{"a", "1"}, {"b", "x"}};
  EXPECT_EQ(combos[0], expect_first);
  EXPECT_EQ(combos[2][1].second, "z");
  EXPECT_EQ(combos[3][0].second, "2");
  EXPECT_EQ(combos[3][1].second, "x");
  EXPECT_EQ(cross_product({}).size(), 1u);
  EXPECT_TRUE(cross_product({})[0].empty());
}

RunReport report_with(std::uint64_t conflicts, double flight_time_s) {
  RunReport r;
  r.flights = r.planned = r.landed = 10;
  r.conflicts = conflicts;
  r.mean_flight_time_s = flight_time_s;
  r.checksum = 0x10;
  return r;
}

TEST(SweepSummary, MeanAndSampleStandardDeviationPerSetting) {
  std::vector<SweepRun> runs;
  // Setting A: conflicts 2, 4, 9 -> mean 5, sample variance ((9 + 1 + 16) / 2) = 13.
  for (std::uint64_t c : {2, 4, 9}) runs.push_back({{{"k", "A"}}, c, report_with(c, 100), "", 1.0});
  // Setting B: one run and one failure: sd 0 over a single run.
  runs.push_back({{{"k", "B"}}, 1, report_with(7, 50), "", 2.0});
  runs.push_back({{{"k", "B"}}, 2, std::nullopt, "boom", 0.5});
  const auto rows = skylane::sim::summarise_sweep(runs);
  ASSERT_EQ(rows.size(), 2u);
  const auto& names = skylane::sim::summary_metric_names();
  const auto at = [&](const std::string& n) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  EXPECT_EQ(rows[0].runs, 3);
  EXPECT_DOUBLE_EQ(rows[0].mean[at("conflicts")], 5.0);
  EXPECT_DOUBLE_EQ(rows[0].sd[at("conflicts")], std::sqrt(13.0));
  EXPECT_DOUBLE_EQ(rows[0].mean[at("mean_flight_time_s")], 100.0);
  EXPECT_DOUBLE_EQ(rows[0].sd[at("mean_flight_time_s")], 0.0);
  EXPECT_DOUBLE_EQ(rows[0].mean[at("wall_s")], 1.0);
  EXPECT_EQ(rows[1].runs, 1);
  EXPECT_EQ(rows[1].failed, 1);
  EXPECT_DOUBLE_EQ(rows[1].mean[at("conflicts")], 7.0);
  EXPECT_DOUBLE_EQ(rows[1].sd[at("conflicts")], 0.0);

  const std::vector<SweepAxis> axes = {{"k", {"A", "B"}}};
  const std::string text = skylane::sim::sweep_summary_text(axes, rows);
  EXPECT_HAS(text, "5.0 ± 3.6");  // sqrt(13) = 3.606
  EXPECT_HAS(text, "1 (+1 failed)");
  const auto md = split_lines(skylane::sim::sweep_summary_markdown(axes, rows));
  ASSERT_EQ(md.size(), 4u);
  EXPECT_HAS(md[0], "| k | runs | landed | conflicts |");
  EXPECT_EQ(md[1].rfind("|---|---:|", 0), 0u);
  EXPECT_HAS(md[2], "| A | 3 | 10.0 ± 0.0 | 5.0 ± 3.6 |");
}

TEST(SweepCsv, OneRowPerRunSameWidthQuotedWhereNeeded) {
  const std::vector<SweepAxis> axes = {{"echelons", {"[[60, 90]]"}}, {"fleet.count", {"10"}}};
  std::vector<SweepRun> runs;
  runs.push_back(
      {{{"echelons", "[[60, 90]]"}, {"fleet.count", "10"}}, 4, report_with(3, 0.1), "", 0.25});
  runs.push_back(
      {{{"echelons", "[[60, 90]]"}, {"fleet.count", "10"}}, 5, std::nullopt, "bad \"x\"", 0.5});
  const auto lines = split_lines(skylane::sim::sweep_csv(axes, runs));
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0].rfind("echelons,fleet.count,seed,status,flights,planned,", 0), 0u);
  EXPECT_HAS(lines[0], ",conflicts,los,severe_los,");
  EXPECT_HAS(lines[0], ",mean_flight_time_s,mean_delay_s,max_delay_s,");
  EXPECT_HAS(lines[0], "checksum,sim_time_s,wall_s");
  EXPECT_EQ(fields(lines[1]), fields(lines[0]));
  EXPECT_EQ(fields(lines[2]), fields(lines[0]));
  EXPECT_EQ(lines[1].rfind("\"[[60, 90]]\",10,4,ok,10,10,", 0), 0u);
  EXPECT_HAS(lines[1], ",0.1,");  // shortest exact text of the mean flight time
  EXPECT_HAS(lines[1], ",0x0000000000000010,");
  EXPECT_HAS(lines[2], "\"error: bad \"\"x\"\"\"");
  EXPECT_EQ(lines[1].substr(lines[1].rfind(',') + 1), "0.25");
}

TEST(SweepRun, BadSettingsFailBeforeAnythingRuns) {
  const auto dir = std::filesystem::temp_directory_path() / "skylane-sweep-test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "s.yaml") << "origin: {lat_deg: 52, lon_deg: 4}\narea: {size_m: 1000}\n"
                                   "fleet: {count: 4, min_trip_m: 100}\n";
  int calls = 0;
  skylane::sim::ScenarioRunner runner = [&](const skylane::sim::Scenario& s,
                                            const skylane::sim::RunOptions& o) {
    ++calls;
    EXPECT_EQ(o.threads, 1);
    RunReport r = report_with(static_cast<std::uint64_t>(s.fleet.count), 1);
    // The seed reaches the run as `run --seed` passes it; the scenario itself is as loaded.
    EXPECT_TRUE(o.seed.has_value());
    r.seed = o.seed.value_or(~0ull);
    return skylane::Result<RunReport>(r);
  };
  skylane::sim::SweepOptions opts;
  opts.scenario = dir / "s.yaml";
  opts.axes = {{"fleet.count", {"4", "-1"}}};
  auto bad = skylane::sim::run_sweep(opts, runner);
  ASSERT_FALSE(bad.ok());
  EXPECT_HAS(bad.error(), "override fleet.count=-1");
  EXPECT_EQ(calls, 0);
  opts.axes = {{"seed", {"1"}}};
  EXPECT_FALSE(skylane::sim::run_sweep(opts, runner).ok());

  // 2 settings x 3 seeds from the base, combination-major, each run seeing its seed.
  opts.axes = {{"fleet.count", {"4", "6"}}};
  opts.seeds = 3;
  opts.seed_base = 100;
  opts.jobs = 2;
  auto runs = skylane::sim::run_sweep(opts, runner);
  ASSERT_TRUE(runs.ok()) << runs.error();
  ASSERT_EQ(runs->size(), 6u);
  EXPECT_EQ(calls, 6);
  for (std::size_t i = 0; i < 6; ++i) {
    const auto& r = (*runs)[i];
    ASSERT_TRUE(r.report.has_value()) << r.error;
    EXPECT_EQ(r.seed, 100 + i % 3);
    EXPECT_EQ(r.report->seed, r.seed);
    EXPECT_EQ(r.settings[0].second, i < 3 ? "4" : "6");
    EXPECT_EQ(r.report->conflicts, i < 3 ? 4u : 6u);
  }
}

}  // namespace
