#include "skylane/sim/regress.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "skylane/sim/job_pool.hpp"

namespace skylane::sim {

namespace {

using nlohmann::ordered_json;

// Integers print as integers; reals with up to 6 decimals, trailing zeros dropped.
std::string format_value(double v, bool integer) {
  char buf[64];
  if (integer) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.6f", v);
    std::string s = buf;
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
    return s == "-0" ? "0" : s;
  }
  return buf;
}

std::string signed_value(double v, bool integer) {
  const std::string s = format_value(v, integer);
  return (v > 0 ? "+" : "") + s;
}

Result<std::string> read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return Error{file.string() + ": cannot read"};
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string pad(const std::string& s, std::size_t w) {
  return s.size() >= w ? s : s + std::string(w - s.size(), ' ');
}

}  // namespace

const std::vector<std::string>& figure_names() {
  static const std::vector<std::string> names = {
      "planned", "aborted",    "landed",     "crashed",         "conflicts",
      "los",     "severe_los", "collisions", "zone_intrusions", "mean_flight_time_s"};
  return names;
}

bool is_integer_figure(const std::string& name) { return name != "mean_flight_time_s"; }

Figures figures_of(const RunReport& r) {
  Figures f;
  f.values = {{"planned", static_cast<double>(r.planned)},
              {"aborted", static_cast<double>(r.aborted)},
              {"landed", static_cast<double>(r.landed)},
              {"crashed", static_cast<double>(r.crashed)},
              {"conflicts", static_cast<double>(r.conflicts)},
              {"los", static_cast<double>(r.los)},
              {"severe_los", static_cast<double>(r.severe_los)},
              {"collisions", static_cast<double>(r.collisions)},
              {"zone_intrusions", static_cast<double>(r.zone_intrusions)},
              {"mean_flight_time_s", r.mean_flight_time_s}};
  f.checksum = checksum_hex(r.checksum);
  return f;
}

Result<Golden> parse_golden(const std::string& text, const std::filesystem::path& file) {
  const std::string where = file.string() + ": ";
  ordered_json j = ordered_json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return Error{where + "not a JSON object"};
  Golden g;
  g.file = file;
  g.name = file.stem().string();
  g.scenario = g.name + ".yaml";
  static const std::set<std::string> keys = {"scenario", "overrides", "tolerance", "figures",
                                             "known_violations"};
  for (const auto& [k, v] : j.items()) {
    if (!keys.count(k))
      return Error{where + k +
                   ": unknown key (expected scenario, overrides, tolerance, figures, "
                   "known_violations)"};
  }
  if (j.contains("known_violations")) {
    if (!j["known_violations"].is_object())
      return Error{where + "known_violations: must be a mapping of invariant -> reason"};
    for (const auto& [k, v] : j["known_violations"].items()) {
      if (!v.is_string() || v.get<std::string>().empty())
        return Error{where + "known_violations." + k + ": must give a reason (a string)"};
      g.known_violations[k] = v.get<std::string>();
    }
  }
  if (j.contains("scenario")) {
    if (!j["scenario"].is_string() || j["scenario"].get<std::string>().empty())
      return Error{where + "scenario: must be a non-empty string (a file relative to the folder)"};
    g.scenario = j["scenario"].get<std::string>();
  }
  if (j.contains("overrides")) {
    if (!j["overrides"].is_array()) return Error{where + "overrides: must be a list of KEY=VALUE"};
    for (std::size_t i = 0; i < j["overrides"].size(); ++i) {
      const auto& o = j["overrides"][i];
      if (!o.is_string() || o.get<std::string>().find('=') == std::string::npos ||
          o.get<std::string>().front() == '=')
        return Error{where + "overrides[" + std::to_string(i) + "]: must be a KEY=VALUE string"};
      g.overrides.push_back(o.get<std::string>());
    }
  }
  const auto& names = figure_names();
  if (j.contains("tolerance")) {
    if (!j["tolerance"].is_object()) return Error{where + "tolerance: must be a mapping"};
    for (const auto& [k, v] : j["tolerance"].items()) {
      if (std::find(names.begin(), names.end(), k) == names.end())
        return Error{where + "tolerance." + k + ": unknown figure"};
      if (is_integer_figure(k))
        return Error{where + "tolerance." + k + ": counts are compared exactly, no tolerance"};
      if (!v.is_number() || !(v.get<double>() >= 0))
        return Error{where + "tolerance." + k + ": must be a number >= 0"};
      g.tolerance[k] = v.get<double>();
    }
  }
  if (j.contains("figures")) {
    const auto& fj = j["figures"];
    if (!fj.is_object()) return Error{where + "figures: must be a mapping"};
    Figures f;
    for (const auto& [k, v] : fj.items()) {
      if (k == "checksum") {
        if (!v.is_string()) return Error{where + "figures.checksum: must be a hex string"};
        f.checksum = v.get<std::string>();
      } else if (std::find(names.begin(), names.end(), k) == names.end()) {
        return Error{where + "figures." + k + ": unknown figure"};
      } else if (!v.is_number() || (is_integer_figure(k) && !v.is_number_integer())) {
        return Error{where + "figures." + k + ": must be " +
                     (is_integer_figure(k) ? "an integer" : "a number")};
      } else {
        f.values[k] = v.get<double>();
      }
    }
    for (const auto& n : names) {
      if (!f.values.count(n)) return Error{where + "figures." + n + ": missing"};
    }
    if (f.checksum.empty()) return Error{where + "figures.checksum: missing"};
    g.figures = std::move(f);
  }
  return g;
}

