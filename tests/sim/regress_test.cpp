#include "skylane/sim/regress.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "test_data.hpp"

namespace {

using skylane::sim::check_invariants;
using skylane::sim::compare_figures;
using skylane::sim::Figures;
using skylane::sim::figures_of;
using skylane::sim::Golden;
using skylane::sim::parse_golden;
using skylane::sim::RunReport;

// A consistent report of 10 intents: 9 planned (1 unreachable), 5 landed, 1 aborted, 2 crashed
// into each other (one collision event), 1 still airborne.
RunReport sample_report() {
  RunReport r;
  r.scenario = "t";
  r.checksum = 0xabcdef0123456789ull;
  r.flights = 9;
  r.planned = 9;
  r.unplanned = {{"unreachable", 1}};
  r.landed = 5;
  r.aborted = 1;
  r.crashed = 2;
  r.still_waiting = 0;
  r.collisions = 1;
  r.uav_collisions = 1;
  r.conflicts = 12;
  r.los = 4;
  r.severe_los = 1;
  r.mean_flight_time_s = 101.25;
  skylane::sim::ReportEvent e;
  e.type = "collision-uav";
  r.events.push_back(e);
  e.type = "conflict";
  r.events.push_back(e);
  return r;
}

const skylane::sim::FigureRow& row(const std::vector<skylane::sim::FigureRow>& rows,
                                   const std::string& figure) {
  for (const auto& r : rows)
    if (r.figure == figure) return r;
  throw std::runtime_error("no row " + figure);
}

std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("skylane-regress-test-" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d / "golden");
  return d;
}

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(RegressFigures, TakenFromTheReport) {
  const Figures f = figures_of(sample_report());
  EXPECT_EQ(f.values.at("planned"), 9);
  EXPECT_EQ(f.values.at("landed"), 5);
  EXPECT_EQ(f.values.at("aborted"), 1);
  EXPECT_EQ(f.values.at("crashed"), 2);
  EXPECT_EQ(f.values.at("conflicts"), 12);
  EXPECT_EQ(f.values.at("los"), 4);
  EXPECT_EQ(f.values.at("severe_los"), 1);
  EXPECT_EQ(f.values.at("collisions"), 1);
  EXPECT_EQ(f.values.at("zone_intrusions"), 0);
  EXPECT_EQ(f.values.at("mean_flight_time_s"), 101.25);
  EXPECT_EQ(f.checksum, "0xabcdef0123456789");
  EXPECT_EQ(f.values.size(), skylane::sim::figure_names().size());
}

TEST(RegressCompare, IdenticalFiguresAllMatch) {
  const Figures f = figures_of(sample_report());
  const auto rows = compare_figures("t", f, f, {});
  ASSERT_EQ(rows.size(), skylane::sim::figure_names().size() + 1);  // + checksum
  for (const auto& r : rows) {
    EXPECT_TRUE(r.ok) << r.figure;
    EXPECT_EQ(r.difference, "0") << r.figure;
  }
  EXPECT_EQ(row(rows, "mean_flight_time_s").now, "101.25");
  EXPECT_EQ(row(rows, "checksum").now, "0xabcdef0123456789");
}

TEST(RegressCompare, CountsAreExactAndDifferencesSigned) {
  const Figures golden = figures_of(sample_report());
  RunReport now = sample_report();
  now.conflicts = 15;  // +3
  now.landed = 4;      // -1
  now.checksum = 1;
  const auto rows = compare_figures("t", golden, figures_of(now), {});
  EXPECT_FALSE(row(rows, "conflicts").ok);
  EXPECT_EQ(row(rows, "conflicts").golden, "12");
  EXPECT_EQ(row(rows, "conflicts").now, "15");
  EXPECT_EQ(row(rows, "conflicts").difference, "+3");
  EXPECT_EQ(row(rows, "landed").difference, "-1");
  EXPECT_FALSE(row(rows, "checksum").ok);
  EXPECT_EQ(row(rows, "checksum").difference, "differs");
  EXPECT_TRUE(row(rows, "los").ok);
}

