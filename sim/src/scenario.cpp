#include "skylane/sim/scenario.hpp"

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "skylane/planner/local_frame.hpp"
#include "skylane/planner/polygon.hpp"
#include "skylane/sim/osm_buildings.hpp"
#include "skylane/traffic/names.hpp"
#include "skylane/traffic/splitmix.hpp"

namespace skylane::sim {

std::uint64_t derive_seed(std::uint64_t scenario_seed, std::string_view stream) {
  std::uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a 64
  for (unsigned char c : stream) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return traffic::splitmix64(scenario_seed ^ h);
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegToRad = 0.017453292519943295;
constexpr std::size_t kMaxRingVertices = kMaxZoneVertices;  // ring_problem is O(n^2)
// The planner names of planner/ (the planner issue's contract, the paper's Table III and
// baselines).
constexpr std::string_view kPlannerNames[] = {"astar",  "improved",        "bidirectional",
                                              "lining", "lining-smoothed", "weighted",
                                              "xdp",    "xdp-shortcut",    "weighted-shortcut"};
constexpr double kMaxVoxels = 4e9;  // area x height / resolution^3

// ---------------------------------------------------------------------------------------------
// Error collection: every message "file:line:column: field: what".

struct Diagnostics {
  struct Entry {
    std::string file;
    int line, column;  // 0-based; -1 when there is no place in the file to point at
    std::string text;
  };
  std::vector<Entry> entries;
  std::size_t total = 0;
  std::vector<std::pair<std::string, std::string>> overrides;  // (field path, value) applied

  void add(const std::string& file, const YAML::Mark& mark, const std::string& field,
           const std::string& what) {
    ++total;
    if (entries.size() >= kKeep) return;
    std::ostringstream os;
    // A field that came from an override has no place in the file: name the override instead.
    for (const auto& [path, value] : overrides) {
      if (field == path || field.rfind(path + ".", 0) == 0 || field.rfind(path + "[", 0) == 0) {
        os << "override " << path << "=" << value << ": " << field << ": " << what;
        entries.push_back({"", -1, -1, os.str()});
        return;
      }
    }
    os << file;
    if (!mark.is_null()) os << ":" << mark.line + 1 << ":" << mark.column + 1;
    os << ": " << field << ": " << what;
    entries.push_back(
        {file, mark.is_null() ? -1 : mark.line, mark.is_null() ? -1 : mark.column, os.str()});
  }
  // A message already located by its producer ("file:line: what").
  void add_raw(std::string text) {
    ++total;
    if (entries.size() < kKeep) entries.push_back({"", -1, -1, std::move(text)});
  }
  // In file order (files in order of first mention), at most kMaxErrors lines.
  std::string message() {
    std::vector<std::string> files;
    for (const auto& e : entries) {
      if (std::find(files.begin(), files.end(), e.file) == files.end()) files.push_back(e.file);
    }
    auto rank = [&](const Entry& e) {
      return std::find(files.begin(), files.end(), e.file) - files.begin();
    };
    std::stable_sort(entries.begin(), entries.end(), [&](const Entry& a, const Entry& b) {
      if (rank(a) != rank(b)) return rank(a) < rank(b);
      if (a.line != b.line) return a.line < b.line;
      return a.column < b.column;
    });
    std::string m;
    const std::size_t kept = entries.size();
    // The same file imported twice (as city and zones) reports its errors once.
    entries.erase(std::unique(entries.begin(), entries.end(),
                              [](const Entry& a, const Entry& b) { return a.text == b.text; }),
                  entries.end());
    const std::size_t dups = kept - entries.size();
    const std::size_t shown = std::min<std::size_t>(entries.size(), kMaxErrors);
    for (std::size_t i = 0; i < shown; ++i) m += entries[i].text + "\n";
    if (total - dups > shown) m += "... and " + std::to_string(total - dups - shown) + " more\n";
    if (!m.empty()) m.pop_back();
    return m;
  }

 private:
  static constexpr std::size_t kKeep = 10000;  // kept for sorting; the rest only counted
};

// Where a node lives: the file (for messages) and the dotted field path.
struct Ctx {
  Diagnostics* diag;
  std::string file;
  void error(const YAML::Node& n, const std::string& field, const std::string& what) const {
    diag->add(file, n.IsDefined() ? n.Mark() : YAML::Mark::null_mark(), field, what);
  }
};

std::string join(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}
std::string index(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] != b[j - 1])});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string describe(const YAML::Node& n) {
  if (!n.IsDefined()) return "nothing";
  switch (n.Type()) {
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Sequence:
      return n.size() == 0 ? "an empty list" : "a list";
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Scalar:
      return "'" + n.Scalar() + "'";
    default:
      return "nothing";
  }
}

// n[key] when n is a mapping holding key, else an undefined node that is safe to query (yaml-cpp
// throws on most queries of the "zombie" node a missing key gives).
YAML::Node child(const YAML::Node& n, const std::string& key) {
  if (n.IsDefined() && n.IsMap()) {
    YAML::Node c = n[key];
    if (c.IsDefined()) return c;
  }
  return YAML::Node(YAML::NodeType::Undefined);
}

// A numeric range; messages spell it as an interval.
struct Range {
  double lo = -kInf, hi = kInf;
  bool lo_open = false, hi_open = false;
  bool contains(double v) const {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  std::string text() const {
    if (hi == kInf) return std::string(lo_open ? "> " : ">= ") + fmt(lo);
    if (lo == -kInf) return std::string(hi_open ? "< " : "<= ") + fmt(hi);
    return std::string(lo_open ? "(" : "[") + fmt(lo) + ", " + fmt(hi) + (hi_open ? ")" : "]");
  }
};
constexpr Range kAny{};
constexpr Range kPositive{0, kInf, true, false};
constexpr Range kNonNegative{0, kInf, false, false};
// The default tracking margin round zone buffers (m): one cell of the default 2 m grid. On the
// session-3 build nofly-heavy had a UAV 0.9 m inside a buffer its route hugged (3.4 m off the
// buffer at a vertex) while it swung back onto the route after a manoeuvre.
constexpr double kZoneMarginDefault_m = 2.0;
constexpr Range between(double lo, double hi) { return Range{lo, hi, false, false}; }

std::optional<double> as_number(const Ctx& c, const YAML::Node& n, const std::string& field,
                                Range r = kAny) {
  if (!n.IsScalar()) {
    c.error(n, field, "expected a number, got " + describe(n));
    return std::nullopt;
  }
  double v = 0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    c.error(n, field, "expected a number, got " + describe(n));
    return std::nullopt;
  }
  if (!std::isfinite(v)) {
    c.error(n, field, "must be a finite number, got " + n.Scalar());
    return std::nullopt;
  }
  if (!r.contains(v)) {
    c.error(n, field, "must be " + r.text() + ", got " + fmt(v));
    return std::nullopt;
  }
  return v;
}

std::optional<long long> as_integer(const Ctx& c, const YAML::Node& n, const std::string& field,
                                    long long lo, long long hi) {
  if (!n.IsScalar()) {
    c.error(n, field, "expected an integer, got " + describe(n));
    return std::nullopt;
  }
  long long v = 0;
  try {
    v = n.as<long long>();
  } catch (const YAML::Exception&) {
    c.error(n, field, "expected an integer, got " + describe(n));
    return std::nullopt;
  }
  if (v < lo || v > hi) {
    c.error(n, field,
            "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                std::to_string(v));
    return std::nullopt;
  }
  return v;
}

std::optional<std::uint64_t> as_seed(const Ctx& c, const YAML::Node& n, const std::string& field) {
  if (!n.IsScalar()) {
    c.error(n, field, "expected a non-negative integer seed, got " + describe(n));
    return std::nullopt;
  }
  const std::string& s = n.Scalar();
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 20) {
    c.error(n, field, "expected a non-negative integer seed, got " + describe(n));
    return std::nullopt;
  }
  try {
    return n.as<std::uint64_t>();
  } catch (const YAML::Exception&) {
    c.error(n, field, "seed must fit in 64 bits, got " + s);
    return std::nullopt;
  }
}

std::optional<bool> as_bool(const Ctx& c, const YAML::Node& n, const std::string& field) {
  try {
    if (n.IsScalar()) return n.as<bool>();
  } catch (const YAML::Exception&) {
  }
  c.error(n, field, "expected true or false, got " + describe(n));
  return std::nullopt;
}

std::optional<std::string> as_string(const Ctx& c, const YAML::Node& n, const std::string& field,
                                     bool allow_empty = false) {
  if (!n.IsScalar() || (!allow_empty && n.Scalar().empty())) {
    c.error(n, field, "expected a non-empty string, got " + describe(n));
    return std::nullopt;
  }
  return n.Scalar();
}

// A list of exactly `count` numbers, each in r.
std::optional<std::vector<double>> as_numbers(const Ctx& c, const YAML::Node& n,
                                              const std::string& field, std::size_t count,
                                              Range r = kAny) {
  if (!n.IsSequence() || n.size() != count) {
    c.error(n, field,
            "expected a list of " + std::to_string(count) + " numbers, got " +
                (n.IsSequence() ? "a list of " + std::to_string(n.size()) : describe(n)));
    return std::nullopt;
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < count; ++i) {
    auto v = as_number(c, n[i], index(field, i), r);
    if (!v) return std::nullopt;
    out.push_back(*v);
  }
  return out;
}