std::string golden_to_json(const Golden& g) {
  ordered_json j = ordered_json::object();
  if (g.scenario != g.name + ".yaml") j["scenario"] = g.scenario.string();
  if (!g.overrides.empty()) j["overrides"] = g.overrides;
  if (!g.tolerance.empty()) {
    ordered_json t = ordered_json::object();
    for (const auto& [k, v] : g.tolerance) t[k] = v;
    j["tolerance"] = t;
  }
  if (!g.known_violations.empty()) {
    ordered_json k = ordered_json::object();
    for (const auto& [rule, why] : g.known_violations) k[rule] = why;
    j["known_violations"] = k;
  }
  if (g.figures) {
    ordered_json f = ordered_json::object();
    for (const auto& n : figure_names()) {
      const double v = g.figures->values.at(n);
      if (is_integer_figure(n))
        f[n] = static_cast<std::int64_t>(std::llround(v));
      else
        f[n] = v;
    }
    f["checksum"] = g.figures->checksum;
    j["figures"] = f;
  }
  return j.dump(2) + "\n";
}

std::vector<FigureRow> compare_figures(const std::string& scenario, const Figures& golden,
                                       const Figures& now,
                                       const std::map<std::string, double>& tolerance) {
  std::vector<FigureRow> rows;
  for (const auto& n : figure_names()) {
    const bool integer = is_integer_figure(n);
    const double g = golden.values.at(n), v = now.values.at(n);
    const auto tol = tolerance.find(n);
    const double allowed = (!integer && tol != tolerance.end()) ? tol->second : 0.0;
    FigureRow row{scenario, n, format_value(g, integer), format_value(v, integer), "", true};
    row.ok = std::abs(v - g) <= allowed;
    row.difference = v == g ? "0" : signed_value(v - g, integer);
    if (!row.ok && allowed > 0)
      row.difference += " (tolerance " + format_value(allowed, false) + ")";
    rows.push_back(std::move(row));
  }
  FigureRow c{scenario, "checksum", golden.checksum, now.checksum, "0", true};
  if (golden.checksum != now.checksum) {
    c.ok = false;
    c.difference = "differs";
  }
  rows.push_back(std::move(c));
  return rows;
}

std::vector<InvariantCheck> check_invariants(const std::string& scenario, const RunReport& r,
                                             std::uint64_t intents) {
  std::vector<InvariantCheck> out;
  auto add = [&](std::string rule, std::string detail, bool ok) {
    out.push_back({scenario, std::move(rule), std::move(detail), ok, {}});
  };
  add("zone_intrusions == 0", "zone_intrusions " + std::to_string(r.zone_intrusions),
      r.zone_intrusions == 0);
  add("building_collisions == 0", "building_collisions " + std::to_string(r.building_collisions),
      r.building_collisions == 0);
  std::uint64_t unplanned = 0;
  for (const auto& [k, v] : r.unplanned) unplanned += v;
  add("intents == planned + unplanned",
      std::to_string(intents) + " intents, " + std::to_string(r.planned) + " planned + " +
          std::to_string(unplanned) + " unplanned",
      intents == r.planned + unplanned);
  const std::uint64_t final_or_waiting = r.landed + r.aborted + r.crashed + r.still_waiting;
  add("planned == landed + aborted + crashed + airborne + waiting, airborne >= 0",
      std::to_string(r.planned) + " planned, " + std::to_string(r.landed) + " landed + " +
          std::to_string(r.aborted) + " aborted + " + std::to_string(r.crashed) + " crashed + " +
          std::to_string(r.still_waiting) + " waiting" +
          (final_or_waiting <= r.planned
               ? ", airborne " + std::to_string(r.planned - final_or_waiting)
               : ", airborne would be negative"),
      final_or_waiting <= r.planned);
  std::uint64_t collision_events = 0;
  for (const auto& e : r.events) collision_events += e.type.rfind("collision-", 0) == 0;
  add("collision events == collisions",
      std::to_string(collision_events) + " events, " + std::to_string(r.collisions) + " collisions",
      collision_events == r.collisions);
  return out;
}