TEST(RegressCompare, RealFigureWithinItsTolerance) {
  const Figures golden = figures_of(sample_report());
  RunReport now = sample_report();
  now.mean_flight_time_s = 101.5;  // +0.25
  // No tolerance: deterministic runs must agree exactly.
  EXPECT_FALSE(row(compare_figures("t", golden, figures_of(now), {}), "mean_flight_time_s").ok);
  // 0.25 allowed: |101.5 - 101.25| = 0.25 is within (the bound is inclusive).
  const auto within = compare_figures("t", golden, figures_of(now), {{"mean_flight_time_s", 0.25}});
  EXPECT_TRUE(row(within, "mean_flight_time_s").ok);
  EXPECT_EQ(row(within, "mean_flight_time_s").difference, "+0.25");
  const auto beyond = compare_figures("t", golden, figures_of(now), {{"mean_flight_time_s", 0.2}});
  EXPECT_FALSE(row(beyond, "mean_flight_time_s").ok);
  EXPECT_HAS(row(beyond, "mean_flight_time_s").difference, "tolerance 0.2");
}

TEST(RegressInvariants, HoldOnAConsistentReport) {
  for (const auto& c : check_invariants("t", sample_report(), 10)) EXPECT_TRUE(c.ok) << c.rule;
}

TEST(RegressInvariants, EachRuleCatchesItsViolation) {
  auto failed = [](const RunReport& r, std::uint64_t intents) {
    std::vector<std::string> rules;
    for (const auto& c : check_invariants("t", r, intents))
      if (!c.ok) rules.push_back(c.rule + " | " + c.detail);
    return rules;
  };
  RunReport r = sample_report();
  r.zone_intrusions = 2;
  ASSERT_EQ(failed(r, 10).size(), 1u);
  EXPECT_HAS(failed(r, 10)[0], "zone_intrusions == 0");

  r = sample_report();
  r.building_collisions = 1;
  r.collisions = 2;
  skylane::sim::ReportEvent e;
  e.type = "collision-building";
  r.events.push_back(e);
  ASSERT_EQ(failed(r, 10).size(), 1u);
  EXPECT_HAS(failed(r, 10)[0], "building_collisions == 0");

  // An intent neither planned nor reported unplanned: dropped silently.
  r = sample_report();
  ASSERT_EQ(failed(r, 11).size(), 1u);
  EXPECT_HAS(failed(r, 11)[0], "11 intents, 9 planned + 1 unplanned");

  // More flights final than planned: airborne would be negative.
  r = sample_report();
  r.landed = 7;  // 7 + 1 + 2 = 10 > 9
  ASSERT_EQ(failed(r, 10).size(), 1u);
  EXPECT_HAS(failed(r, 10)[0], "airborne would be negative");
  r.landed = 6;  // 6 + 1 + 2 + 0 waiting = 9: airborne 0
  EXPECT_TRUE(failed(r, 10).empty());

  // A collision counted but not listed.
  r = sample_report();
  r.collisions = 2;
  r.uav_collisions = 2;
  ASSERT_EQ(failed(r, 10).size(), 1u);
  EXPECT_HAS(failed(r, 10)[0], "1 events, 2 collisions");
}

TEST(RegressTable, TextAndMarkdownShowEveryRowAndFailures) {
  const Figures golden = figures_of(sample_report());
  RunReport now = sample_report();
  now.los = 7;
  now.zone_intrusions = 1;
  const auto rows = compare_figures("small", golden, figures_of(now), {});
  const auto inv = check_invariants("small", now, 10);
  const std::string text = skylane::sim::figure_table_text(rows, inv);
  EXPECT_HAS(text, "scenario");
  EXPECT_HAS(text, "difference");
  EXPECT_HAS(text, "MISMATCH");
  EXPECT_HAS(text, "INVARIANT FAILED small: zone_intrusions == 0");
  // 11 rows: los and zone_intrusions differ; 5 invariants, one fails.
  EXPECT_HAS(text, "9/11 figures match, 4/5 invariants hold");
  // Columns line up: every row starts with the scenario padded to the header's width.
  std::istringstream lines(text);
  std::string header, first;
  std::getline(lines, header);
  std::getline(lines, first);
  EXPECT_EQ(header.find("figure"), first.find("planned"));
  const std::string md = skylane::sim::figure_table_markdown(rows, inv);
  EXPECT_HAS(md, "| scenario | figure | golden | now | difference |");
  EXPECT_HAS(md, "| small | los | 4 | 7 | **+3** |");
  EXPECT_HAS(md, "| small | conflicts | 12 | 12 | 0 |");
  EXPECT_HAS(md, "- small: `zone_intrusions == 0`");
}