// A mapping whose keys are checked against the allowed set; accessors remember what was read.
class Map {
 public:
  Map(const Ctx& c, YAML::Node node, std::string path, std::vector<std::string_view> allowed)
      : c_(c), node_(std::move(node)), path_(std::move(path)) {
    if (!node_.IsDefined() || node_.IsNull()) {  // absent section: every default applies
      empty_ = true;
      return;
    }
    if (!node_.IsMap()) {
      c_.error(node_, path_.empty() ? "(top level)" : path_,
               "expected a mapping, got " + describe(node_));
      ok_ = false;
      empty_ = true;
      return;
    }
    std::set<std::string> seen;
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      const YAML::Node k = it->first;  // a copy: it-> yields a temporary
      if (!k.IsScalar()) {
        c_.error(k, path_.empty() ? "(top level)" : path_, "keys must be plain names");
        continue;
      }
      const std::string key = k.Scalar();
      if (!seen.insert(key).second) {
        c_.error(k, join(path_, key), "duplicate key");
        continue;
      }
      if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
      std::string what = "unknown key";
      std::string_view best;
      std::size_t best_d = std::numeric_limits<std::size_t>::max();
      for (auto a : allowed) {
        const std::size_t d = edit_distance(key, a);
        if (d < best_d) best_d = d, best = a;
      }
      if (!best.empty() && best_d <= std::max<std::size_t>(2, key.size() / 3)) {
        what += " (did you mean '" + std::string(best) + "'?)";
      }
      c_.error(k, join(path_, key), what);
    }
  }

  bool ok() const { return ok_; }
  bool has(const std::string& key) const {
    return !empty_ && node_[key].IsDefined() && !node_[key].IsNull();
  }
  YAML::Node operator[](const std::string& key) const { return empty_ ? YAML::Node() : node_[key]; }
  const YAML::Node& node() const { return node_; }
  std::string path(const std::string& key) const { return join(path_, key); }
  const Ctx& ctx() const { return c_; }

  // Optional fields: leave `out` (the default) alone when absent.
  void number(const std::string& key, double& out, Range r = kAny) const {
    if (!has(key)) return;
    if (auto v = as_number(c_, (*this)[key], path(key), r)) out = *v;
  }
  template <class I>
  void integer(const std::string& key, I& out, long long lo, long long hi) const {
    if (!has(key)) return;
    if (auto v = as_integer(c_, (*this)[key], path(key), lo, hi)) out = static_cast<I>(*v);
  }
  void seed(const std::string& key, std::uint64_t& out) const {
    if (!has(key)) return;
    if (auto v = as_seed(c_, (*this)[key], path(key))) out = *v;
  }
  void boolean(const std::string& key, bool& out) const {
    if (!has(key)) return;
    if (auto v = as_bool(c_, (*this)[key], path(key))) out = *v;
  }
  void string(const std::string& key, std::string& out, bool allow_empty = false) const {
    if (!has(key)) return;
    if (auto v = as_string(c_, (*this)[key], path(key), allow_empty)) out = *v;
  }
  void required(const std::string& key) const {
    if (!has(key)) c_.error(node_, path(key), "required key is missing");
  }
  // A rule broken by a default value says so (the key is not in the file to point at).
  void error(const std::string& key, const std::string& what) const {
    if (has(key)) {
      c_.error((*this)[key], path(key), what);
    } else {
      c_.error(node_, path(key), what + " (the default; set " + path(key) + " to change it)");
    }
  }

 private:
  Ctx c_;
  YAML::Node node_;
  std::string path_;
  bool ok_ = true;
  bool empty_ = false;
};

// ---------------------------------------------------------------------------------------------
// Geometry helpers.

struct Box {
  double min_e = kInf, min_n = kInf, max_e = -kInf, max_n = -kInf;
  void add(const Eigen::Vector2d& p) {
    min_e = std::min(min_e, p.x()), max_e = std::max(max_e, p.x());
    min_n = std::min(min_n, p.y()), max_n = std::max(max_n, p.y());
  }
  bool overlaps(const planner::Area& a) const {
    return max_e > a.min_e_m && min_e < a.max_e_m && max_n > a.min_n_m && min_n < a.max_n_m;
  }
};

Box box_of(const planner::Ring& r) {
  Box b;
  for (const auto& p : r) b.add(p);
  return b;
}

bool zone_overlaps_area(const planner::NoFlyZone& z, const planner::Area& a) {
  if (z.shape == planner::NoFlyZone::Shape::kCircle) {
    Box b;
    b.add(z.center_m - Eigen::Vector2d(z.radius_m, z.radius_m));
    b.add(z.center_m + Eigen::Vector2d(z.radius_m, z.radius_m));
    return b.overlaps(a);
  }
  return box_of(z.polygon.outer).overlaps(a);
}

// A ring from a list of [a, b] pairs, converted by `to_enu`. GeoJSON closes its rings: a last
// vertex equal to the first is dropped, and so are consecutive repeats of a vertex (common in
// digitised data, and the same ring). With `cull`, a ring wholly outside that area comes back
// empty without the simplicity check: imported data far from the scenario is dropped, not judged.
template <class F>
std::optional<planner::Ring> read_ring(const Ctx& c, const YAML::Node& n, const std::string& field,
                                       Range ra, Range rb, F to_enu,
                                       const planner::Area* cull = nullptr) {
  if (!n.IsSequence() || n.size() < 3) {
    c.error(n, field,
            "expected a list of at least 3 vertices, got " +
                (n.IsSequence() ? "a list of " + std::to_string(n.size()) : describe(n)));
    return std::nullopt;
  }
  if (n.size() > kMaxRingVertices) {
    c.error(n, field,
            "too many vertices (" + std::to_string(n.size()) + ", at most " +
                std::to_string(kMaxRingVertices) + ")");
    return std::nullopt;
  }
  std::vector<std::pair<double, double>> raw;
  bool ok = true;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const YAML::Node& v = n[i];
    const std::string f = index(field, i);
    // GeoJSON positions may carry a third (altitude) value, which footprints ignore.
    if (!v.IsSequence() || v.size() < 2 || v.size() > 3) {
      c.error(v, f, "expected a vertex [" + std::string("a, b") + "], got " + describe(v));
      ok = false;
      continue;
    }
    auto a = as_number(c, v[0], index(f, 0), ra);
    auto b = as_number(c, v[1], index(f, 1), rb);
    if (!a || !b) {
      ok = false;
      continue;
    }
    raw.emplace_back(*a, *b);
  }
  if (!ok) return std::nullopt;
  raw.erase(std::unique(raw.begin(), raw.end()), raw.end());
  while (raw.size() > 1 && raw.front() == raw.back()) raw.pop_back();
  planner::Ring ring;
  ring.reserve(raw.size());
  for (const auto& [a, b] : raw) ring.push_back(to_enu(a, b));
  if (cull && !box_of(ring).overlaps(*cull)) return planner::Ring{};
  if (auto why = planner::ring_problem(ring)) {
    c.error(n, field, "not a simple polygon: " + *why);
    return std::nullopt;
  }
  return ring;
}

// The "features" list of a FeatureCollection, or nullopt with the error reported.
std::optional<YAML::Node> features_of(const Ctx& c, const YAML::Node& root) {
  if (!root.IsMap() || !child(root, "features").IsSequence()) {
    c.error(root, "features", "expected a GeoJSON FeatureCollection with a features list");
    return std::nullopt;
  }
  return child(root, "features");
}