std::string figure_table_text(const std::vector<FigureRow>& rows,
                              const std::vector<InvariantCheck>& invariants) {
  std::size_t w[5] = {8, 6, 6, 3, 10};
  for (const auto& r : rows) {
    w[0] = std::max(w[0], r.scenario.size());
    w[1] = std::max(w[1], r.figure.size());
    w[2] = std::max(w[2], r.golden.size());
    w[3] = std::max(w[3], r.now.size());
    w[4] = std::max(w[4], r.difference.size());
  }
  std::ostringstream o;
  o << pad("scenario", w[0]) << "  " << pad("figure", w[1]) << "  " << pad("golden", w[2]) << "  "
    << pad("now", w[3]) << "  " << pad("difference", w[4]) << "\n";
  std::size_t bad_rows = 0;
  for (const auto& r : rows) {
    bad_rows += !r.ok;
    o << pad(r.scenario, w[0]) << "  " << pad(r.figure, w[1]) << "  " << pad(r.golden, w[2]) << "  "
      << pad(r.now, w[3]) << "  " << pad(r.difference, w[4]) << (r.ok ? "" : "  MISMATCH") << "\n";
  }
  std::size_t bad_inv = 0;
  for (const auto& i : invariants) {
    if (i.ok) continue;
    ++bad_inv;
    if (i.known.empty()) {
      o << "INVARIANT FAILED " << i.scenario << ": " << i.rule << " (" << i.detail << ")\n";
    } else {
      o << "KNOWN VIOLATION  " << i.scenario << ": " << i.rule << " (" << i.detail
        << "): " << i.known << "\n";
    }
  }
  o << rows.size() - bad_rows << "/" << rows.size() << " figures match, "
    << invariants.size() - bad_inv << "/" << invariants.size() << " invariants hold\n";
  return o.str();
}

std::string figure_table_markdown(const std::vector<FigureRow>& rows,
                                  const std::vector<InvariantCheck>& invariants) {
  std::ostringstream o;
  o << "| scenario | figure | golden | now | difference |\n|---|---|---:|---:|---:|\n";
  for (const auto& r : rows) {
    o << "| " << r.scenario << " | " << r.figure << " | " << r.golden << " | " << r.now << " | "
      << (r.ok ? r.difference : "**" + r.difference + "**") << " |\n";
  }
  bool any = false;
  for (const auto& i : invariants) {
    if (i.ok) continue;
    if (!any) o << "\nInvariants failed:\n\n";
    any = true;
    o << "- " << i.scenario << ": `" << i.rule << "` (" << i.detail << ")"
      << (i.known.empty() ? "" : " known violation: " + i.known) << "\n";
  }
  std::size_t ok_rows = 0, ok_inv = 0;
  for (const auto& r : rows) ok_rows += r.ok;
  for (const auto& i : invariants) ok_inv += i.ok;
  o << "\n"
    << ok_rows << "/" << rows.size() << " figures match, " << ok_inv << "/" << invariants.size()
    << " invariants hold.\n";
  return o.str();
}

bool RegressResult::passed() const {
  for (const auto& r : runs)
    if (!r.report) return false;
  for (const auto& r : rows)
    if (!r.ok) return false;
  for (const auto& i : invariants)
    if (i.failing()) return false;
  return true;
}

