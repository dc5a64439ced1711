#include "skylane/sim/osm_buildings.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "test_data.hpp"

namespace {

using skylane::sim::read_osm_buildings;

std::filesystem::path write_osm(const std::string& name, const std::string& body) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("skylane-osm-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto p = dir / name;
  std::ofstream(p) << "<?xml version='1.0' encoding='UTF-8'?>\n<osm version=\"0.6\">\n"
                   << body << "</osm>\n";
  return p;
}

TEST(OsmBuildings, ClosedBuildingWaysWithTheirTags) {
  const auto p = write_osm("small.osm",
                           "  <node id=\"1\" lat=\"40.0\" lon=\"-74.0\"/>\n"
                           "  <node id=\"2\" lat=\"40.0\" lon=\"-73.999\"/>\n"
                           "  <node id=\"3\" lat='40.001' lon='-73.999'>\n"
                           "    <tag k=\"name\" v=\"A &amp; B\"/>\n"
                           "  </node>\n"
                           "  <node id=\"4\" lat=\"40.001\" lon=\"-74.0\"/>\n"
                           "  <way id=\"10\">\n"  // line 9
                           "    <nd ref=\"1\"/><nd ref=\"2\"/><nd ref=\"3\"/><nd ref=\"4\"/>"
                           "<nd ref=\"1\"/>\n"
                           "    <tag k=\"building\" v=\"yes\"/>\n"
                           "    <tag k=\"height\" v=\"12 m\"/>\n"
                           "  </way>\n"
                           "  <way id=\"11\">\n"  // open ring
                           "    <nd ref=\"1\"/><nd ref=\"2\"/><nd ref=\"3\"/>\n"
                           "    <tag k=\"building\" v=\"yes\"/>\n"
                           "  </way>\n"
                           "  <way id=\"12\">\n"  // a node not in the extract
                           "    <nd ref=\"1\"/><nd ref=\"2\"/><nd ref=\"99\"/><nd ref=\"1\"/>\n"
                           "    <tag k=\"building\" v=\"house\"/>\n"
                           "  </way>\n"
                           "  <way id=\"13\">\n"  // not a building
                           "    <nd ref=\"1\"/><nd ref=\"2\"/><nd ref=\"3\"/><nd ref=\"1\"/>\n"
                           "    <tag k=\"building\" v=\"no\"/>\n"
                           "  </way>\n"
                           "  <way id=\"14\">\n"
                           "    <nd ref=\"4\"/><nd ref=\"2\"/><nd ref=\"3\"/><nd ref=\"4\"/>\n"
                           "    <tag k=\"building:levels\" v=\"4\"/>\n"
                           "    <tag k=\"building\" v=\"retail\"/>\n"
                           "  </way>\n"
                           "  <relation id=\"20\">\n"
                           "    <member type=\"way\" ref=\"10\" role=\"outer\"/>\n"
                           "    <tag k=\"type\" v=\"multipolygon\"/>\n"
                           "    <tag k=\"building\" v=\"yes\"/>\n"
                           "  </relation>\n");
  auto r = read_osm_buildings(p);
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->buildings.size(), 2u);
  const auto& a = r->buildings[0];
  EXPECT_EQ(a.way_id, 10);
  EXPECT_EQ(a.line, 9);
  ASSERT_EQ(a.lat_lon_deg.size(), 5u);
  EXPECT_DOUBLE_EQ(a.lat_lon_deg[2].first, 40.001);
  EXPECT_DOUBLE_EQ(a.lat_lon_deg[2].second, -73.999);
  EXPECT_EQ(a.height.value_or(""), "12 m");
  EXPECT_FALSE(a.levels.has_value());
  EXPECT_EQ(r->buildings[1].way_id, 14);
  EXPECT_EQ(r->buildings[1].levels.value_or(""), "4");
  EXPECT_EQ(r->open_ways, 1u);
  EXPECT_EQ(r->incomplete_ways, 1u);
  EXPECT_EQ(r->relations, 1u);
}

TEST(OsmBuildings, Errors) {
  EXPECT_FALSE(read_osm_buildings("/nonexistent.osm").ok());
  const auto bad = write_osm("bad.osm", "  <node id=\"1\" lat=\"91\" lon=\"0\"/>\n");
  auto r = read_osm_buildings(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error(), bad.string() + ":3: node 1: coordinates out of range");
  const auto junk = write_osm("junk.osm", "  <node id=\"x\" lat=\"1\" lon=\"0\"/>\n");
  ASSERT_FALSE(read_osm_buildings(junk).ok());
  const auto dir =
      std::filesystem::temp_directory_path() / ("skylane-osm-test-" + std::to_string(::getpid()));
  std::ofstream(dir / "not.osm") << "{\"type\": \"FeatureCollection\"}";
  auto r2 = read_osm_buildings(dir / "not.osm");
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.error().find("not an OpenStreetMap XML file"), std::string::npos);
}

// The shared Lower Manhattan extract: its documented counts (SOURCE.md: 1,520 building ways).
TEST(OsmBuildings, LowerManhattanExtract) {
  const auto file = skylane::test::shared_data("osm/nyc_lower_manhattan_valhalla.osm");
  SKYLANE_REQUIRE_DATA(file);
  auto r = read_osm_buildings(file);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->buildings.size() + r->open_ways + r->incomplete_ways, 1520u);
  std::size_t with_height = 0;
  for (const auto& b : r->buildings) with_height += b.height.has_value();
  EXPECT_EQ(with_height, 1509u);
}

}  // namespace