// The leading number of a tag such as "12", "12.5 m" or "12m"; nullopt when there is none.
std::optional<double> leading_number(const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string list_ids(const std::vector<std::string>& ids) {
  std::string s;
  const std::size_t shown = std::min<std::size_t>(ids.size(), 10);
  for (std::size_t i = 0; i < shown; ++i) s += (i ? ", " : "") + ids[i];
  if (ids.size() > shown) s += ", ... (" + std::to_string(ids.size() - shown) + " more)";
  return s;
}

// ---------------------------------------------------------------------------------------------
// The loader.

class Loader {
 public:
  Loader(Diagnostics& diag, std::filesystem::path file)
      : diag_(diag), file_(std::move(file)), dir_(file_.parent_path()) {}

  std::optional<Scenario> load(const YAML::Node& root);

 private:
  Ctx ctx() const { return Ctx{&diag_, file_.string()}; }
  std::optional<std::filesystem::path> input_file(const Map& m, const std::string& key) const;

  void read_origin(const Map& top);
  void read_area(const Map& top);
  void read_city(const Map& top);
  void read_procedural(const Map& m);
  void read_geojson_city(const Map& m, const std::filesystem::path& file);
  void read_osm_city(const std::filesystem::path& file);
  void read_zones(const Map& top);
  void read_zone(const Ctx& c, const YAML::Node& n, const std::string& field);
  void read_zone_files(const Map& top);
  void read_geojson_zones(const Map& entry, const std::filesystem::path& file);
  void read_ed269_zones(const Map& entry, const std::filesystem::path& file);
  void read_echelons(const Map& top);
  void read_fleet(const Map& top);
  std::optional<traffic::Region> read_region(const Map& m, const std::string& key);
  void read_uav(const Map& top);
  void read_separation(const Map& top);
  void read_policy(const Map& top);
  void read_obstacles(const Map& top);
  void read_sim(const Map& top);
  void read_targets(const Map& top);
  std::optional<std::string> track_problem(const traffic::MovingTargetSpec& t) const;
  void read_outputs(const Map& top);
  void read_dds(const Map& top);
  std::optional<planner::TimeWindow> read_window(const Map& m, const std::string& key);
  std::optional<YAML::Node> load_json(const Map& m, const std::string& key,
                                      const std::filesystem::path& file);
  // An imported zone joins the airspace unless it lies wholly outside the area (then dropped,
  // said in a note) or its id is taken (an error at `at`).
  void add_imported_zone(const Ctx& c, const YAML::Node& at, const std::string& field,
                         planner::NoFlyZone z, std::vector<std::string>& dropped) {
    if (!zone_overlaps_area(z, s_.airspace.area)) {
      dropped.push_back(z.id);
    } else if (!zone_ids_.insert(z.id).second) {
      c.error(at, field, "duplicate zone id '" + z.id + "'");
    } else {
      s_.airspace.zones.push_back(std::move(z));
    }
  }
  void note_dropped(const std::vector<std::string>& ids, const char* what,
                    const std::filesystem::path& file);
  // Loads the FeatureCollection `file` (named by m[key]) and calls f(ctx, feature, field, index)
  // for each Feature object; reports the other items.
  template <class F>
  void for_each_feature(const Map& m, const std::string& key, const std::filesystem::path& file,
                        F f) {
    auto root = load_json(m, key, file);
    if (!root) return;
    const Ctx c{&diag_, file.string()};
    auto features = features_of(c, *root);
    if (!features) return;
    for (std::size_t i = 0; i < features->size(); ++i) {
      const YAML::Node feature = (*features)[i];
      const std::string field = index("features", i);
      if (!feature.IsMap()) {
        c.error(feature, field, "expected a Feature object, got " + describe(feature));
        continue;
      }
      f(c, feature, field, i);
    }
  }
  void note(std::string line) {
    spdlog::info("scenario {}: {}", file_.filename().string(), line);
    s_.notes.push_back(std::move(line));
  }
  Eigen::Vector2d lonlat_to_enu(double lon_deg, double lat_deg) const {
    return frame_->to_enu(lat_deg, lon_deg, 0.0).head<2>();
  }

  Diagnostics& diag_;
  std::filesystem::path file_, dir_;
  Scenario s_;
  std::optional<planner::LocalFrame> frame_;
  bool area_ok_ = true;
  std::set<std::string> zone_ids_;
};

std::optional<std::filesystem::path> Loader::input_file(const Map& m,
                                                        const std::string& key) const {
  std::string rel;
  m.string(key, rel);
  if (rel.empty()) return std::nullopt;
  std::filesystem::path p(rel);
  if (p.is_relative()) p = dir_ / p;
  p = p.lexically_normal();
  std::error_code ec;
  if (!std::filesystem::is_regular_file(p, ec)) {
    m.error(key, "file not found: " + p.string());
    return std::nullopt;
  }
  return p;
}

std::optional<Scenario> Loader::load(const YAML::Node& root) {
  const Map top(ctx(), root, "",
                {"name",          "seed",       "origin",           "area",
                 "city",          "zones",      "zone_files",       "zone_buffer_m",
                 "zone_margin_m", "echelons",   "resolution_m",     "fleet",
                 "uav",           "separation", "echelon_policy",   "avoidance",
                 "obstacles",     "targets",    "target_tracking",  "sim",
                 "outputs",       "dds",        "building_margin_m"});
  if (!root.IsDefined() || root.IsNull()) {
    diag_.add(file_.string(), YAML::Mark::null_mark(), "(top level)", "the scenario is empty");
    return std::nullopt;
  }
  if (!top.ok()) return std::nullopt;
  s_.file = file_;
  s_.name = file_.stem().string();
  top.string("name", s_.name);
  top.seed("seed", s_.seed);
  s_.fleet.seed = derive_seed(s_.seed, "fleet");
  s_.city.seed = derive_seed(s_.seed, "city");
  s_.sim.gps_seed = derive_seed(s_.seed, "gps");

  read_origin(top);
  read_area(top);
  top.number("zone_buffer_m", s_.airspace.zone_buffer_m, kNonNegative);
  // Scenarios plan with a tracking margin unless they say otherwise (AirspaceSpec's own default
  // is 0: the planner's contract is the buffer as given).
  s_.airspace.zone_margin_m = kZoneMarginDefault_m;
  top.number("zone_margin_m", s_.airspace.zone_margin_m, Range{0, 50, false, false});
  // Buildings: no margin unless the scenario asks (the shipped goldens fly without one).
  top.number("building_margin_m", s_.airspace.building_margin_m, Range{0, 20, false, false});
  top.number("resolution_m", s_.airspace.resolution_m, Range{0, 50, true, false});
  read_uav(top);  // before the city: buildings are inflated by the UAV radius
  // With a broken origin or area the sections below are still checked (every error at once),
  // against a stand-in frame; the outcome is discarded anyway.
  if (!frame_) frame_.emplace(planner::GeoOrigin{});
  read_city(top);
  read_zones(top);
  read_zone_files(top);
  if (area_ok_) {
    // The planner cuts dense grids from the map: bound the voxel count of the whole volume.
    const auto& a = s_.airspace.area;
    const double res = s_.airspace.resolution_m;
    const double voxels = std::ceil((a.max_e_m - a.min_e_m) / res) *
                          std::ceil((a.max_n_m - a.min_n_m) / res) * std::ceil(a.max_alt_m / res);
    if (voxels > kMaxVoxels) {
      top.error("resolution_m", "too fine for this area: " + fmt(voxels) + " voxels (at most " +
                                    fmt(kMaxVoxels) + ")");
    }
  }
  read_echelons(top);
  read_fleet(top);
  read_separation(top);
  read_policy(top);
  read_obstacles(top);
  read_sim(top);
  read_targets(top);
  read_outputs(top);
  read_dds(top);
  if (diag_.total > 0) return std::nullopt;
  return std::move(s_);
}

void Loader::read_origin(const Map& top) {
  top.required("origin");
  if (!top.has("origin")) return;
  const Map m(ctx(), top["origin"], "origin", {"lat_deg", "lon_deg", "ground_height_m"});
  m.required("lat_deg");
  m.required("lon_deg");
  const std::size_t before = diag_.total;
  auto& o = s_.airspace.origin;
  m.number("lat_deg", o.lat_deg, between(-90, 90));
  m.number("lon_deg", o.lon_deg, between(-180, 180));
  // From the Dead Sea shore to the highest towns, with margin for ellipsoidal vs sea level.
  m.number("ground_height_m", o.ground_height_m, between(-1000, 9000));
  if (m.ok() && diag_.total == before && m.has("lat_deg") && m.has("lon_deg")) frame_.emplace(o);
}

void Loader::read_area(const Map& top) {
  top.required("area");
  if (!top.has("area")) {
    area_ok_ = false;
    return;
  }
  const Map m(ctx(), top["area"], "area",
              {"size_m", "min_e_m", "min_n_m", "max_e_m", "max_n_m", "max_alt_m"});
  if (!m.ok()) {
    area_ok_ = false;
    return;
  }
  const std::size_t before = diag_.total;
  auto& a = s_.airspace.area;
  const bool corners = m.has("min_e_m") || m.has("min_n_m") || m.has("max_e_m") || m.has("max_n_m");
  if (m.has("size_m") && corners) {
    m.error("size_m", "give either size_m (centred on the origin) or min/max corners, not both");
  } else if (m.has("size_m")) {
    const YAML::Node n = m["size_m"];
    std::optional<std::vector<double>> wh;
    if (n.IsScalar()) {
      if (auto v = as_number(m.ctx(), n, m.path("size_m"), kPositive)) wh = {*v, *v};
    } else {
      wh = as_numbers(m.ctx(), n, m.path("size_m"), 2, kPositive);
    }
    if (wh) {
      a.min_e_m = -0.5 * (*wh)[0], a.max_e_m = 0.5 * (*wh)[0];
      a.min_n_m = -0.5 * (*wh)[1], a.max_n_m = 0.5 * (*wh)[1];
    }
  } else if (corners) {
    for (const char* k : {"min_e_m", "min_n_m", "max_e_m", "max_n_m"}) m.required(k);
    m.number("min_e_m", a.min_e_m, between(-1e6, 1e6));
    m.number("min_n_m", a.min_n_m, between(-1e6, 1e6));
    m.number("max_e_m", a.max_e_m, between(-1e6, 1e6));
    m.number("max_n_m", a.max_n_m, between(-1e6, 1e6));
    if (diag_.total == before && !(a.max_e_m > a.min_e_m && a.max_n_m > a.min_n_m)) {
      m.error("max_e_m", "empty area: max_e_m must exceed min_e_m and max_n_m exceed min_n_m");
    }
  } else {
    m.error("size_m", "required: size_m or the min/max corners");
  }
  m.number("max_alt_m", a.max_alt_m, Range{0, 10000, true, false});
  area_ok_ = m.ok() && diag_.total == before;
}

void Loader::read_city(const Map& top) {
  if (!top.has("city")) return;
  const Map m(ctx(), top["city"], "city",
              {"procedural", "geojson", "osm", "default_height_m", "level_height_m"});
  if (!m.ok()) return;
  if (m.has("procedural") + m.has("geojson") + m.has("osm") != 1) {
    m.ctx().error(m.node(), "city", "give exactly one of procedural, geojson or osm");
    return;
  }
  if (m.has("procedural")) {
    if (m.has("default_height_m") || m.has("level_height_m")) {
      m.error(m.has("default_height_m") ? "default_height_m" : "level_height_m",
              "only for an imported (geojson or osm) city");
    }
    read_procedural(
        Map(ctx(), m["procedural"], m.path("procedural"),
            {"seed", "block_m", "street_m", "lots_per_side", "setback_m", "height_min_m",
             "height_max_m", "height_median_m", "height_sigma", "fill"}));
    return;
  }
  m.number("default_height_m", s_.default_building_height_m, kPositive);
  m.number("level_height_m", s_.level_height_m, kPositive);
  if (m.has("geojson")) {
    if (auto f = input_file(m, "geojson")) read_geojson_city(m, *f);
  } else if (auto f = input_file(m, "osm")) {
    read_osm_city(*f);
  }
}

// OSM is third-party data: a footprint that is not a simple polygon is skipped and said in a
// note rather than failing the scenario (a GeoJSON city is the user's own and is held to it).
void Loader::read_osm_city(const std::filesystem::path& file) {
  auto extract = read_osm_buildings(file);
  if (!extract) {
    diag_.add_raw(extract.error());
    return;
  }
  s_.city_file = file;
  std::vector<std::string> dropped, invalid;
  std::size_t defaulted = 0;
  for (const auto& w : extract->buildings) {
    planner::Building b;
    b.id = "way/" + std::to_string(w.way_id);
    planner::Ring ring;
    for (std::size_t i = 0; i + 1 < w.lat_lon_deg.size(); ++i) {
      ring.push_back(lonlat_to_enu(w.lat_lon_deg[i].second, w.lat_lon_deg[i].first));
    }
    if (auto why = planner::ring_problem(ring)) {
      invalid.push_back(b.id + " (line " + std::to_string(w.line) + ": " + *why + ")");
      continue;
    }
    if (!box_of(ring).overlaps(s_.airspace.area)) {
      dropped.push_back(b.id);
      continue;
    }
    // 0 stands for "absent or unusable".
    const double h = w.height ? leading_number(*w.height).value_or(0) : 0;
    const double l = w.levels ? leading_number(*w.levels).value_or(0) : 0;
    if (h > 0) {
      b.height_m = h;
    } else if (l > 0) {
      b.height_m = l * s_.level_height_m;
    } else {
      b.height_m = s_.default_building_height_m;
      ++defaulted;
    }
    b.footprint.outer = std::move(ring);
    s_.airspace.buildings.push_back(std::move(b));
  }
  note_dropped(dropped, "building footprint(s)", file);
  const std::string name = file.filename().string();
  if (!invalid.empty()) {
    note(std::to_string(invalid.size()) + " building footprint(s) of " + name +
         " skipped, not simple polygons: " + list_ids(invalid));
  }
  if (defaulted > 0) {
    note(std::to_string(defaulted) + " building(s) of " + name +
         " without a usable height or building:levels got city.default_height_m (" +
         fmt(s_.default_building_height_m) + " m)");
  }
  if (extract->open_ways + extract->incomplete_ways + extract->relations > 0) {
    note(name + ": not imported: " + std::to_string(extract->open_ways) + " unclosed and " +
         std::to_string(extract->incomplete_ways) +
         " incomplete building ways (nodes outside the extract), " +
         std::to_string(extract->relations) + " building multipolygon relations");
  }
}

void Loader::read_procedural(const Map& m) {
  if (!m.ok()) return;
  const std::size_t before = diag_.total;
  auto& c = s_.city;
  s_.procedural = true;
  m.seed("seed", c.seed);
  m.number("block_m", c.block_m, between(1, 10000));
  m.number("street_m", c.street_m, between(1, 1000));
  m.integer("lots_per_side", c.lots_per_side, 1, 16);
  m.number("setback_m", c.setback_m, kNonNegative);
  m.number("height_min_m", c.height_min_m, kPositive);
  m.number("height_max_m", c.height_max_m, kPositive);
  m.number("height_median_m", c.height_median_m, kPositive);
  m.number("height_sigma", c.height_sigma, between(0, 5));
  m.number("fill", c.fill, between(0, 1));
  if (diag_.total != before) return;
  if (c.height_min_m > c.height_max_m) {
    m.error("height_min_m", "must not exceed height_max_m (" + fmt(c.height_max_m) + ")");
  }
  if (2 * c.setback_m >= c.block_m / c.lots_per_side) {
    m.error("setback_m",
            "leaves no room for a building: 2 x setback_m must be below the lot edge "
            "(block_m / lots_per_side = " +
                fmt(c.block_m / c.lots_per_side) + ")");
  }
  if (diag_.total != before || !area_ok_) return;
  s_.airspace.buildings = generate_city(c, s_.airspace.area);
}

std::optional<YAML::Node> Loader::load_json(const Map& m, const std::string& key,
                                            const std::filesystem::path& file) {
  // GeoJSON is JSON, and JSON is YAML: yaml-cpp's parser gives every node its line and column.
  try {
    return YAML::LoadFile(file.string());
  } catch (const YAML::ParserException& e) {
    diag_.add(file.string(), e.mark, "(json)", e.msg);
  } catch (const YAML::Exception& e) {
    m.error(key, std::string("cannot read ") + file.string() + ": " + e.what());
  }
  return std::nullopt;
}

// Leading number of a GeoJSON property that may be a number or a string such as "12 m".
std::optional<double> property_number(const YAML::Node& n) {
  if (!n.IsDefined() || !n.IsScalar()) return std::nullopt;
  return leading_number(n.Scalar());
}

// Calls f(ctx, polygon_rings_node, field, part) for each polygon of a Polygon or MultiPolygon
// feature; reports other geometry types.
template <class F>
void for_each_polygon(const Ctx& c, const YAML::Node& feature, const std::string& field, F f) {
  const YAML::Node g = child(feature, "geometry");
  const std::string gf = join(field, "geometry");
  if (!g.IsMap()) {
    c.error(g.IsDefined() ? g : feature, gf, "expected a geometry object, got " + describe(g));
    return;
  }
  const YAML::Node type = child(g, "type");
  const YAML::Node coords = child(g, "coordinates");
  const std::string t = type.IsScalar() ? type.Scalar() : "";
  if (!coords.IsSequence()) {
    c.error(coords.IsDefined() ? coords : g, join(gf, "coordinates"), "expected a list");
    return;
  }
  if (t == "Polygon") {
    f(coords, join(gf, "coordinates"), -1);
  } else if (t == "MultiPolygon") {
    for (std::size_t i = 0; i < coords.size(); ++i) {
      f(coords[i], index(join(gf, "coordinates"), i), static_cast<int>(i));
    }
  } else {
    c.error(type.IsDefined() ? type : g, join(gf, "type"),
            "expected Polygon or MultiPolygon, got " + describe(type));
  }
}

// The polygon (outer ring and holes) of GeoJSON rings in lon/lat degrees; an empty outer ring
// when it lies wholly outside `cull`.
template <class F>
std::optional<planner::Polygon> read_lonlat_polygon(const Ctx& c, const YAML::Node& rings,
                                                    const std::string& field, F to_enu,
                                                    const planner::Area* cull) {
  if (!rings.IsSequence() || rings.size() == 0) {
    c.error(rings, field, "expected a list of rings, got " + describe(rings));
    return std::nullopt;
  }
  planner::Polygon poly;
  for (std::size_t r = 0; r < rings.size(); ++r) {
    auto ring = read_ring(c, rings[r], index(field, r), between(-180, 180), between(-90, 90),
                          to_enu, r == 0 ? cull : nullptr);
    if (!ring) return std::nullopt;
    if (r == 0 && ring->empty()) return poly;  // outside: the caller drops it
    if (r == 0) {
      poly.outer = std::move(*ring);
    } else {
      poly.holes.push_back(std::move(*ring));
    }
  }
  return poly;
}

std::string feature_id(const YAML::Node& feature, const std::string& fallback) {
  const YAML::Node id = child(feature, "id");
  if (id.IsScalar() && !id.Scalar().empty()) return id.Scalar();
  const YAML::Node props = child(feature, "properties");
  if (props.IsMap()) {
    for (const char* k : {"id", "@id", "name"}) {
      if (child(props, k).IsScalar() && !child(props, k).Scalar().empty())
        return child(props, k).Scalar();
    }
  }
  return fallback;
}

void Loader::note_dropped(const std::vector<std::string>& ids, const char* what,
                          const std::filesystem::path& file) {
  if (ids.empty()) return;
  note(std::to_string(ids.size()) + " " + what + " of " + file.filename().string() +
       " outside the area dropped: " + list_ids(ids));
}

void Loader::read_geojson_city(const Map& m, const std::filesystem::path& file) {
  s_.city_file = file;
  std::vector<std::string> dropped;
  auto to_enu = [this](double lon, double lat) { return lonlat_to_enu(lon, lat); };
  for_each_feature(
      m, "geojson", file,
      [&](const Ctx& c, const YAML::Node& feature, const std::string& field, std::size_t i) {
        const YAML::Node props = child(feature, "properties");
        double height_m = s_.default_building_height_m;
        if (props.IsMap() && child(props, "height").IsDefined() &&
            !child(props, "height").IsNull()) {
          auto h = property_number(child(props, "height"));
          if (!h || *h <= 0) {
            c.error(child(props, "height"), join(field, "properties.height"),
                    "must be a positive height in metres, got " + describe(child(props, "height")));
            return;
          }
          height_m = *h;
        } else if (props.IsMap() && child(props, "building:levels").IsDefined() &&
                   !child(props, "building:levels").IsNull()) {
          auto l = property_number(child(props, "building:levels"));
          if (!l || *l <= 0) {
            c.error(child(props, "building:levels"), join(field, "properties.building:levels"),
                    "must be a positive number of levels, got " +
                        describe(child(props, "building:levels")));
            return;
          }
          height_m = *l * s_.level_height_m;
        }
        const std::string id = feature_id(feature, "building-" + std::to_string(i));
        for_each_polygon(c, feature, field,
                         [&](const YAML::Node& rings, const std::string& f, int part) {
                           auto poly = read_lonlat_polygon(c, rings, f, to_enu, &s_.airspace.area);
                           if (!poly) return;
                           planner::Building b;
                           b.id = part < 0 ? id : id + "#" + std::to_string(part);
                           if (!box_of(poly->outer).overlaps(s_.airspace.area)) {
                             dropped.push_back(b.id);
                             return;
                           }
                           b.footprint = std::move(*poly);
                           b.height_m = height_m;
                           s_.airspace.buildings.push_back(std::move(b));
                         });
      });
  note_dropped(dropped, "building footprint(s)", file);
}

std::optional<planner::TimeWindow> Loader::read_window(const Map& m, const std::string& key) {
  if (!m.has(key)) return std::nullopt;
  const Map w(m.ctx(), m[key], m.path(key), {"start_s", "end_s"});
  if (!w.ok()) return std::nullopt;
  const std::size_t before = diag_.total;
  planner::TimeWindow tw;
  w.number("start_s", tw.start_s, kNonNegative);
  w.number("end_s", tw.end_s, kNonNegative);
  if (diag_.total != before) return std::nullopt;
  if (!(tw.end_s > tw.start_s)) {
    w.error("end_s", "must be after start_s (" + fmt(tw.start_s) + "), got " + fmt(tw.end_s));
    return std::nullopt;
  }
  return tw;
}

void Loader::read_zones(const Map& top) {
  if (!top.has("zones")) return;
  const YAML::Node zs = top["zones"];
  if (!zs.IsSequence()) {
    top.error("zones", "expected a list of zones, got " + describe(zs));
    return;
  }
  for (std::size_t i = 0; i < zs.size(); ++i) read_zone(ctx(), zs[i], index("zones", i));
}

void Loader::read_zone(const Ctx& c, const YAML::Node& n, const std::string& field) {
  const Map m(c, n, field,
              {"id", "polygon_m", "polygon_lat_lon_deg", "center_m", "center_lat_lon_deg",
               "radius_m", "floor_m", "ceiling_m", "active"});
  if (!m.ok()) return;
  const std::size_t before = diag_.total;
  planner::NoFlyZone z;
  z.id = "zone-" + std::to_string(s_.airspace.zones.size());
  m.string("id", z.id);
  const int shapes = m.has("polygon_m") + m.has("polygon_lat_lon_deg") + m.has("center_m") +
                     m.has("center_lat_lon_deg");
  if (shapes != 1) {
    c.error(n, field,
            shapes == 0 ? "needs a shape: polygon_m, polygon_lat_lon_deg, center_m or "
                          "center_lat_lon_deg (with radius_m)"
                        : "give only one shape of polygon_m, polygon_lat_lon_deg, center_m, "
                          "center_lat_lon_deg");
    return;
  }
  if (m.has("polygon_m") || m.has("polygon_lat_lon_deg")) {
    if (m.has("radius_m"))
      m.error("radius_m", "only for a circle (center_m or center_lat_lon_deg)");
    std::optional<planner::Ring> ring;
    if (m.has("polygon_m")) {
      ring =
          read_ring(c, m["polygon_m"], m.path("polygon_m"), between(-1e6, 1e6), between(-1e6, 1e6),
                    [](double e, double nn) { return Eigen::Vector2d(e, nn); });
    } else {
      ring = read_ring(c, m["polygon_lat_lon_deg"], m.path("polygon_lat_lon_deg"), between(-90, 90),
                       between(-180, 180),
                       [this](double lat, double lon) { return lonlat_to_enu(lon, lat); });
    }
    if (!ring) return;
    z.shape = planner::NoFlyZone::Shape::kPolygon;
    z.polygon.outer = std::move(*ring);
  } else {
    z.shape = planner::NoFlyZone::Shape::kCircle;
    m.required("radius_m");
    m.number("radius_m", z.radius_m, kPositive);
    if (m.has("center_m")) {
      auto v = as_numbers(c, m["center_m"], m.path("center_m"), 2, between(-1e6, 1e6));
      if (v) z.center_m = {(*v)[0], (*v)[1]};
    } else {
      const YAML::Node cn = m["center_lat_lon_deg"];
      const std::string f = m.path("center_lat_lon_deg");
      if (!cn.IsSequence() || cn.size() != 2) {
        c.error(cn, f, "expected [lat, lon] in degrees, got " + describe(cn));
      } else {
        auto lat = as_number(c, cn[0], index(f, 0), between(-90, 90));
        auto lon = as_number(c, cn[1], index(f, 1), between(-180, 180));
        if (lat && lon) z.center_m = lonlat_to_enu(*lon, *lat);
      }
    }
  }
  m.number("floor_m", z.floor_m, kNonNegative);
  m.number("ceiling_m", z.ceiling_m, kPositive);
  if (diag_.total == before && !(z.ceiling_m > z.floor_m)) {
    m.error(
        m.has("floor_m") ? "floor_m" : "ceiling_m",
        "floor (" + fmt(z.floor_m) + " m) must be below the ceiling (" + fmt(z.ceiling_m) + " m)");
  }
  z.active = read_window(m, "active");
  if (diag_.total != before) return;
  if (area_ok_ && !zone_overlaps_area(z, s_.airspace.area)) {
    c.error(n, field, "zone '" + z.id + "' lies entirely outside the area");
    return;
  }
  if (!zone_ids_.insert(z.id).second) {
    m.error("id", "duplicate zone id '" + z.id + "'");
    return;
  }
  s_.airspace.zones.push_back(std::move(z));
}

void Loader::read_zone_files(const Map& top) {
  if (!top.has("zone_files")) return;
  const YAML::Node zs = top["zone_files"];
  if (!zs.IsSequence()) {
    top.error("zone_files",
              "expected a list of {file, format, floor_m, ceiling_m}, got " + describe(zs));
    return;
  }
  for (std::size_t i = 0; i < zs.size(); ++i) {
    const Map m(ctx(), zs[i], index("zone_files", i),
                {"file", "format", "floor_m", "ceiling_m", "active"});
    if (!m.ok()) continue;
    m.required("file");
    std::string format = "geojson";
    m.string("format", format);
    if (format != "geojson" && format != "ed269") {
      m.error("format", "must be geojson or ed269, got '" + format + "'");
      continue;
    }
    auto f = input_file(m, "file");
    if (!f) continue;
    if (format == "geojson") {
      read_geojson_zones(m, *f);
    } else {
      read_ed269_zones(m, *f);
    }
  }
}

void Loader::read_geojson_zones(const Map& entry, const std::filesystem::path& file) {
  const std::size_t before = diag_.total;
  double floor_m = 0, ceiling_m = s_.airspace.area.max_alt_m;
  entry.number("floor_m", floor_m, kNonNegative);
  entry.number("ceiling_m", ceiling_m, kPositive);
  auto window = read_window(entry, "active");
  if (diag_.total != before) return;
  std::vector<std::string> dropped;
  auto to_enu = [this](double lon, double lat) { return lonlat_to_enu(lon, lat); };
  for_each_feature(
      entry, "file", file,
      [&](const Ctx& c, const YAML::Node& feature, const std::string& field, std::size_t i) {
        // Per-feature limits override the file's.
        double fl = floor_m, ce = ceiling_m;
        const YAML::Node props = child(feature, "properties");
        if (props.IsMap()) {
          if (child(props, "floor_m").IsDefined()) {
            if (auto v = as_number(c, child(props, "floor_m"), join(field, "properties.floor_m"),
                                   kNonNegative))
              fl = *v;
          }
          if (child(props, "ceiling_m").IsDefined()) {
            if (auto v = as_number(c, child(props, "ceiling_m"),
                                   join(field, "properties.ceiling_m"), kPositive))
              ce = *v;
          }
        }
        if (!(ce > fl)) {
          c.error(feature, field,
                  "floor (" + fmt(fl) + " m) must be below the ceiling (" + fmt(ce) + " m)");
          return;
        }
        const std::string id = feature_id(feature, file.stem().string() + "-" + std::to_string(i));
        for_each_polygon(c, feature, field,
                         [&](const YAML::Node& rings, const std::string& f, int part) {
                           auto poly = read_lonlat_polygon(c, rings, f, to_enu, &s_.airspace.area);
                           if (!poly) return;
                           planner::NoFlyZone z;
                           z.id = part < 0 ? id : id + "#" + std::to_string(part);
                           z.shape = planner::NoFlyZone::Shape::kPolygon;
                           z.polygon = std::move(*poly);
                           z.floor_m = fl;
                           z.ceiling_m = ce;
                           z.active = window;
                           add_imported_zone(c, feature, field, std::move(z), dropped);
                         });
      });
  note_dropped(dropped, "zone(s)", file);
}

// EUROCAE ED-269 UASZoneList: polygons and circles with lower/upper limits in M or FT. Only AGL
// limits map onto the scenario's heights above ground; AMSL/WGS84 limits are converted with the
// origin's ground height (exact for a flat ground at the origin's height).
void Loader::read_ed269_zones(const Map& entry, const std::filesystem::path& file) {
  auto root = load_json(entry, "file", file);
  if (!root) return;
  const Ctx c{&diag_, file.string()};
  const YAML::Node list = child(*root, "UASZoneList");
  if (!root->IsMap() || !list.IsSequence()) {
    c.error(*root, "UASZoneList", "expected an ED-269 document with a UASZoneList list");
    return;
  }
  std::vector<std::string> dropped;
  auto to_enu = [this](double lon, double lat) { return lonlat_to_enu(lon, lat); };
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node zn = list[i];
    const std::string field = index("UASZoneList", i);
    const YAML::Node geoms = child(zn, "geometry");
    if (!zn.IsMap() || !geoms.IsSequence()) {
      c.error(zn, field, "expected a zone with a geometry list");
      continue;
    }
    const std::string id = child(zn, "identifier").IsScalar() ? child(zn, "identifier").Scalar()
                                                              : "ed269-" + std::to_string(i);
    for (std::size_t g = 0; g < geoms.size(); ++g) {
      const YAML::Node geom = geoms[g];
      const std::string gf = index(join(field, "geometry"), g);
      const std::string uom =
          child(geom, "uomDimensions").IsScalar() ? child(geom, "uomDimensions").Scalar() : "M";
      if (uom != "M" && uom != "FT") {
        c.error(child(geom, "uomDimensions"), join(gf, "uomDimensions"),
                "must be M or FT, got " + uom);
        continue;
      }
      const double unit_m = uom == "FT" ? 0.3048 : 1.0;
      auto limit = [&](const char* key, const char* ref_key,
                       double absent) -> std::optional<double> {
        const YAML::Node v = child(geom, key);
        if (!v.IsDefined() || v.IsNull()) return absent;
        auto x = property_number(v);
        if (!x) {
          c.error(v, join(gf, key), "expected a number, got " + describe(v));
          return std::nullopt;
        }
        double h = *x * unit_m;
        const YAML::Node ref = child(geom, ref_key);
        if (ref.IsScalar() && ref.Scalar() != "AGL") h -= s_.airspace.origin.ground_height_m;
        return std::max(0.0, h);
      };
      auto lo = limit("lowerLimit", "lowerVerticalReference", 0.0);
      auto hi = limit("upperLimit", "upperVerticalReference", 1e4);
      if (!lo || !hi) continue;
      if (!(*hi > *lo)) {
        c.error(geom, gf,
                "lower limit (" + fmt(*lo) + " m) must be below the upper (" + fmt(*hi) + " m)");
        continue;
      }
      planner::NoFlyZone z;
      z.id = geoms.size() == 1 ? id : id + "#" + std::to_string(g);
      z.floor_m = *lo;
      z.ceiling_m = *hi;
      const YAML::Node hp = child(geom, "horizontalProjection");
      const std::string hf = join(gf, "horizontalProjection");
      const std::string type = child(hp, "type").IsScalar() ? child(hp, "type").Scalar() : "";
      if (type == "Polygon") {
        auto poly = read_lonlat_polygon(c, child(hp, "coordinates"), join(hf, "coordinates"),
                                        to_enu, &s_.airspace.area);
        if (!poly) continue;
        z.shape = planner::NoFlyZone::Shape::kPolygon;
        z.polygon = std::move(*poly);
      } else if (type == "Circle") {
        const YAML::Node cn = child(hp, "center");
        const YAML::Node rn = child(hp, "radius");
        if (!rn.IsDefined()) {
          c.error(hp, join(hf, "radius"), "required key is missing");
          continue;
        }
        auto r = as_number(c, rn, join(hf, "radius"), kPositive);
        if (!cn.IsSequence() || cn.size() != 2) {
          c.error(hp, join(hf, "center"), "expected [lon, lat]");
          continue;
        }
        auto lon = as_number(c, cn[0], index(join(hf, "center"), 0), between(-180, 180));
        auto lat = as_number(c, cn[1], index(join(hf, "center"), 1), between(-90, 90));
        if (!r || !lon || !lat) continue;
        z.shape = planner::NoFlyZone::Shape::kCircle;
        z.center_m = lonlat_to_enu(*lon, *lat);
        z.radius_m = *r * unit_m;
      } else {
        c.error(hp.IsDefined() ? hp : geom, join(hf, "type"), "expected Polygon or Circle");
        continue;
      }
      add_imported_zone(c, geom, gf, std::move(z), dropped);
    }
  }
  note_dropped(dropped, "zone(s)", file);
}

