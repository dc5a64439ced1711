#include "skylane/sim/sweep.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "skylane/sim/job_pool.hpp"

namespace skylane::sim {

namespace {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string num(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

// Shortest text that reads back as the same double (CSV consumers re-read it).
std::string exact(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  for (int prec = 1; prec < 17; ++prec) {
    char shorter[64];
    std::snprintf(shorter, sizeof shorter, "%.*g", prec, v);
    if (std::strtod(shorter, nullptr) == v) return shorter;
  }
  return buf;
}

std::uint64_t unplanned_total(const RunReport& r) {
  std::uint64_t n = 0;
  for (const auto& [k, v] : r.unplanned) n += v;
  return n;
}

double metric(const RunReport& r, std::size_t i, double wall_s) {
  switch (i) {
    case 0:
      return static_cast<double>(r.landed);
    case 1:
      return static_cast<double>(r.conflicts);
    case 2:
      return static_cast<double>(r.los);
    case 3:
      return static_cast<double>(r.severe_los);
    case 4:
      return static_cast<double>(r.collisions);
    case 5:
      return r.mean_flight_time_s;
    case 6:
      return r.mean_delay_s;
    default:
      return wall_s;
  }
}

std::string settings_label(const Overrides& settings) {
  std::string s;
  for (const auto& [k, v] : settings) s += (s.empty() ? "" : " ") + k + "=" + v;
  return s.empty() ? "(as shipped)" : s;
}

}  // namespace

Result<SweepAxis> parse_sweep_axis(const std::string& set) {
  const auto eq = set.find('=');
  if (eq == std::string::npos || eq == 0) return Error{"--set " + set + ": expected KEY=V1,V2,..."};
  SweepAxis axis;
  axis.key = set.substr(0, eq);
  int depth = 0;
  char quote = 0;
  std::string cur;
  for (char c : set.substr(eq + 1)) {
    if (quote) {
      if (c == quote) quote = 0;
    } else if (c == '"' || c == '\'') {
      quote = c;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if (c == ']' || c == '}') {
      --depth;
    } else if (c == ',' && depth == 0) {
      axis.values.push_back(cur);
      cur.clear();
      continue;
    }
    cur += c;
  }
  axis.values.push_back(cur);
  if (quote || depth != 0) return Error{"--set " + set + ": unbalanced brackets or quotes"};
  for (const auto& v : axis.values)
    if (v.empty()) return Error{"--set " + set + ": empty value"};
  return axis;
}

std::vector<Overrides> cross_product(const std::vector<SweepAxis>& axes) {
  std::vector<Overrides> out{Overrides{}};
  for (const auto& axis : axes) {
    std::vector<Overrides> next;
    next.reserve(out.size() * axis.values.size());
    for (const auto& prefix : out) {
      for (const auto& v : axis.values) {
        Overrides o = prefix;
        o.emplace_back(axis.key, v);
        next.push_back(std::move(o));
      }
    }
    out = std::move(next);
  }
  return out;
}

Result<std::vector<SweepRun>> run_sweep(const SweepOptions& options, const ScenarioRunner& runner) {
  if (options.seeds < 1) return Error{"--seeds: must be >= 1"};
  for (const auto& a : options.axes)
    if (a.key == "seed") return Error{"--set seed=...: use --seeds N (and --seed-base S)"};
  const auto combos = cross_product(options.axes);
  std::uint64_t base = 0;
  for (std::size_t c = 0; c < combos.size(); ++c) {
    auto sc = load_scenario(options.scenario, combos[c]);
    if (!sc) return Error{sc.error()};
    if (c == 0) base = options.seed_base.value_or(sc->seed);
  }
  std::vector<SweepRun> runs;
  for (const auto& combo : combos) {
    for (int k = 0; k < options.seeds; ++k) {
      SweepRun r;
      r.settings = combo;
      r.seed = base + static_cast<std::uint64_t>(k);
      runs.push_back(std::move(r));
    }
  }
  run_jobs(runs.size(), options.jobs, [&](std::size_t i) {
    SweepRun& r = runs[i];
    const auto t0 = std::chrono::steady_clock::now();
    auto sc = load_scenario(options.scenario, r.settings);
    if (!sc) {
      r.error = sc.error();
      return;
    }
    // Seed N is exactly `skylane run --seed N`: the fleet and GPS streams derive from N, the city
    // stays the scenario's (its own seed, as loaded), so the seeds of a sweep are traffic samples
    // over one city. (Overriding the file's `seed` instead regenerated a procedural city per
    // seed and kept a fleet or GPS seed the file sets explicitly, so the figures differed.)
    RunOptions ro;
    ro.seed = r.seed;
    ro.threads = 1;  // the parallelism is across runs
    auto report = runner(*sc, ro);
    if (!report)
      r.error = report.error();
    else if (report->interrupted)
      r.error = "interrupted";
    else
      r.report = std::move(*report);
    r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  });
  return runs;
}

std::string sweep_csv(const std::vector<SweepAxis>& axes, const std::vector<SweepRun>& runs) {
  std::ostringstream o;
  for (const auto& a : axes) o << csv_field(a.key) << ",";
  o << "seed,status,flights,planned,unplanned,landed,crashed,aborted,still_waiting,collisions,"
       "building_collisions,uav_collisions,ground_collisions,obstacle_collisions,conflicts,los,"
       "severe_los,"
       "zone_intrusions,buffer_intrusions,planned_length_m,flown_length_m,mean_flight_time_s,"
       "mean_delay_s,max_delay_s,avoidance_time_s,checksum,sim_time_s,wall_s\n";
  for (const auto& run : runs) {
    for (const auto& [k, v] : run.settings) o << csv_field(v) << ",";
    o << run.seed << ",";
    if (!run.report) {
      // status, then the 25 report columns left empty, then the wall time.
      o << csv_field("error: " + run.error) << std::string(26, ',') << exact(run.wall_s) << "\n";
      continue;
    }
    const RunReport& r = *run.report;
    o << "ok," << r.flights << "," << r.planned << "," << unplanned_total(r) << "," << r.landed
      << "," << r.crashed << "," << r.aborted << "," << r.still_waiting << "," << r.collisions
      << "," << r.building_collisions << "," << r.uav_collisions << "," << r.ground_collisions
      << "," << r.obstacle_collisions << "," << r.conflicts << "," << r.los << "," << r.severe_los
      << "," << r.zone_intrusions << "," << r.buffer_intrusions << "," << exact(r.planned_length_m)
      << "," << exact(r.flown_length_m) << "," << exact(r.mean_flight_time_s) << ","
      << exact(r.mean_delay_s) << "," << exact(r.max_delay_s) << "," << exact(r.avoidance_time_s)
      << "," << checksum_hex(r.checksum) << "," << exact(r.sim_time_s) << "," << exact(run.wall_s)
      << "\n";
  }
  return o.str();
}

const std::vector<std::string>& summary_metric_names() {
  static const std::vector<std::string> names = {"landed",       "conflicts",  "los",
                                                 "severe_los",   "collisions", "mean_flight_time_s",
                                                 "mean_delay_s", "wall_s"};
  return names;
}

std::vector<SweepSummaryRow> summarise_sweep(const std::vector<SweepRun>& runs) {
  const std::size_t m = summary_metric_names().size();
  std::vector<SweepSummaryRow> rows;
  std::vector<std::vector<std::vector<double>>> samples;  // row -> metric -> values
  for (const auto& run : runs) {
    std::size_t i = 0;
    while (i < rows.size() && rows[i].settings != run.settings) ++i;
    if (i == rows.size()) {
      rows.push_back({run.settings, 0, 0, std::vector<double>(m, 0), std::vector<double>(m, 0)});
      samples.emplace_back(m);
    }
    if (!run.report) {
      ++rows[i].failed;
      continue;
    }
    ++rows[i].runs;
    for (std::size_t k = 0; k < m; ++k) samples[i][k].push_back(metric(*run.report, k, run.wall_s));
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    for (std::size_t k = 0; k < m; ++k) {
      const auto& xs = samples[i][k];
      if (xs.empty()) continue;
      double sum = 0;
      for (double x : xs) sum += x;
      const double mean = sum / static_cast<double>(xs.size());
      double ss = 0;
      for (double x : xs) ss += (x - mean) * (x - mean);
      rows[i].mean[k] = mean;
      rows[i].sd[k] = xs.size() > 1 ? std::sqrt(ss / static_cast<double>(xs.size() - 1)) : 0.0;
    }
  }
  return rows;
}

namespace {

std::vector<std::vector<std::string>> summary_cells(const std::vector<SweepAxis>& axes,
                                                    const std::vector<SweepSummaryRow>& rows,
                                                    const char* plus_minus) {
  std::vector<std::vector<std::string>> cells;
  std::vector<std::string> head;
  for (const auto& a : axes) head.push_back(a.key);
  head.push_back("runs");
  for (const auto& n : summary_metric_names()) head.push_back(n);
  cells.push_back(head);
  for (const auto& r : rows) {
    std::vector<std::string> line;
    for (const auto& [k, v] : r.settings) line.push_back(v);
    line.push_back(std::to_string(r.runs) +
                   (r.failed ? " (+" + std::to_string(r.failed) + " failed)" : ""));
    for (std::size_t k = 0; k < r.mean.size(); ++k) {
      const int prec = k >= 5 ? (k == 7 ? 2 : 1) : 1;  // times to 0.1 s, wall to 0.01 s
      line.push_back(r.runs ? num(r.mean[k], prec) + plus_minus + num(r.sd[k], prec) : "-");
    }
    cells.push_back(line);
  }
  return cells;
}

}  // namespace

std::string sweep_summary_text(const std::vector<SweepAxis>& axes,
                               const std::vector<SweepSummaryRow>& rows) {
  const auto cells = summary_cells(axes, rows, " ± ");
  std::vector<std::size_t> w(cells.front().size(), 0);
  for (const auto& line : cells)
    for (std::size_t c = 0; c < line.size(); ++c) {
      // "±" is two bytes and one column.
      std::size_t len = line[c].size() - (line[c].find("±") != std::string::npos ? 1 : 0);
      w[c] = std::max(w[c], len);
    }
  std::ostringstream o;
  for (const auto& line : cells) {
    for (std::size_t c = 0; c < line.size(); ++c) {
      std::size_t len = line[c].size() - (line[c].find("±") != std::string::npos ? 1 : 0);
      o << line[c] << (c + 1 < line.size() ? std::string(w[c] - len + 2, ' ') : "");
    }
    o << "\n";
  }
  if (axes.empty() && !rows.empty())
    o << "settings: " << settings_label(rows.front().settings) << "\n";
  return o.str();
}

std::string sweep_summary_markdown(const std::vector<SweepAxis>& axes,
                                   const std::vector<SweepSummaryRow>& rows) {
  const auto cells = summary_cells(axes, rows, " ± ");
  std::ostringstream o;
  for (std::size_t l = 0; l < cells.size(); ++l) {
    o << "|";
    for (const auto& c : cells[l]) o << " " << c << " |";
    o << "\n";
    if (l == 0) {
      o << "|";
      for (std::size_t c = 0; c < cells[0].size(); ++c) o << (c < axes.size() ? "---|" : "---:|");
      o << "\n";
    }
  }
  return o.str();
}

}  // namespace skylane::sim