Result<std::vector<Golden>> find_goldens(const RegressOptions& options) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(options.dir, ec))
    return Error{options.dir.string() + ": not a folder of scenarios"};
  std::vector<Golden> all;
  const fs::path gdir = options.dir / "golden";
  if (fs::is_directory(gdir, ec)) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(gdir, ec))
      if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      auto text = read_text(f);
      if (!text) return Error{text.error()};
      auto g = parse_golden(*text, f);
      if (!g) return Error{g.error()};
      all.push_back(std::move(*g));
    }
  }
  const auto by_name = [](const Golden& a, const Golden& b) { return a.name < b.name; };
  std::sort(all.begin(), all.end(), by_name);
  if (options.only.empty()) return all;
  std::vector<Golden> picked;
  for (const auto& name : options.only) {
    bool found = false, exact = false;
    for (const auto& g : all) {
      exact = exact || g.name == name;
      // A scenario's name picks its variants too (`policies` runs every policies--*).
      if (g.name == name || g.scenario.stem().string() == name) {
        if (std::none_of(picked.begin(), picked.end(),
                         [&](const Golden& p) { return p.name == g.name; }))
          picked.push_back(g);
        found = true;
      }
    }
    // With --update, a scenario without its own golden gets one (beside any variants).
    if (!exact && options.update && fs::is_regular_file(options.dir / (name + ".yaml"), ec)) {
      Golden g;
      g.name = name;
      g.file = gdir / (name + ".json");
      g.scenario = name + ".yaml";
      picked.push_back(std::move(g));
      found = true;
    }
    if (!found)
      return Error{"--only " + name + ": no golden file " + (gdir / (name + ".json")).string() +
                   (options.update ? " and no scenario " + (options.dir / (name + ".yaml")).string()
                                   : " (use --update to create one)")};
  }
  std::sort(picked.begin(), picked.end(), by_name);
  return picked;
}

Result<RegressResult> run_regress(const RegressOptions& options, const ScenarioRunner& runner) {
  auto goldens = find_goldens(options);
  if (!goldens) return Error{goldens.error()};
  RegressResult result;
  result.runs.resize(goldens->size());
  std::vector<std::uint64_t> intents(goldens->size(), 0);
  run_jobs(goldens->size(), options.jobs, [&](std::size_t i) {
    const Golden& g = (*goldens)[i];
    ScenarioOutcome& out = result.runs[i];
    out.name = g.name;
    const auto t0 = std::chrono::steady_clock::now();
    auto overrides = parse_overrides(g.overrides);
    if (!overrides) {
      out.error = g.file.string() + ": " + overrides.error();
      return;
    }
    auto sc = load_scenario(options.dir / g.scenario, *overrides);
    if (!sc) {
      out.error = sc.error();
      return;
    }
    intents[i] = static_cast<std::uint64_t>(sc->fleet.count);
    RunOptions ro;
    ro.threads = 1;  // the parallelism is across runs
    auto report = runner(*sc, ro);
    if (!report) {
      out.error = g.name + ": run failed: " + report.error();
      return;
    }
    if (report->interrupted) {
      out.error = g.name + ": run interrupted";
      return;
    }
    out.report = std::move(*report);
    out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  });
  for (std::size_t i = 0; i < goldens->size(); ++i) {
    Golden& g = (*goldens)[i];
    const ScenarioOutcome& out = result.runs[i];
    if (!out.report) continue;
    const Figures now = figures_of(*out.report);
    auto inv = check_invariants(g.name, *out.report, intents[i]);
    for (auto& c : inv) {
      const std::string key = c.rule.substr(0, c.rule.find(' '));
      const auto k = g.known_violations.find(key);
      if (k == g.known_violations.end()) continue;
      if (!c.ok) {
        c.known = k->second;
      } else {
        std::fprintf(stderr, "%s: known violation '%s' holds now: remove it from %s\n",
                     g.name.c_str(), key.c_str(), g.file.string().c_str());
      }
    }
    result.invariants.insert(result.invariants.end(), inv.begin(), inv.end());
    std::vector<FigureRow> rows;
    if (g.figures) {
      rows = compare_figures(g.name, *g.figures, now, g.tolerance);
    } else {
      for (const auto& n : figure_names())
        rows.push_back({g.name, n, "-", format_value(now.values.at(n), is_integer_figure(n)), "new",
                        options.update});
      rows.push_back({g.name, "checksum", "-", now.checksum, "new", options.update});
    }
    if (options.update) {
      std::vector<std::string> changed;
      for (const auto& r : rows)
        if (r.difference != "0") changed.push_back(r.figure + " " + r.golden + " -> " + r.now);
      if (!changed.empty() || !g.figures) {
        const bool fresh = !g.figures;
        g.figures = now;
        auto w = write_text_atomic(g.file, golden_to_json(g));
        if (!w) return Error{w.error()};
        std::string line = g.file.string() + ": " + (fresh ? "new golden" : "");
        for (std::size_t k = 0; !fresh && k < changed.size(); ++k)
          line += (k ? ", " : "") + changed[k];
        result.updated.push_back(line);
      }
      for (auto& r : rows) r.ok = true;  // the golden now holds these figures
    }
    result.rows.insert(result.rows.end(), rows.begin(), rows.end());
  }
  return result;
}

}  // namespace skylane::sim