void Loader::read_echelons(const Map& top) {
  auto& ech = s_.airspace.echelons;
  const double top_m = s_.airspace.area.max_alt_m;
  if (!top.has("echelons")) {
    for (int i = 0; i < 5; ++i) ech.push_back({60.0 + 12.0 * i, 72.0 + 12.0 * i});
    if (area_ok_ && top_m < 120) {
      top.error("area", "the default echelons reach 120 m, above area.max_alt_m (" + fmt(top_m) +
                            "); raise it or give echelons");
    }
    return;
  }
  const YAML::Node n = top["echelons"];
  if (!n.IsSequence() || n.size() == 0) {
    top.error("echelons", "expected a non-empty list of [floor_m, ceiling_m], got " + describe(n));
    return;
  }
  if (n.size() > 255) {  // DDS carries the echelon as uint8
    top.error("echelons", "at most 255 echelons, got " + std::to_string(n.size()));
    return;
  }
  for (std::size_t i = 0; i < n.size(); ++i) {
    const std::string f = index("echelons", i);
    auto v = as_numbers(ctx(), n[i], f, 2, kNonNegative);
    if (!v) continue;
    const planner::Echelon e{(*v)[0], (*v)[1]};
    if (!(e.ceiling_m > e.floor_m)) {
      ctx().error(n[i], f,
                  "floor (" + fmt(e.floor_m) + " m) must be below the ceiling (" +
                      fmt(e.ceiling_m) + " m)");
      continue;
    }
    if (area_ok_ && e.ceiling_m > top_m) {
      ctx().error(n[i], f,
                  "ceiling " + fmt(e.ceiling_m) + " m is above the map's top (area." +
                      "max_alt_m = " + fmt(top_m) + ")");
      continue;
    }
    if (!ech.empty() && e.floor_m < ech.back().ceiling_m) {
      ctx().error(n[i], f,
                  "overlaps or is below the previous echelon [" + fmt(ech.back().floor_m) + ", " +
                      fmt(ech.back().ceiling_m) +
                      "]: list echelons from lowest to highest, without overlap");
      continue;
    }
    ech.push_back(e);
  }
}