TEST(RegressGolden, RoundTripsAndKeepsVariantKeys) {
  Golden g;
  g.name = "policies--single";
  g.file = "golden/policies--single.json";
  g.scenario = "policies.yaml";
  g.overrides = {"echelon_policy=single", "avoidance.mode=none"};
  g.tolerance = {{"mean_flight_time_s", 0.5}};
  g.figures = figures_of(sample_report());
  const std::string text = skylane::sim::golden_to_json(g);
  EXPECT_HAS(text, "\"scenario\": \"policies.yaml\"");
  EXPECT_HAS(text, "\"conflicts\": 12");
  EXPECT_HAS(text, "\"mean_flight_time_s\": 101.25");
  auto back = parse_golden(text, g.file);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->name, g.name);
  EXPECT_EQ(back->scenario, g.scenario);
  EXPECT_EQ(back->overrides, g.overrides);
  EXPECT_EQ(back->tolerance, g.tolerance);
  ASSERT_TRUE(back->figures.has_value());
  EXPECT_EQ(back->figures->values, g.figures->values);
  EXPECT_EQ(back->figures->checksum, g.figures->checksum);
  // A plain golden names its scenario by its own name and writes no scenario key.
  auto minimal = parse_golden("{}", "x/small.json");
  ASSERT_TRUE(minimal.ok()) << minimal.error();
  EXPECT_EQ(minimal->scenario, "small.yaml");
  EXPECT_FALSE(minimal->figures.has_value());
  EXPECT_EQ(skylane::sim::golden_to_json(*minimal), "{}\n");
}

TEST(RegressGolden, KnownViolationsRoundTripAndNeedAReason) {
  Golden g;
  g.name = "n";
  g.file = "g/n.json";
  g.scenario = "n.yaml";
  g.known_violations = {{"building_collisions", "issue 4: rejoin leg"}};
  const std::string text = skylane::sim::golden_to_json(g);
  EXPECT_HAS(text, "\"known_violations\"");
  auto back = parse_golden(text, g.file);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->known_violations, g.known_violations);
  auto bad = parse_golden("{\"known_violations\": {\"zone_intrusions\": \"\"}}", "g/n.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_HAS(bad.error(), "known_violations.zone_intrusions: must give a reason");
}

TEST(RegressInvariants, OnlyUnlistedViolationsFailTheRun) {
  skylane::sim::RegressResult r;
  skylane::sim::InvariantCheck c{"s", "building_collisions == 0", "building_collisions 3", false,
                                 ""};
  r.invariants.push_back(c);
  EXPECT_FALSE(r.passed());
  r.invariants[0].known = "issue 4";
  EXPECT_TRUE(r.passed());
  EXPECT_HAS(skylane::sim::figure_table_text({}, r.invariants), "KNOWN VIOLATION  s");
}

TEST(RegressGolden, ErrorsNameTheFileAndKey) {
  auto err = [](const std::string& text) {
    auto g = parse_golden(text, "g/n.json");
    EXPECT_FALSE(g.ok()) << text;
    return g.ok() ? std::string() : g.error();
  };
  EXPECT_HAS(err("[1]"), "g/n.json: not a JSON object");
  EXPECT_HAS(err("{\"figure\": {}}"), "g/n.json: figure: unknown key");
  EXPECT_HAS(err("{\"tolerance\": {\"conflicts\": 1}}"),
             "tolerance.conflicts: counts are compared exactly");
  EXPECT_HAS(err("{\"tolerance\": {\"mean_flight_time_s\": -1}}"), "must be a number >= 0");
  EXPECT_HAS(err("{\"overrides\": [\"noequals\"]}"), "overrides[0]: must be a KEY=VALUE string");
  EXPECT_HAS(err("{\"figures\": {\"planned\": 1.5}}"), "figures.planned: must be an integer");
  EXPECT_HAS(err("{\"figures\": {\"planned\": 1}}"), "figures.aborted: missing");
}

