#include "skylane/sim/osm_buildings.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string_view>
#include <unordered_map>

namespace skylane::sim {
namespace {

// The value of attribute `name` in one element's text (`<node id="1" lat="..."/>`), with the five
// predefined XML entities decoded; nullopt when absent.
std::optional<std::string> attribute(std::string_view element, std::string_view name) {
  std::size_t pos = 0;
  while ((pos = element.find(name, pos)) != std::string_view::npos) {
    const bool starts = pos > 0 && (element[pos - 1] == ' ' || element[pos - 1] == '\t' ||
                                    element[pos - 1] == '\n' || element[pos - 1] == '\r');
    std::size_t p = pos + name.size();
    pos = p;
    if (!starts || p + 1 >= element.size() || element[p] != '=') continue;
    const char quote = element[p + 1];
    if (quote != '"' && quote != '\'') continue;
    const std::size_t end = element.find(quote, p + 2);
    if (end == std::string_view::npos) return std::nullopt;
    std::string raw(element.substr(p + 2, end - p - 2)), out;
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (raw[i] != '&') {
        out += raw[i];
        continue;
      }
      static constexpr std::pair<std::string_view, char> kEntities[] = {
          {"&amp;", '&'}, {"&lt;", '<'}, {"&gt;", '>'}, {"&quot;", '"'}, {"&apos;", '\''}};
      bool done = false;
      for (const auto& [ent, ch] : kEntities) {
        if (std::string_view(raw).substr(i, ent.size()) == ent) {
          out += ch;
          i += ent.size() - 1;
          done = true;
          break;
        }
      }
      if (!done) out += '&';
    }
    return out;
  }
  return std::nullopt;
}

std::optional<double> to_double(const std::optional<std::string>& s) {
  if (!s || s->empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s->c_str(), &end);
  if (end != s->c_str() + s->size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<std::int64_t> to_id(const std::optional<std::string>& s) {
  if (!s || s->empty()) return std::nullopt;
  char* end = nullptr;
  const long long v = std::strtoll(s->c_str(), &end, 10);
  if (end != s->c_str() + s->size()) return std::nullopt;
  return v;
}

bool starts_with(std::string_view s, std::string_view p) { return s.substr(0, p.size()) == p; }

}  // namespace

Result<OsmExtract> read_osm_buildings(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return Error{file.string() + ": cannot open the OSM file"};
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const std::string where = file.string() + ":";
  if (text.find("<osm") == std::string::npos) {
    return Error{where + "1: not an OpenStreetMap XML file (no <osm> element)"};
  }

  std::unordered_map<std::int64_t, std::pair<double, double>> nodes;  // id -> (lat, lon)
  OsmExtract out;
  // The way being read.
  bool in_way = false, in_relation = false, building = false, relation_building = false;
  OsmBuilding way;
  std::vector<std::int64_t> refs;

  int line = 1;
  std::size_t counted = 0;  // text[0, counted) has been scanned for newlines
  std::size_t pos = 0;
  while ((pos = text.find('<', pos)) != std::string::npos) {
    const std::size_t end = text.find('>', pos);
    if (end == std::string::npos) break;
    for (; counted < pos; ++counted) line += text[counted] == '\n';
    const std::string_view el(text.data() + pos, end - pos + 1);
    const bool self_closing = end > pos && text[end - 1] == '/';
    pos = end + 1;
    if (starts_with(el, "<node ") || starts_with(el, "<node\t")) {
      const auto id = to_id(attribute(el, "id"));
      const auto lat = to_double(attribute(el, "lat"));
      const auto lon = to_double(attribute(el, "lon"));
      if (!id || !lat || !lon) {
        return Error{where + std::to_string(line) + ": node without a numeric id, lat and lon"};
      }
      if (std::abs(*lat) > 90 || std::abs(*lon) > 180) {
        return Error{where + std::to_string(line) + ": node " + std::to_string(*id) +
                     ": coordinates out of range"};
      }
      nodes[*id] = {*lat, *lon};
    } else if (starts_with(el, "<way ") || starts_with(el, "<way>")) {
      in_way = !self_closing;
      building = false;
      way = OsmBuilding{};
      way.way_id = to_id(attribute(el, "id")).value_or(0);
      way.line = line;
      refs.clear();
    } else if (in_way && starts_with(el, "<nd ")) {
      if (auto ref = to_id(attribute(el, "ref"))) refs.push_back(*ref);
    } else if ((in_way || in_relation) && starts_with(el, "<tag ")) {
      const auto k = attribute(el, "k");
      const auto v = attribute(el, "v");
      if (!k || !v) continue;
      if (*k == "building" && *v != "no") (in_way ? building : relation_building) = true;
      if (in_way && *k == "height") way.height = *v;
      if (in_way && *k == "building:levels") way.levels = *v;
    } else if (starts_with(el, "</way")) {
      in_way = false;
      if (!building) continue;
      if (refs.size() < 4 || refs.front() != refs.back()) {
        ++out.open_ways;
        continue;
      }
      bool complete = true;
      for (auto r : refs) {
        const auto it = nodes.find(r);
        if (it == nodes.end()) {
          complete = false;
          break;
        }
        way.lat_lon_deg.push_back(it->second);
      }
      if (!complete) {
        ++out.incomplete_ways;
        continue;
      }
      out.buildings.push_back(std::move(way));
    } else if (starts_with(el, "<relation")) {
      in_relation = !self_closing;
      relation_building = false;
    } else if (starts_with(el, "</relation")) {
      in_relation = false;
      out.relations += relation_building;
    }
  }
  return out;
}

}  // namespace skylane::sim