std::optional<traffic::Region> Loader::read_region(const Map& m, const std::string& key) {
  if (!m.has(key)) return traffic::Region{};
  const Map r(m.ctx(), m[key], m.path(key), {"min_e_m", "min_n_m", "max_e_m", "max_n_m"});
  if (!r.ok()) return std::nullopt;
  const std::size_t before = diag_.total;
  traffic::Region g;
  for (const char* k : {"min_e_m", "min_n_m", "max_e_m", "max_n_m"}) r.required(k);
  r.number("min_e_m", g.min_e_m);
  r.number("min_n_m", g.min_n_m);
  r.number("max_e_m", g.max_e_m);
  r.number("max_n_m", g.max_n_m);
  if (diag_.total != before) return std::nullopt;
  if (g.empty()) {
    m.error(key, "empty region: max_e_m must exceed min_e_m and max_n_m exceed min_n_m");
    return std::nullopt;
  }
  const auto& a = s_.airspace.area;
  if (area_ok_ && (g.min_e_m < a.min_e_m || g.max_e_m > a.max_e_m || g.min_n_m < a.min_n_m ||
                   g.max_n_m > a.max_n_m)) {
    m.error(key, "region must lie inside the area [" + fmt(a.min_e_m) + ", " + fmt(a.max_e_m) +
                     "] x [" + fmt(a.min_n_m) + ", " + fmt(a.max_n_m) + "] m");
    return std::nullopt;
  }
  return g;
}