// The compare / update cycle on a folder, with a runner whose report is a hand-computed
// function of the loaded scenario (every intent planned and landed, conflicts = 2 x count).
TEST(RegressRun, UpdateWritesGoldenThenRunMatchesAndDetectsChange) {
  const auto dir = temp_dir("cycle");
  std::ofstream(dir / "tiny.yaml") << "origin: {lat_deg: 52, lon_deg: 4}\narea: {size_m: 1000}\n"
                                      "fleet: {count: 5, min_trip_m: 100}\n";
  std::ofstream(dir / "golden" / "tiny--three.json")
      << "{\"scenario\": \"tiny.yaml\", \"overrides\": [\"fleet.count=3\"]}\n";
  int conflicts_per_flight = 2;
  skylane::sim::ScenarioRunner runner = [&](const skylane::sim::Scenario& s,
                                            const skylane::sim::RunOptions& o) {
    EXPECT_EQ(o.threads, 1);
    RunReport r;
    r.flights = r.planned = r.landed = static_cast<std::uint64_t>(s.fleet.count);
    r.conflicts = static_cast<std::uint64_t>(conflicts_per_flight * s.fleet.count);
    r.mean_flight_time_s = 60.5;
    r.checksum = 7;
    return skylane::Result<RunReport>(r);
  };
  skylane::sim::RegressOptions opts;
  opts.dir = dir;
  opts.jobs = 2;
  // The variant exists without figures; --only tiny also creates golden/tiny.json.
  opts.update = true;
  opts.only = {"tiny"};
  auto up = skylane::sim::run_regress(opts, runner);
  ASSERT_TRUE(up.ok()) << up.error();
  EXPECT_TRUE(up->passed());
  ASSERT_EQ(up->runs.size(), 2u);
  EXPECT_EQ(up->updated.size(), 2u);
  auto tiny = parse_golden(read(dir / "golden" / "tiny.json"), dir / "golden" / "tiny.json");
  ASSERT_TRUE(tiny.ok()) << tiny.error();
  EXPECT_EQ(tiny->figures->values.at("conflicts"), 10);
  auto three =
      parse_golden(read(dir / "golden" / "tiny--three.json"), dir / "golden" / "tiny--three.json");
  ASSERT_TRUE(three.ok()) << three.error();
  EXPECT_EQ(three->overrides, std::vector<std::string>{"fleet.count=3"});
  EXPECT_EQ(three->figures->values.at("planned"), 3);
  EXPECT_EQ(three->figures->values.at("conflicts"), 6);

  // Compare: all match.
  opts.update = false;
  opts.only.clear();
  auto same = skylane::sim::run_regress(opts, runner);
  ASSERT_TRUE(same.ok()) << same.error();
  EXPECT_TRUE(same->passed());
  EXPECT_EQ(same->rows.size(), 2 * (skylane::sim::figure_names().size() + 1));

  // A change in behaviour is caught, then --update records it and says what changed.
  conflicts_per_flight = 3;
  auto changed = skylane::sim::run_regress(opts, runner);
  ASSERT_TRUE(changed.ok());
  EXPECT_FALSE(changed->passed());
  opts.update = true;
  auto rewrite = skylane::sim::run_regress(opts, runner);
  ASSERT_TRUE(rewrite.ok());
  ASSERT_EQ(rewrite->updated.size(), 2u);
  EXPECT_HAS(rewrite->updated[0], "tiny.json: conflicts 10 -> 15");  // 5 flights x 2, then x 3
  EXPECT_HAS(rewrite->updated[1], "tiny--three.json: conflicts 6 -> 9");
  EXPECT_FALSE(std::filesystem::exists(dir / "golden" / "tiny.json.tmp"));
}

TEST(RegressRun, BadInputIsAnErrorOrAFailedRun) {
  const auto dir = temp_dir("bad");
  skylane::sim::ScenarioRunner never = [](const skylane::sim::Scenario&,
                                          const skylane::sim::RunOptions&) {
    ADD_FAILURE() << "must not run";
    return skylane::Result<RunReport>(skylane::Error{"no"});
  };
  skylane::sim::RegressOptions opts;
  opts.dir = dir / "missing";
  EXPECT_FALSE(skylane::sim::run_regress(opts, never).ok());
  opts.dir = dir;
  opts.only = {"nothing"};
  auto none = skylane::sim::run_regress(opts, never);
  ASSERT_FALSE(none.ok());
  EXPECT_HAS(none.error(), "--only nothing: no golden file");
  // A golden whose scenario does not load is a failed run, not a crash.
  std::ofstream(dir / "golden" / "ghost.json") << "{}\n";
  opts.only.clear();
  auto ghost = skylane::sim::run_regress(opts, never);
  ASSERT_TRUE(ghost.ok()) << ghost.error();
  ASSERT_EQ(ghost->runs.size(), 1u);
  EXPECT_FALSE(ghost->runs[0].report.has_value());
  EXPECT_HAS(ghost->runs[0].error, "ghost.yaml");
  EXPECT_FALSE(ghost->passed());
}

}  // namespace
