#pragma once
// Building footprints from an OpenStreetMap XML extract (.osm, as written by osmium or JOSM):
// every closed way tagged `building` (any value but "no") with its lat/lon ring and its
// `height` / `building:levels` tags. A small streaming reader for OSM's regular XML, not a
// general XML parser. Multipolygon relations are counted, not assembled.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "skylane/planner/result.hpp"

namespace skylane::sim {

struct OsmBuilding {
  std::int64_t way_id = 0;
  int line = 0;                                        // 1-based line of the <way> in the file
  std::vector<std::pair<double, double>> lat_lon_deg;  // closed ring: last == first
  std::optional<std::string> height;                   // the raw tag values
  std::optional<std::string> levels;
};

struct OsmExtract {
  std::vector<OsmBuilding> buildings;  // in file order
  std::size_t open_ways = 0;           // building ways whose ring does not close
  std::size_t incomplete_ways = 0;     // building ways referring to nodes not in the extract
  std::size_t relations = 0;           // building multipolygon relations (not imported)
};

// Errors read "file:line: what" (malformed or out-of-range node coordinates, no <osm> root).
Result<OsmExtract> read_osm_buildings(const std::filesystem::path& file);

}  // namespace skylane::sim