void Loader::read_fleet(const Map& top) {
  const Map m(ctx(), top["fleet"], "fleet",
              {"count", "seed", "spawn_region", "destination_region", "departure_window_s",
               "departures", "cruise_speed_mps", "min_trip_m", "planner", "destination_targets"});
  if (!m.ok()) return;
  auto& f = s_.fleet;
  m.integer("count", f.count, 0, 10'000'000);
  m.seed("seed", f.seed);
  auto spawn = read_region(m, "spawn_region");
  auto dest = read_region(m, "destination_region");
  if (spawn) f.spawn_region = *spawn;
  if (dest) f.destination_region = *dest;
  if (m.has("departure_window_s")) {
    if (auto w = as_numbers(m.ctx(), m["departure_window_s"], m.path("departure_window_s"), 2,
                            kNonNegative)) {
      if ((*w)[1] < (*w)[0]) {
        m.error("departure_window_s",
                "end (" + fmt((*w)[1]) + " s) is before start (" + fmt((*w)[0]) + " s)");
      } else {
        f.departure_start_s = (*w)[0], f.departure_end_s = (*w)[1];
      }
    }
  }
  if (m.has("departures")) {
    std::string d;
    m.string("departures", d);
    if (auto p = traffic::departure_process_from_string(d)) {
      f.departures = *p;
    } else if (!d.empty()) {
      m.error("departures", "must be uniform or poisson, got '" + d + "'");
    }
  }
  if (m.has("cruise_speed_mps")) {
    if (auto v =
            as_numbers(m.ctx(), m["cruise_speed_mps"], m.path("cruise_speed_mps"), 2, kPositive)) {
      if ((*v)[1] < (*v)[0]) {
        m.error("cruise_speed_mps",
                "max (" + fmt((*v)[1]) + ") is below min (" + fmt((*v)[0]) + ")");
      } else {
        f.cruise_speed_min_mps = (*v)[0], f.cruise_speed_max_mps = (*v)[1];
      }
    }
  }
  m.number("min_trip_m", f.min_trip_m, kNonNegative);
  if (m.has("planner")) {
    std::string name;
    m.string("planner", name);
    if (std::find(std::begin(kPlannerNames), std::end(kPlannerNames), name) !=
        std::end(kPlannerNames)) {
      f.planner = name;
    } else if (!name.empty()) {
      std::string list;
      for (auto n : kPlannerNames) list += (list.empty() ? "" : ", ") + std::string(n);
      m.error("planner", "unknown planner '" + name + "' (one of " + list + ")");
    }
  }
  // Cross-field rules on the values that parsed (the others keep their defaults).
  if (f.cruise_speed_max_mps > s_.uav.max_speed_mps) {
    m.error("cruise_speed_mps", "max cruise speed " + fmt(f.cruise_speed_max_mps) +
                                    " m/s exceeds uav.max_speed_mps (" + fmt(s_.uav.max_speed_mps) +
                                    ")");
  }
  // The longest possible trip: between the farthest corners of the two regions.
  if (area_ok_) {
    const auto& a = s_.airspace.area;
    const traffic::Region whole{a.min_e_m, a.min_n_m, a.max_e_m, a.max_n_m};
    const auto& sr = f.spawn_region.empty() ? whole : f.spawn_region;
    const auto& dr = f.destination_region.empty() ? whole : f.destination_region;
    const double de =
        std::max(std::abs(dr.max_e_m - sr.min_e_m), std::abs(sr.max_e_m - dr.min_e_m));
    const double dn =
        std::max(std::abs(dr.max_n_m - sr.min_n_m), std::abs(sr.max_n_m - dr.min_n_m));
    if (f.count > 0 && f.min_trip_m >= std::hypot(de, dn)) {
      m.error("min_trip_m",
              "no trip can be that long: the farthest points of the spawn and "
              "destination regions are " +
                  fmt(std::hypot(de, dn)) + " m apart");
    }
  }
}

void Loader::read_uav(const Map& top) {
  const Map m(ctx(), top["uav"], "uav",
              {"radius_m", "mass_kg", "max_speed_mps", "max_accel_mps2", "max_climb_mps",
               "max_descent_mps", "max_path_pitch_deg", "acceptance_radius_m"});
  if (!m.ok()) return;
  auto& u = s_.uav;
  m.number("radius_m", u.radius_m, Range{0, 20, true, false});
  m.number("mass_kg", u.mass_kg, Range{0, 1000, true, false});
  m.number("max_speed_mps", u.max_speed_mps, Range{0, 150, true, false});
  m.number("max_accel_mps2", u.max_accel_mps2, Range{0, 100, true, false});
  m.number("max_climb_mps", u.max_climb_mps, Range{0, 50, true, false});
  m.number("max_descent_mps", u.max_descent_mps, Range{0, 50, true, false});
  double pitch_deg = u.max_path_pitch_rad / kDegToRad;
  m.number("max_path_pitch_deg", pitch_deg, Range{0, 90, true, false});
  u.max_path_pitch_rad = pitch_deg * kDegToRad;
  m.number("acceptance_radius_m", u.acceptance_radius_m, between(1, 2));
  s_.airspace.uav_radius_m = u.radius_m;
}

void Loader::read_separation(const Map& top) {
  const Map m(ctx(), top["separation"], "separation",
              {"rpz_m", "hpz_m", "lookahead_s", "interval_s", "hysteresis_s"});
  if (!m.ok()) return;
  auto& s = s_.separation;
  m.number("rpz_m", s.rpz_m, kPositive);
  m.number("hpz_m", s.hpz_m, kPositive);
  m.number("lookahead_s", s.lookahead_s, between(0, 3600));
  m.number("interval_s", s.interval_s, between(0, 3600));
  m.number("hysteresis_s", s.hysteresis_s, between(0, 3600));
}

void Loader::read_policy(const Map& top) {
  if (top.has("echelon_policy")) {
    std::string p;
    top.string("echelon_policy", p);
    if (auto v = traffic::echelon_policy_from_string(p)) {
      s_.echelon_policy = *v;
    } else if (!p.empty()) {
      top.error("echelon_policy",
                "must be single, heading, length or conflict-aware, got '" + p + "'");
    }
  }
  const Map m(ctx(), top["avoidance"], "avoidance", {"mode", "margin_m"});
  if (!m.ok()) return;
  if (m.has("mode")) {
    std::string mode;
    m.string("mode", mode);
    if (auto v = traffic::avoidance_mode_from_string(mode)) {
      s_.avoidance.mode = *v;
    } else if (!mode.empty()) {
      m.error("mode", "must be none or circular, got '" + mode + "'");
    }
  }
  m.number("margin_m", s_.avoidance.margin_m, kNonNegative);
}

void Loader::read_obstacles(const Map& top) {
  if (!top.has("obstacles")) return;
  const YAML::Node os = top["obstacles"];
  if (!os.IsSequence()) {
    top.error("obstacles", "expected a list of moving obstacles, got " + describe(os));
    return;
  }
  std::set<std::string> ids;
  for (std::size_t i = 0; i < os.size(); ++i) {
    const std::string f = index("obstacles", i);
    const Map m(ctx(), os[i], f,
                {"id", "radius_m", "start_m", "velocity_mps", "circle_radius_m", "angular_rate_dps",
                 "active"});
    if (!m.ok()) continue;
    const std::size_t before = diag_.total;
    traffic::MovingObstacleSpec o;
    o.id = "obstacle-" + std::to_string(i);
    m.string("id", o.id);
    m.required("start_m");
    m.number("radius_m", o.radius_m, kPositive);
    auto vec3 = [&](const char* key, Eigen::Vector3d& out) {
      if (!m.has(key)) return;
      if (auto v = as_numbers(m.ctx(), m[key], m.path(key), 3, between(-1e6, 1e6))) {
        out = {(*v)[0], (*v)[1], (*v)[2]};
      }
    };
    vec3("start_m", o.start_m);
    vec3("velocity_mps", o.velocity_mps);
    m.number("circle_radius_m", o.circle_radius_m, kNonNegative);
    double rate_dps = 0;
    m.number("angular_rate_dps", rate_dps, between(-3600, 3600));
    o.angular_rate_rps = rate_dps * kDegToRad;
    if (auto w = read_window(m, "active")) o.active = *w;
    if (diag_.total != before) continue;
    if (o.circle_radius_m > 0 && o.velocity_mps.squaredNorm() > 0) {
      m.error("velocity_mps",
              "give either velocity_mps (straight track) or circle_radius_m and "
              "angular_rate_dps (circular track), not both");
      continue;
    }
    if (o.circle_radius_m > 0 && rate_dps == 0) {
      m.error("angular_rate_dps", "a circular track needs a non-zero angular_rate_dps");
      continue;
    }
    if (o.start_m.z() < 0) {
      m.error("start_m", "altitude (third value) must be >= 0, got " + fmt(o.start_m.z()));
      continue;
    }
    if (!ids.insert(o.id).second) {
      m.error("id", "duplicate obstacle id '" + o.id + "'");
      continue;
    }
    s_.obstacles.push_back(std::move(o));
  }
}

// Why a target's track leaves free ground during the run, or nullopt. Sampled so that the target
// moves at most 0.5 m between samples (a circle over one turn at most): inside the area by the
// clearance, clearance_m from every building footprint, outside every zone and its buffer (every
// zone whatever its window or floor: the UAV descends onto the target through all heights).
std::optional<std::string> Loader::track_problem(const traffic::MovingTargetSpec& t) const {
  const double clear = s_.target_tracking.clearance_m;
  const double buffer = s_.airspace.zone_buffer_m;
  double end_s = std::min(s_.sim.duration_s, t.stop_s);
  const double speed =
      t.circular() ? t.circle_radius_m * std::abs(t.angular_rate_rps) : t.velocity_mps.norm();
  if (t.circular()) end_s = std::min(end_s, 6.283185307179586 / std::abs(t.angular_rate_rps));
  const double step = speed > 0 ? std::min(1.0, 0.5 / speed) : end_s + 1;
  const auto& a = s_.airspace.area;
  const auto& bs = s_.airspace.buildings;
  std::vector<Box> boxes;
  boxes.reserve(bs.size());
  for (const auto& b : bs) boxes.push_back(box_of(b.footprint.outer));
  const auto where = [](double time_s, const Eigen::Vector2d& p) {
    return "at t = " + fmt(time_s) + " s the target is at [" + fmt(p.x()) + ", " + fmt(p.y()) + "]";
  };
  const auto n_steps = static_cast<std::int64_t>(std::floor(end_s / step));
  for (std::int64_t i = 0; i <= n_steps + 1; ++i) {
    const double time_s = std::min(end_s, static_cast<double>(i) * step);
    const Eigen::Vector2d p = t.position(time_s);
    if (p.x() < a.min_e_m + clear || p.x() > a.max_e_m - clear || p.y() < a.min_n_m + clear ||
        p.y() > a.max_n_m - clear) {
      return where(time_s, p) +
             ", outside the area (less than target_tracking.clearance_m = " + fmt(clear) +
             " m from its edge)";
    }
    for (std::size_t k = 0; k < bs.size(); ++k) {
      const Box& bb = boxes[k];
      if (p.x() < bb.min_e - clear || p.x() > bb.max_e + clear || p.y() < bb.min_n - clear ||
          p.y() > bb.max_n + clear)
        continue;
      const double d = planner::distance_to_polygon(bs[k].footprint, p);
      if (d < clear) {
        return where(time_s, p) + ", " + fmt(d) + " m from building '" + bs[k].id +
               "' (target_tracking.clearance_m = " + fmt(clear) + " m)";
      }
    }
    for (const auto& z : s_.airspace.zones) {
      const double d = z.shape == planner::NoFlyZone::Shape::kCircle
                           ? std::max(0.0, (p - z.center_m).norm() - z.radius_m)
                           : planner::distance_to_polygon(z.polygon, p);
      if (d < buffer || (buffer == 0 && d == 0)) {
        return where(time_s, p) + ", inside no-fly zone '" + z.id + "' or its " + fmt(buffer) +
               " m buffer";
      }
    }
    if (time_s >= end_s) break;
  }
  return std::nullopt;
}

void Loader::read_targets(const Map& top) {
  {
    const Map m(ctx(), top["target_tracking"], "target_tracking",
                {"replan_interval_s", "replan_distance_m", "clearance_m"});
    auto& tt = s_.target_tracking;
    m.number("replan_interval_s", tt.replan_interval_s, Range{0, 3600, true, false});
    m.number("replan_distance_m", tt.replan_distance_m, Range{0, 1e6, true, false});
    m.number("clearance_m", tt.clearance_m, between(0, 1000));
  }
  std::map<std::string, std::size_t> ids;
  if (top.has("targets")) {
    const YAML::Node ts = top["targets"];
    if (!ts.IsSequence()) {
      top.error("targets", "expected a list of moving targets, got " + describe(ts));
    } else {
      for (std::size_t i = 0; i < ts.size(); ++i) {
        const std::string f = index("targets", i);
        const Map m(ctx(), ts[i], f,
                    {"id", "start_m", "velocity_mps", "circle_radius_m", "angular_rate_dps",
                     "phase_deg", "stop_s"});
        if (!m.ok()) continue;
        const std::size_t before = diag_.total;
        traffic::MovingTargetSpec t;
        t.id = "target-" + std::to_string(i);
        m.string("id", t.id);
        m.required("start_m");
        auto vec2 = [&](const char* key, Eigen::Vector2d& out, Range r) {
          if (!m.has(key)) return;
          if (auto v = as_numbers(m.ctx(), m[key], m.path(key), 2, r)) out = {(*v)[0], (*v)[1]};
        };
        vec2("start_m", t.start_m, between(-1e6, 1e6));
        vec2("velocity_mps", t.velocity_mps, between(-100, 100));
        m.number("circle_radius_m", t.circle_radius_m, between(0, 1e5));
        double rate_dps = 0, phase_deg = 0;
        m.number("angular_rate_dps", rate_dps, between(-3600, 3600));
        m.number("phase_deg", phase_deg, between(-360, 360));
        t.angular_rate_rps = rate_dps * kDegToRad;
        t.phase_rad = phase_deg * kDegToRad;
        m.number("stop_s", t.stop_s, kNonNegative);
        if (diag_.total != before) continue;
        if (t.circle_radius_m > 0 && t.velocity_mps.squaredNorm() > 0) {
          m.error("velocity_mps",
                  "give either velocity_mps (straight track) or circle_radius_m and "
                  "angular_rate_dps (circular track), not both");
          continue;
        }
        if (t.circle_radius_m > 0 && rate_dps == 0) {
          m.error("angular_rate_dps", "a circular track needs a non-zero angular_rate_dps");
          continue;
        }
        if (t.circle_radius_m == 0 && (rate_dps != 0 || phase_deg != 0)) {
          m.error(rate_dps != 0 ? "angular_rate_dps" : "phase_deg",
                  "only for a circular track (set circle_radius_m > 0)");
          continue;
        }
        if (ids.count(t.id) > 0) {
          m.error("id", "duplicate target id '" + t.id + "'");
          continue;
        }
        if (area_ok_) {
          if (auto why = track_problem(t)) {
            ctx().error(ts[i], f, "the track leaves free ground: " + *why);
            continue;
          }
        }
        ids.emplace(t.id, s_.targets.size());
        s_.targets.push_back(std::move(t));
      }
    }
  }
  // fleet.destination_targets: read here, once the targets are known.
  const YAML::Node fleet = top["fleet"];
  if (!fleet.IsDefined() || !fleet.IsMap() || !fleet["destination_targets"].IsDefined() ||
      fleet["destination_targets"].IsNull())
    return;
  const YAML::Node dt = fleet["destination_targets"];
  const std::string f = "fleet.destination_targets";
  if (!dt.IsSequence() || dt.size() == 0) {
    ctx().error(dt, f, "expected a non-empty list of target ids, got " + describe(dt));
    return;
  }
  for (std::size_t i = 0; i < dt.size(); ++i) {
    auto id = as_string(ctx(), dt[i], index(f, i));
    if (!id) continue;
    const auto it = ids.find(*id);
    if (it == ids.end()) {
      std::string known;
      for (const auto& [k, v] : ids) known += (known.empty() ? "" : ", ") + k;
      ctx().error(
          dt[i], index(f, i),
          "unknown target '" + *id + "' (targets: " + (known.empty() ? "none" : known) + ")");
      continue;
    }
    const auto& t = s_.targets[it->second];
    const double v_max =
        t.circular() ? t.circle_radius_m * std::abs(t.angular_rate_rps) : t.velocity_mps.norm();
    if (v_max >= s_.fleet.cruise_speed_min_mps) {
      ctx().error(
          dt[i], index(f, i),
          "target '" + *id + "' moves at " + fmt(v_max) +
              " m/s, not slower than the slowest cruise speed (fleet.cruise_speed_mps min " +
              fmt(s_.fleet.cruise_speed_min_mps) + " m/s): a flight could never catch it");
      continue;
    }
    s_.fleet_targets.push_back(it->second);
  }
}

void Loader::read_sim(const Map& top) {
  const Map m(ctx(), top["sim"], "sim",
              {"dt_s", "duration_s", "gps_sigma_h_m", "gps_sigma_v_m", "gps_seed", "wind_mps"});
  if (!m.ok()) return;
  auto& s = s_.sim;
  m.number("dt_s", s.dt_s, Range{0, 10, true, false});
  m.number("duration_s", s.duration_s, Range{0, 30 * 86400.0, true, false});
  if (s.duration_s / s.dt_s > 1e9) {
    m.error("duration_s", "more than 1e9 ticks of dt_s = " + fmt(s.dt_s) + " s");
  }
  m.number("gps_sigma_h_m", s.gps_sigma_h_m, between(0, 100));
  m.number("gps_sigma_v_m", s.gps_sigma_v_m, between(0, 100));
  m.seed("gps_seed", s.gps_seed);
  if (m.has("wind_mps")) {
    if (auto v = as_numbers(m.ctx(), m["wind_mps"], m.path("wind_mps"), 3, between(-100, 100))) {
      s.wind_mps = {(*v)[0], (*v)[1], (*v)[2]};
    }
  }
}

void Loader::read_outputs(const Map& top) {
  const Map m(ctx(), top["outputs"], "outputs",
              {"report", "trajectories", "trajectory_every_ticks", "geojson"});
  if (!m.ok()) return;
  auto& o = s_.outputs;
  // Output paths stay relative to the working directory (where the user runs skylane).
  std::string s;
  if (m.has("report")) {
    m.string("report", s);
    o.report = s;
  }
  s.clear();
  if (m.has("trajectories")) {
    m.string("trajectories", s, true);
    o.trajectories = s;
  }
  s.clear();
  if (m.has("geojson")) {
    m.string("geojson", s, true);
    o.geojson = s;
  }
  m.integer("trajectory_every_ticks", o.trajectory_every_ticks, 1, 1'000'000);
}

void Loader::read_dds(const Map& top) {
  const Map m(ctx(), top["dds"], "dds", {"enabled", "domain", "interface", "state_every_ticks"});
  if (!m.ok()) return;
  auto& d = s_.dds;
  m.boolean("enabled", d.enabled);
  m.integer("domain", d.domain, 0, 232);  // the DDS domain id range Cyclone accepts
  m.string("interface", d.interface, true);
  m.integer("state_every_ticks", d.state_every_ticks, 1, 1'000'000);
}

// Applies `a.b.c=value` to the tree; returns an error message or empty.
std::string apply_override(YAML::Node& root, const std::string& key, const std::string& value) {
  if (key.empty()) return "empty key";
  YAML::Node parsed;
  try {
    parsed = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    return "value is not valid YAML: " + std::string(e.what());
  }
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = key.find('.', start);
    parts.push_back(key.substr(start, dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (!root.IsDefined() || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  YAML::Node cur;
  cur.reset(root);
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const std::string& p = parts[i];
    if (p.empty()) return "empty component in key";
    const bool last = i + 1 == parts.size();
    if (cur.IsSequence()) {
      if (p.find_first_not_of("0123456789") != std::string::npos) {
        return "'" + p + "' is not an index into a list";
      }
      const std::size_t idx = std::stoul(p);
      if (idx >= cur.size()) return "index " + p + " is past the end of the list";
      if (last) {
        cur[idx] = parsed;
        return "";
      }
      YAML::Node next = cur[idx];
      cur.reset(next);
      continue;
    }
    if (!cur.IsMap()) return "'" + p + "' cannot be set inside a value that is not a mapping";
    if (last) {
      cur[p] = parsed;
      return "";
    }
    if (!cur[p].IsDefined() || cur[p].IsNull()) cur[p] = YAML::Node(YAML::NodeType::Map);
    YAML::Node next = cur[p];
    cur.reset(next);
  }
  return "";
}

Result<Scenario> load_root(YAML::Node root, const std::filesystem::path& file,
                           const Overrides& overrides) {
  Diagnostics diag;
  for (const auto& [k, v] : overrides) {
    const std::string why = apply_override(root, k, v);
    if (!why.empty()) {
      diag.add("override " + k + "=" + v, YAML::Mark::null_mark(), k, why);
    } else {
      // Normalise "zones.0.floor_m" to the loader's field spelling "zones[0].floor_m".
      std::string field;
      std::size_t start = 0;
      while (true) {
        const std::size_t dot = k.find('.', start);
        const std::string p = k.substr(start, dot - start);
        if (!field.empty() && p.find_first_not_of("0123456789") == std::string::npos) {
          field += "[" + p + "]";
        } else {
          field = field.empty() ? p : field + "." + p;
        }
        if (dot == std::string::npos) break;
        start = dot + 1;
      }
      diag.overrides.emplace_back(field, v);
    }
  }
  if (diag.total > 0) return Error{diag.message()};
  Loader loader(diag, file);
  std::optional<Scenario> s;
  try {
    s = loader.load(root);
  } catch (const YAML::Exception& e) {
    // Every node is type-checked before use; this only turns a missed case into a message.
    diag.add(file.string(), e.mark, "(yaml)", e.msg);
  }
  if (!s) return Error{diag.message()};
  return std::move(*s);
}

}  // namespace

std::optional<std::string> zone_problem(const planner::NoFlyZone& z, const planner::Area& area) {
  auto finite = [](double v) { return std::isfinite(v); };
  auto ring_issue = [&](const planner::Ring& r, const char* what) -> std::optional<std::string> {
    if (r.size() > kMaxZoneVertices) {
      return std::string(what) + ": too many vertices (" + std::to_string(r.size()) + ", at most " +
             std::to_string(kMaxZoneVertices) + ")";
    }
    for (const auto& p : r) {
      if (!finite(p.x()) || !finite(p.y())) return std::string(what) + ": non-finite vertex";
    }
    if (auto why = planner::ring_problem(r)) return std::string(what) + ": " + *why;
    return std::nullopt;
  };
  if (z.shape == planner::NoFlyZone::Shape::kPolygon) {
    if (auto why = ring_issue(z.polygon.outer, "outer ring")) return why;
    for (const auto& h : z.polygon.holes) {
      if (auto why = ring_issue(h, "hole")) return why;
    }
  } else {
    if (!finite(z.center_m.x()) || !finite(z.center_m.y())) return "non-finite circle centre";
    if (!(finite(z.radius_m) && z.radius_m > 0)) return "radius must be > 0";
  }
  if (!(finite(z.floor_m) && z.floor_m >= 0)) return "floor must be >= 0";
  if (!(z.ceiling_m > z.floor_m) || std::isnan(z.ceiling_m)) {
    return "floor (" + fmt(z.floor_m) + " m) must be below the ceiling (" + fmt(z.ceiling_m) +
           " m)";
  }
  if (z.active && !(z.active->start_s >= 0 && z.active->end_s > z.active->start_s)) {
    return "time window must have 0 <= start < end";
  }
  if (!zone_overlaps_area(z, area)) return "zone lies entirely outside the area";
  return std::nullopt;
}

Result<Scenario> load_scenario_text(const std::string& yaml, const std::filesystem::path& file,
                                    const Overrides& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::ParserException& e) {
    Diagnostics d;
    d.add(file.string(), e.mark, "(yaml)", e.msg);
    return Error{d.message()};
  }
  return load_root(root, file, overrides);
}

Result<Scenario> load_scenario(const std::filesystem::path& file, const Overrides& overrides) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    return Error{file.string() + ": cannot open the scenario file (" +
                 (std::filesystem::exists(file) ? "not readable" : "no such file") + ")"};
  }
  std::ostringstream text;
  text << in.rdbuf();
  return load_scenario_text(text.str(), file, overrides);
}

Result<Overrides> parse_overrides(const std::vector<std::string>& sets) {
  Overrides out;
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) return Error{"--set " + s + ": expected KEY=VALUE"};
    out.emplace_back(s.substr(0, eq), s.substr(eq + 1));
  }
  return out;
}

}  // namespace skylane::sim
