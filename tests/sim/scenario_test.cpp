#include "skylane/sim/scenario.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <string>

#include "skylane/planner/polygon.hpp"
#include "test_data.hpp"

namespace {

using skylane::sim::load_scenario;
using skylane::sim::load_scenario_text;
using skylane::sim::Scenario;

constexpr double kPi = 3.14159265358979323846;

// The smallest valid scenario; tests append the section under test.
const std::string kBase =
    "origin: {lat_deg: 52, lon_deg: 4}\n"
    "area: {size_m: 2000}\n";

std::string errors_of(const std::string& yaml, const skylane::sim::Overrides& o = {}) {
  auto r = load_scenario_text(yaml, "t.yaml", o);
  EXPECT_FALSE(r.ok()) << "expected errors for:\n" << yaml;
  return r.ok() ? "" : r.error();
}

// A folder of its own under the system temp dir, emptied on construction.
std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("skylane-scenario-test-" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

void write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

// A scenario of one zone_files entry, written to its own folder and loaded.
skylane::Result<Scenario> load_with_zone_file(const std::string& name, const std::string& origin,
                                              double size_m, const std::string& entry) {
  const auto dir = temp_dir(name);
  write(dir / "s.yaml", "origin: " + origin + "\narea: {size_m: " + std::to_string(size_m) +
                            "}\nzone_files:\n  - " + entry + "\n");
  return load_scenario(dir / "s.yaml");
}

#define EXPECT_HAS(haystack, needle)                                                            \
  EXPECT_NE((haystack).find(needle), std::string::npos) << "missing: " << (needle) << "\nin:\n" \
                                                        << (haystack)

// ------------------------------------------------------------------------------------------
// The shipped scenarios.

TEST(Scenario, DefaultLoadsWithItsDocumentedContent) {
  auto r = load_scenario(skylane::test::source_dir("scenarios/default.yaml"));
  ASSERT_TRUE(r.ok()) << r.error();
  const Scenario& s = *r;
  EXPECT_EQ(s.name, "default");
  EXPECT_TRUE(s.procedural);
  const auto& a = s.airspace;
  EXPECT_DOUBLE_EQ(a.area.max_e_m - a.area.min_e_m, 2000);
  EXPECT_DOUBLE_EQ(a.area.max_n_m - a.area.min_n_m, 2000);
  EXPECT_GT(a.buildings.size(), 500u);
  ASSERT_EQ(a.zones.size(), 3u);
  int concave = 0, circles = 0, timed = 0;
  for (const auto& z : a.zones) {
    circles += z.shape == skylane::planner::NoFlyZone::Shape::kCircle;
    timed += z.active.has_value();
    // Concave: some vertex's turn has the opposite sign to the ring's orientation.
    if (z.shape == skylane::planner::NoFlyZone::Shape::kPolygon) {
      const auto& r = z.polygon.outer;
      const double orient = skylane::planner::signed_area(r);
      for (std::size_t i = 0; i < r.size(); ++i) {
        const auto& p0 = r[i];
        const auto& p1 = r[(i + 1) % r.size()];
        const auto& p2 = r[(i + 2) % r.size()];
        const double cross = (p1 - p0).x() * (p2 - p1).y() - (p1 - p0).y() * (p2 - p1).x();
        if (cross * orient < 0) {
          ++concave;
          break;
        }
      }
    }
  }
  EXPECT_EQ(concave, 1);
  EXPECT_EQ(circles, 1);
  EXPECT_EQ(timed, 1);
  ASSERT_EQ(a.echelons.size(), 5u);
  EXPECT_DOUBLE_EQ(a.echelons.front().floor_m, 60);
  EXPECT_DOUBLE_EQ(a.echelons.back().ceiling_m, 120);
  EXPECT_EQ(s.fleet.count, 200);
  EXPECT_DOUBLE_EQ(a.zone_buffer_m, 20);
  EXPECT_DOUBLE_EQ(a.zone_margin_m, 2);      // the loader's default tracking margin
  EXPECT_DOUBLE_EQ(a.building_margin_m, 0);  // buildings: the UAV radius alone unless asked
  EXPECT_DOUBLE_EQ(a.resolution_m, 2);
  EXPECT_NEAR(s.uav.max_path_pitch_rad, 30 * kPi / 180, 1e-15);
  EXPECT_DOUBLE_EQ(s.uav.acceptance_radius_m, 1.5);
  EXPECT_DOUBLE_EQ(s.separation.rpz_m, 32);
  EXPECT_DOUBLE_EQ(s.separation.hpz_m, 7.62);
  EXPECT_DOUBLE_EQ(s.sim.dt_s, 0.1);
  ASSERT_EQ(s.obstacles.size(), 2u);
  EXPECT_NEAR(s.obstacles[1].angular_rate_rps, 3 * kPi / 180, 1e-15);
  EXPECT_DOUBLE_EQ(a.uav_radius_m, s.uav.radius_m);
}

TEST(Scenario, GeojsonCityLoadsAndDropsTheFarFootprint) {
  auto r = load_scenario(skylane::test::source_dir("scenarios/geojson-city.yaml"));
  ASSERT_TRUE(r.ok()) << r.error();
  const auto& b = r->airspace.buildings;
  ASSERT_EQ(b.size(), 7u);  // 6 features inside, one of them a 2-part MultiPolygon
  std::map<std::string, double> h;
  for (const auto& x : b) h[x.id] = x.height_m;
  EXPECT_DOUBLE_EQ(h.at("tower-1"), 85);    // height
  EXPECT_DOUBLE_EQ(h.at("office-2"), 24);   // 8 levels x 3 m
  EXPECT_DOUBLE_EQ(h.at("shed-3"), 12);     // neither: city.default_height_m
  EXPECT_DOUBLE_EQ(h.at("hall-4"), 24);     // "24 m"
  EXPECT_DOUBLE_EQ(h.at("twins-6#1"), 60);  // height wins over levels
  EXPECT_EQ(h.count("far-7"), 0u);
  for (const auto& x : b) {
    if (x.id == "court-5") {
      EXPECT_EQ(x.footprint.holes.size(), 1u);
    }
  }
  ASSERT_EQ(r->notes.size(), 1u);
  EXPECT_HAS(r->notes[0], "far-7");
  ASSERT_EQ(r->airspace.zones.size(), 3u);
  for (const auto& z : r->airspace.zones) {
    if (z.id == "rooftop-event") {
      EXPECT_DOUBLE_EQ(z.floor_m, 40);     // feature property
      EXPECT_DOUBLE_EQ(z.ceiling_m, 130);  // the file entry's default
    }
  }
}

// ------------------------------------------------------------------------------------------
// GeoJSON import: lon/lat vertices land where GeographicLib's LocalCartesian puts them.

TEST(Scenario, GeojsonVertexMatchesGeographicLib) {
  const auto dir = temp_dir("vertex");
  write(dir / "b.geojson",
        R"({"type": "FeatureCollection", "features": [
  {"type": "Feature", "id": "x", "properties": {"height": 40},
   "geometry": {"type": "Polygon", "coordinates": [[[2.3530, 48.8570], [2.3545, 48.8570],
     [2.3545, 48.8580], [2.3530, 48.8580], [2.3530, 48.8570]]]}}]})");
  write(dir / "s.yaml",
        "origin: {lat_deg: 48.8566, lon_deg: 2.3522, ground_height_m: 35}\n"
        "area: {size_m: 2000}\n"
        "city: {geojson: b.geojson}\n");
  auto r = load_scenario(dir / "s.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->airspace.buildings.size(), 1u);
  const auto& ring = r->airspace.buildings[0].footprint.outer;
  ASSERT_EQ(ring.size(), 4u);  // the closing vertex is dropped
  const GeographicLib::LocalCartesian lc(48.8566, 2.3522, 35);
  double x, y, z;
  lc.Forward(48.8570, 2.3545, 35, x, y, z);
  EXPECT_NEAR(ring[1].x(), x, 1e-6);
  EXPECT_NEAR(ring[1].y(), y, 1e-6);
  // And the scale is right: 0.0015 deg of longitude at 48.857 N is ~110 m.
  EXPECT_NEAR(ring[1].x() - ring[0].x(), 110.0, 0.5);
  EXPECT_DOUBLE_EQ(r->airspace.buildings[0].height_m, 40);
}

TEST(Scenario, FinnishZonesImportAroundHelsinkiVantaa) {
  const auto zones = skylane::test::shared_data("geozones/finland_dronemap/valvottu.geojson");
  SKYLANE_REQUIRE_DATA(zones);
  // Helsinki-Vantaa: the CTR polygons cover the area; zones elsewhere in Finland are dropped.
  auto r = load_with_zone_file("finland", "{lat_deg: 60.3172, lon_deg: 24.9633}", 4000,
                               "{file: " + zones.string() + ", floor_m: 0, ceiling_m: 150}");
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_FALSE(r->airspace.zones.empty());
  ASSERT_EQ(r->notes.size(), 1u);
  EXPECT_HAS(r->notes[0], "outside the area dropped");
  const GeographicLib::LocalCartesian lc(60.3172, 24.9633, 0);
  bool found = false;
  for (const auto& z : r->airspace.zones) {
    if (z.id != "EFHK_CTR_N") continue;
    found = true;
    // The file's first vertex of EFHK_CTR_N: [24.7075, 60.411944].
    double x, y, h;
    lc.Forward(60.411944, 24.7075, 0, x, y, h);
    EXPECT_NEAR(z.polygon.outer[0].x(), x, 1e-6);
    EXPECT_NEAR(z.polygon.outer[0].y(), y, 1e-6);
    EXPECT_DOUBLE_EQ(z.ceiling_m, 150);
  }
  EXPECT_TRUE(found);
}

TEST(Scenario, OsmCityFromLowerManhattan) {
  const auto osm = skylane::test::shared_data("osm/nyc_lower_manhattan_valhalla.osm");
  SKYLANE_REQUIRE_DATA(osm);
  auto r = load_scenario_text(
      "origin: {lat_deg: 40.7364, lon_deg: -74.0066}\n"
      "area: {size_m: [1400, 900]}\n"
      "city: {osm: " +
          osm.string() + "}\n",
      "t.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  const auto& b = r->airspace.buildings;
  ASSERT_GT(b.size(), 1000u);
  // Way 248163356 (height 16.2): its first node 2550051811 is at 40.7334894, -74.0005831.
  const auto it =
      std::find_if(b.begin(), b.end(), [](const auto& x) { return x.id == "way/248163356"; });
  ASSERT_NE(it, b.end());
  EXPECT_DOUBLE_EQ(it->height_m, 16.2);
  EXPECT_EQ(it->footprint.outer.size(), 9u);  // 10 refs, closed
  const GeographicLib::LocalCartesian lc(40.7364, -74.0066, 0);
  double x, y, h;
  lc.Forward(40.7334894, -74.0005831, 0, x, y, h);
  EXPECT_NEAR(it->footprint.outer[0].x(), x, 1e-6);
  EXPECT_NEAR(it->footprint.outer[0].y(), y, 1e-6);
  for (const auto& x : b) {
    ASSERT_GT(x.height_m, 0) << x.id;
    ASSERT_FALSE(skylane::planner::ring_problem(x.footprint.outer)) << x.id;
  }
}

// All four Finnish files at once: real digitised data (repeated vertices, 400-gons) loads, and
// features far from the area are dropped before their geometry is judged.
TEST(Scenario, AllFinnishZoneFilesLoad) {
  const auto dir = skylane::test::shared_data("geozones/finland_dronemap");
  SKYLANE_REQUIRE_DATA(dir);
  std::string yaml =
      "origin: {lat_deg: 60.3172, lon_deg: 24.9633}\narea: {size_m: 4000}\n"
      "zone_files:\n";
  for (const char* f : {"lentokentat", "rajoitukset", "sup", "valvottu"}) {
    yaml += "  - {file: " + (dir / (std::string(f) + ".geojson")).string() + "}\n";
  }
  auto r = load_scenario_text(yaml, "t.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->notes.size(), 4u);
  std::set<std::string> ids;
  for (const auto& z : r->airspace.zones) ids.insert(z.id);
  EXPECT_TRUE(ids.count("EFHK_CTR_N"));
}

TEST(Scenario, RepeatedConsecutiveVerticesAreTheSameRing) {
  auto r =
      load_scenario_text(kBase +
                             "zones:\n"
                             "  - polygon_m: [[0, 0], [100, 0], [100, 0], [100, 100], [0, 0]]\n",
                         "t.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->airspace.zones[0].polygon.outer.size(), 3u);
  // A repeat that is not consecutive is a pinch, still an error.
  const auto e = errors_of(kBase +
                           "zones:\n"
                           "  - polygon_m: [[0, 0], [50, 50], [100, 0], [100, 100], [50, 50], "
                           "[0, 100]]\n");
  EXPECT_HAS(e, "t.yaml:4:16: zones[0].polygon_m: not a simple polygon");
}

TEST(Scenario, Ed269ZoneImport) {
  const auto file = skylane::test::shared_data("geozones/interuss_cis_source_sample_ed269.json");
  SKYLANE_REQUIRE_DATA(file);
  auto r = load_with_zone_file("ed269", "{lat_deg: 46.2150, lon_deg: 6.1685}", 3000,
                               "{file: " + file.string() + ", format: ed269}");
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->airspace.zones.size(), 1u);
  const auto& z = r->airspace.zones[0];
  EXPECT_EQ(z.id, "LSXX");
  EXPECT_EQ(z.polygon.outer.size(), 4u);
  EXPECT_DOUBLE_EQ(z.floor_m, 0);      // lowerLimit 0 AGL
  EXPECT_DOUBLE_EQ(z.ceiling_m, 1e4);  // upperLimit null: unbounded
  const GeographicLib::LocalCartesian lc(46.2150, 6.1685, 0);
  double x, y, h;
  lc.Forward(46.212280093834295, 6.167929158182119, 0, x, y, h);
  EXPECT_NEAR(z.polygon.outer[1].x(), x, 1e-6);
  EXPECT_NEAR(z.polygon.outer[1].y(), y, 1e-6);
}

// ------------------------------------------------------------------------------------------
// Every class of error names file:line:column and the field.

TEST(ScenarioErrors, UnknownKeyWithSuggestion) {
  const auto e = errors_of(kBase +
                           "uav:\n"
                           "  radius_mm: 1\n");
  EXPECT_HAS(e, "t.yaml:4:3: uav.radius_mm: unknown key (did you mean 'radius_m'?)");
  const auto e2 = errors_of(kBase + "colour: blue\n");
  EXPECT_HAS(e2, "t.yaml:3:1: colour: unknown key");
  EXPECT_EQ(e2.find("did you mean"), std::string::npos);
}

TEST(ScenarioErrors, WrongTypes) {
  const auto e = errors_of(kBase +
                           "fleet:\n"
                           "  count: many\n"
                           "  cruise_speed_mps: 8\n"
                           "dds: {enabled: maybe}\n"
                           "sim: [1, 2]\n");
  EXPECT_HAS(e, "t.yaml:4:10: fleet.count: expected an integer, got 'many'");
  EXPECT_HAS(e, "t.yaml:5:21: fleet.cruise_speed_mps: expected a list of 2 numbers");
  EXPECT_HAS(e, "t.yaml:6:16: dds.enabled: expected true or false");
  EXPECT_HAS(e, "t.yaml:7:6: sim: expected a mapping, got a list");
}

TEST(ScenarioErrors, LatitudeOutOfRange) {
  const auto e = errors_of("origin: {lat_deg: 91, lon_deg: 4}\narea: {size_m: 2000}\n");
  EXPECT_HAS(e, "t.yaml:1:19: origin.lat_deg: must be [-90, 90], got 91");
  const auto e2 = errors_of(kBase +
                            "zones:\n"
                            "  - center_lat_lon_deg: [95, 4]\n"
                            "    radius_m: 50\n");
  EXPECT_HAS(e2, "t.yaml:4:26: zones[0].center_lat_lon_deg[0]: must be [-90, 90], got 95");
}

TEST(ScenarioErrors, NegativeHeightsAndSizes) {
  const auto e = errors_of(kBase +
                           "zones:\n"
                           "  - center_m: [0, 0]\n"
                           "    radius_m: -5\n"
                           "    floor_m: -10\n");
  EXPECT_HAS(e, "t.yaml:5:15: zones[0].radius_m: must be > 0, got -5");
  EXPECT_HAS(e, "t.yaml:6:14: zones[0].floor_m: must be >= 0, got -10");
  const auto e2 = errors_of(kBase + "city:\n  procedural: {height_min_m: -3}\n");
  EXPECT_HAS(e2, "t.yaml:4:30: city.procedural.height_min_m: must be > 0, got -3");
  const auto e3 = errors_of(kBase + "zone_margin_m: -1\n");
  EXPECT_HAS(e3, "t.yaml:3:16: zone_margin_m: must be [0, 50], got -1");
  const auto e4 = errors_of(kBase + "building_margin_m: 25\n");
  EXPECT_HAS(e4, "t.yaml:3:20: building_margin_m: must be [0, 20], got 25");
}

TEST(ScenarioErrors, FloorAboveCeiling) {
  const auto e = errors_of(kBase +
                           "zones:\n"
                           "  - center_m: [0, 0]\n"
                           "    radius_m: 50\n"
                           "    floor_m: 100\n"
                           "    ceiling_m: 50\n");
  EXPECT_HAS(e, "t.yaml:6:14: zones[0].floor_m: floor (100 m) must be below the ceiling (50 m)");
  const auto e2 = errors_of(kBase + "echelons: [[60, 70], [90, 80]]\n");
  EXPECT_HAS(e2, "t.yaml:3:22: echelons[1]: floor (90 m) must be below the ceiling (80 m)");
}

TEST(ScenarioErrors, AcceptanceRadiusAndDt) {
  const auto e = errors_of(kBase +
                           "uav: {acceptance_radius_m: 2.5}\n"
                           "sim:\n"
                           "  dt_s: 0\n");
  EXPECT_HAS(e, "t.yaml:3:28: uav.acceptance_radius_m: must be [1, 2], got 2.5");
  EXPECT_HAS(e, "t.yaml:5:9: sim.dt_s: must be (0, 10], got 0");
}

TEST(ScenarioErrors, ResolutionTooFineForTheArea) {
  const auto e = errors_of(kBase + "resolution_m: 0.05\n");
  // 40000 x 40000 x 3000 voxels.
  EXPECT_HAS(e, "t.yaml:3:15: resolution_m: too fine for this area: 4.8e+12 voxels");
}

TEST(ScenarioErrors, SelfIntersectingPolygon) {
  const auto e = errors_of(kBase +
                           "zones:\n"
                           "  - id: bowtie\n"
                           "    polygon_m: [[0, 0], [100, 100], [100, 0], [0, 100]]\n");
  EXPECT_HAS(e, "t.yaml:5:16: zones[0].polygon_m: not a simple polygon:");
}

TEST(ScenarioErrors, EmptyRegionsAndArea) {
  const auto e = errors_of(kBase +
                           "fleet:\n"
                           "  spawn_region: {min_e_m: 10, min_n_m: 0, max_e_m: 10, max_n_m: 50}\n"
                           "  destination_region: {min_e_m: 0, min_n_m: 0, max_e_m: 5000, "
                           "max_n_m: 50}\n");
  EXPECT_HAS(e, "t.yaml:4:17: fleet.spawn_region: empty region");
  EXPECT_HAS(e, "t.yaml:5:23: fleet.destination_region: region must lie inside the area");
  const auto e2 = errors_of(
      "origin: {lat_deg: 52, lon_deg: 4}\n"
      "area: {min_e_m: 0, min_n_m: 0, max_e_m: 0, max_n_m: 10}\n");
  EXPECT_HAS(e2, "t.yaml:2:41: area.max_e_m: empty area");
}

TEST(ScenarioErrors, EchelonsOverlappingOrOutsideTheMap) {
  const auto e = errors_of(
      "origin: {lat_deg: 52, lon_deg: 4}\n"
      "area: {size_m: 2000, max_alt_m: 100}\n"
      "echelons:\n"
      "  - [60, 80]\n"
      "  - [70, 90]\n"
      "  - [90, 110]\n");
  EXPECT_HAS(e, "t.yaml:5:5: echelons[1]: overlaps or is below the previous echelon [60, 80]");
  EXPECT_HAS(e, "t.yaml:6:5: echelons[2]: ceiling 110 m is above the map's top");
  // Without echelons the defaults (60-120 m) must fit under the map's top.
  const auto e2 = errors_of(
      "origin: {lat_deg: 52, lon_deg: 4}\n"
      "area: {size_m: 2000, max_alt_m: 100}\n");
  EXPECT_HAS(e2, "area: the default echelons reach 120 m");
}

TEST(ScenarioErrors, MissingFilesAndKeys) {
  const auto dir = temp_dir("missing");
  write(dir / "s.yaml", kBase + "city:\n  geojson: nowhere.geojson\n");
  auto r = load_scenario(dir / "s.yaml");
  ASSERT_FALSE(r.ok());
  EXPECT_HAS(r.error(), (dir / "s.yaml").string() + ":4:12: city.geojson: file not found: " +
                            (dir / "nowhere.geojson").string());
  auto r2 = load_scenario(dir / "absent.yaml");
  ASSERT_FALSE(r2.ok());
  EXPECT_HAS(r2.error(), "absent.yaml: cannot open the scenario file (no such file)");
  const auto e = errors_of("area: {size_m: 100}\n");
  EXPECT_HAS(e, "t.yaml:1:1: origin: required key is missing");
  const auto e2 = errors_of("origin: {lon_deg: 4}\narea: {size_m: 100}\n");
  EXPECT_HAS(e2, "t.yaml:1:9: origin.lat_deg: required key is missing");
}

TEST(ScenarioErrors, YamlSyntaxAndDuplicateKeys) {
  const auto e = errors_of(kBase + "fleet: {count: [1, 2}\n");
  EXPECT_HAS(e, "t.yaml:3:");
  EXPECT_HAS(e, "(yaml):");
  const auto e2 = errors_of(kBase + "seed: 1\nseed: 2\n");
  EXPECT_HAS(e2, "t.yaml:4:1: seed: duplicate key");
}

TEST(ScenarioErrors, EnumsAndShapes) {
  const auto e =
      errors_of(kBase +
                "echelon_policy: random\n"
                "avoidance: {mode: swerve}\n"
                "zones:\n"
                "  - {floor_m: 0}\n"
                "  - {center_m: [0, 0], radius_m: 5, polygon_m: [[0, 0], [1, 0], [0, 1]]}\n");
  EXPECT_HAS(e, "t.yaml:3:17: echelon_policy: must be single, heading, length or conflict-aware");
  EXPECT_HAS(e, "t.yaml:4:19: avoidance.mode: must be none or circular, got 'swerve'");
  const auto e2 = errors_of(kBase + "fleet: {planner: a-star}\n");
  EXPECT_HAS(e2,
             "t.yaml:3:18: fleet.planner: unknown planner 'a-star' (one of astar, improved, "
             "bidirectional, lining, lining-smoothed, weighted, xdp, xdp-shortcut, "
             "weighted-shortcut)");
  EXPECT_HAS(e, "t.yaml:6:5: zones[0]: needs a shape");
  EXPECT_HAS(e, "t.yaml:7:5: zones[1]: give only one shape");
}

TEST(ScenarioErrors, ZoneOutsideTheAreaAndDuplicateIds) {
  const auto e = errors_of(kBase +
                           "zones:\n"
                           "  - {id: a, center_m: [5000, 0], radius_m: 50}\n"
                           "  - {id: b, center_m: [0, 0], radius_m: 50}\n"
                           "  - {id: b, center_m: [10, 0], radius_m: 50}\n");
  EXPECT_HAS(e, "t.yaml:4:5: zones[0]: zone 'a' lies entirely outside the area");
  EXPECT_HAS(e, "t.yaml:6:10: zones[2].id: duplicate zone id 'b'");
}

TEST(ScenarioErrors, GeojsonErrorsNameTheGeojsonFile) {
  const auto dir = temp_dir("geojson-errors");
  write(dir / "b.geojson",
        "{\"type\": \"FeatureCollection\", \"features\": [\n"
        "  {\"type\": \"Feature\", \"properties\": {\"height\": -4},\n"
        "   \"geometry\": {\"type\": \"Polygon\", \"coordinates\": [[[4, 52], [4.001, 52], "
        "[4.001, 52.001], [4, 52]]]}},\n"
        "  {\"type\": \"Feature\", \"properties\": {},\n"
        "   \"geometry\": {\"type\": \"Point\", \"coordinates\": [4, 52]}}\n"
        "]}\n");
  write(dir / "s.yaml", kBase + "city: {geojson: b.geojson}\n");
  auto r = load_scenario(dir / "s.yaml");
  ASSERT_FALSE(r.ok());
  const std::string g = (dir / "b.geojson").string();
  EXPECT_HAS(r.error(), g + ":2:48: features[0].properties.height: must be a positive height");
  EXPECT_HAS(r.error(), g + ":5:25: features[1].geometry.type: expected Polygon or MultiPolygon");
}

TEST(ScenarioErrors, AllErrorsAreCollectedUpToTheCap) {
  std::string many = kBase + "zones:\n";
  for (int i = 0; i < 80; ++i) many += "  - {center_m: [0, 0], radius_m: -1}\n";
  const auto e = errors_of(many);
  int lines = 0;
  for (char c : e) lines += c == '\n';
  EXPECT_EQ(lines, skylane::sim::kMaxErrors);  // 50 errors + "... and 30 more"
  EXPECT_HAS(e, "... and 30 more");
  // Errors in different sections all appear.
  const auto e2 = errors_of(kBase + "uav: {mass_kg: 0}\nsim: {duration_s: -1}\n");
  EXPECT_HAS(e2, "uav.mass_kg");
  EXPECT_HAS(e2, "sim.duration_s");
}

TEST(ScenarioErrors, FleetConsistency) {
  const auto e = errors_of(kBase +
                           "fleet:\n"
                           "  cruise_speed_mps: [10, 30]\n"
                           "  min_trip_m: 5000\n"
                           "  departure_window_s: [100, 50]\n");
  EXPECT_HAS(e, "t.yaml:4:21: fleet.cruise_speed_mps: max cruise speed 30 m/s exceeds");
  EXPECT_HAS(e, "t.yaml:6:23: fleet.departure_window_s: end (50 s) is before start (100 s)");
  const auto e2 = errors_of(kBase + "fleet: {min_trip_m: 5000}\n");
  EXPECT_HAS(e2, "t.yaml:3:21: fleet.min_trip_m: no trip can be that long");
  // A default that breaks a rule is named as the default.
  const auto e3 = errors_of("origin: {lat_deg: 52, lon_deg: 4}\narea: {size_m: 300}\n");
  EXPECT_HAS(e3, "t.yaml: fleet.min_trip_m: no trip can be that long");
  EXPECT_HAS(e3, "(the default; set fleet.min_trip_m to change it)");
}

// ------------------------------------------------------------------------------------------
// Overrides (the CLI's --set, sweeps).

TEST(ScenarioOverrides, ApplyBeforeValidation) {
  auto r = load_scenario_text(
      kBase, "t.yaml",
      {{"fleet.count", "50"}, {"echelons", "[[60, 120]]"}, {"echelon_policy", "single"}});
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->fleet.count, 50);
  ASSERT_EQ(r->airspace.echelons.size(), 1u);
  EXPECT_EQ(r->echelon_policy, skylane::traffic::EchelonPolicy::kSingle);
  const auto e = errors_of(kBase, {{"uav.acceptance_radius_m", "3"}});
  EXPECT_HAS(e, "override uav.acceptance_radius_m=3: uav.acceptance_radius_m: must be [1, 2]");
  const auto e2 = errors_of(kBase, {{"origin.lat_deg.x", "1"}});
  EXPECT_HAS(e2, "override origin.lat_deg.x=1");
}

TEST(ScenarioOverrides, ParsedFromKeyValueStrings) {
  auto o = skylane::sim::parse_overrides({"fleet.count=50", "echelons=[[60, 120]]", "name=a=b"});
  ASSERT_TRUE(o.ok()) << o.error();
  ASSERT_EQ(o->size(), 3u);
  EXPECT_EQ((*o)[0], std::make_pair(std::string("fleet.count"), std::string("50")));
  EXPECT_EQ((*o)[1].second, "[[60, 120]]");
  EXPECT_EQ((*o)[2], std::make_pair(std::string("name"), std::string("a=b")));  // first '=' splits
  auto bad = skylane::sim::parse_overrides({"fleet.count=1", "=3"});
  ASSERT_FALSE(bad.ok());
  EXPECT_HAS(bad.error(), "--set =3: expected KEY=VALUE");
  EXPECT_FALSE(skylane::sim::parse_overrides({"novalue"}).ok());
}

TEST(ScenarioSeeds, DerivedPerStreamAndExplicitWins) {
  auto r = load_scenario_text(kBase + "seed: 9\n", "t.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  std::set<std::uint64_t> seeds{r->seed, r->fleet.seed, r->city.seed, r->sim.gps_seed};
  EXPECT_EQ(seeds.size(), 4u);
  EXPECT_EQ(r->fleet.seed, skylane::sim::derive_seed(9, "fleet"));
  EXPECT_NE(skylane::sim::derive_seed(9, "fleet"), skylane::sim::derive_seed(10, "fleet"));
  auto r2 = load_scenario_text(kBase + "seed: 9\nfleet: {seed: 123}\n", "t.yaml");
  ASSERT_TRUE(r2.ok()) << r2.error();
  EXPECT_EQ(r2->fleet.seed, 123u);
}

}  // namespace

namespace {

TEST(ZoneProblem, SameRulesOutsideTheFile) {
  using skylane::planner::NoFlyZone;
  using skylane::sim::zone_problem;
  const skylane::planner::Area area{-1000, -1000, 1000, 1000, 150};
  NoFlyZone z;
  z.polygon.outer = {{0, 0}, {100, 0}, {100, 100}, {0, 100}};
  z.ceiling_m = 120;
  EXPECT_FALSE(zone_problem(z, area));
  auto bow = z;
  bow.polygon.outer = {{0, 0}, {100, 100}, {100, 0}, {0, 100}};
  EXPECT_TRUE(zone_problem(bow, area));
  auto nan = z;
  nan.polygon.outer[1].x() = std::nan("");
  EXPECT_EQ(zone_problem(nan, area).value_or(""), "outer ring: non-finite vertex");
  auto huge = z;
  huge.polygon.outer.assign(1'000'000, {0, 0});
  EXPECT_NE(zone_problem(huge, area).value_or("").find("too many vertices"), std::string::npos);
  auto upside = z;
  upside.floor_m = 130;
  EXPECT_TRUE(zone_problem(upside, area));
  auto far = z;
  for (auto& p : far.polygon.outer) p.x() += 5000;
  EXPECT_EQ(zone_problem(far, area).value_or(""), "zone lies entirely outside the area");
  NoFlyZone c;
  c.shape = NoFlyZone::Shape::kCircle;
  c.radius_m = 0;
  EXPECT_EQ(zone_problem(c, area).value_or(""), "radius must be > 0");
  c.radius_m = 50;
  c.active = skylane::planner::TimeWindow{100, 50};
  EXPECT_TRUE(zone_problem(c, area));
  c.active = skylane::planner::TimeWindow{100, 500};
  EXPECT_FALSE(zone_problem(c, area));
}

}  // namespace

// ------------------------------------------------------------------------------------------
// Moving targets.

TEST(ScenarioTargets, LoadsStraightAndCircularTracks) {
  auto r = load_scenario_text(kBase +
                                  "sim: {duration_s: 100}\n"
                                  "targets:\n"
                                  "  - {id: a, start_m: [0, 0], velocity_mps: [3, 4], stop_s: 50}\n"
                                  "  - {start_m: [100, 100], circle_radius_m: 50,\n"
                                  "     angular_rate_dps: 9, phase_deg: 90}\n"
                                  "fleet: {destination_targets: [target-1, a]}\n"
                                  "target_tracking: {replan_interval_s: 5, replan_distance_m: 8,\n"
                                  "                  clearance_m: 3}\n",
                              "t.yaml");
  ASSERT_TRUE(r.ok()) << r.error();
  ASSERT_EQ(r->targets.size(), 2u);
  EXPECT_EQ(r->targets[0].id, "a");
  EXPECT_EQ(r->targets[0].velocity_mps, Eigen::Vector2d(3, 4));
  EXPECT_EQ(r->targets[0].stop_s, 50);
  EXPECT_EQ(r->targets[1].id, "target-1");
  EXPECT_NEAR(r->targets[1].angular_rate_rps, 9 * kPi / 180, 1e-15);
  EXPECT_NEAR(r->targets[1].phase_rad, kPi / 2, 1e-15);
  EXPECT_EQ(r->fleet_targets, (std::vector<std::size_t>{1, 0}));
  EXPECT_EQ(r->target_tracking.replan_interval_s, 5);
  EXPECT_EQ(r->target_tracking.replan_distance_m, 8);
  EXPECT_EQ(r->target_tracking.clearance_m, 3);
}

TEST(ScenarioTargets, Errors) {
  const auto e =
      errors_of(kBase +
                "sim: {duration_s: 100}\n"                                                  // 3
                "targets:\n"                                                                // 4
                "  - {id: a, start_m: [0, 0], velocity_mps: [3, 4], circle_radius_m: 5}\n"  // 5
                "  - {id: b, start_m: [0, 0], circle_radius_m: 20}\n"                       // 6
                "  - {id: c, start_m: [0, 0], angular_rate_dps: 3}\n"                       // 7
                "  - {id: d, velocity_mps: [1, 0]}\n"                                       // 8
                "  - {id: e, start_m: [0, 0], velocity_mps: [9, 0]}\n"                      // 9
                "  - {id: e, start_m: [10, 10]}\n"                                          // 10
                "  - {id: f, start_m: [900, 0], velocity_mps: [5, 0]}\n"                    // 11
                "  - {id: g, start_m: [0, 0], speeed: 3}\n"                                 // 12
                "  - {id: h, start_m: [0, 0], circle_radius_m: -1, angular_rate_dps: 2}\n"  // 13
                "fleet: {destination_targets: [e, nope]}\n"                                 // 14
                "target_tracking: {replan_interval_s: 0}\n");                               // 15
  EXPECT_HAS(e, "t.yaml:5:44: targets[0].velocity_mps: give either velocity_mps");
  EXPECT_HAS(e, "targets[1].angular_rate_dps: a circular track needs a non-zero angular_rate_dps");
  EXPECT_HAS(e, "t.yaml:7:48: targets[2].angular_rate_dps: only for a circular track");
  EXPECT_HAS(e, "t.yaml:8:5: targets[3].start_m: required key is missing");
  EXPECT_HAS(e, "t.yaml:10:10: targets[5].id: duplicate target id 'e'");
  EXPECT_HAS(e, "t.yaml:11:5: targets[6]: the track leaves free ground: at t = 19");
  EXPECT_HAS(e, "outside the area");
  EXPECT_HAS(e, "t.yaml:12:30: targets[7].speeed: unknown key");
  EXPECT_HAS(e, "t.yaml:13:47: targets[8].circle_radius_m: must be [0, 100000], got -1");
  EXPECT_HAS(e,
             "t.yaml:14:31: fleet.destination_targets[0]: target 'e' moves at 9 m/s, not slower "
             "than the slowest cruise speed");
  EXPECT_HAS(e, "t.yaml:14:34: fleet.destination_targets[1]: unknown target 'nope' (targets: ");
  EXPECT_HAS(e, "t.yaml:15:38: target_tracking.replan_interval_s: must be");
}

TEST(ScenarioTargets, TrackMustStayOnFreeGround) {
  // Procedural city, fully built: blocks of 80 m between 20 m streets centred on x, y = 100 k.
  const std::string city =
      kBase +
      "city: {procedural: {block_m: 80, street_m: 20, fill: 1, setback_m: 2, lots_per_side: 2}}\n"
      "zones: [{id: z, center_m: [300, 300], radius_m: 30}]\n"
      "sim: {duration_s: 100}\n";
  // Along the street x = 0 northwards: free.
  auto ok = load_scenario_text(city + "targets: [{start_m: [0, -400], velocity_mps: [0, 5]}]\n",
                               "t.yaml");
  EXPECT_TRUE(ok.ok()) << ok.error();
  // Inside the building of the south-west lot of block (0, 0).
  auto e = errors_of(city + "targets: [{id: in, start_m: [-970, -970]}]\n");
  EXPECT_HAS(e,
             "t.yaml:6:11: targets[0]: the track leaves free ground: at t = 0 s the target is "
             "at [-970, -970], 0 m from building");
  // Crossing the street into the buildings after 2 s (street half width 10 m, clearance 4 m).
  e = errors_of(city + "targets: [{id: x, start_m: [0, 30], velocity_mps: [3, 0]}]\n");
  EXPECT_HAS(e, "the track leaves free ground: at t = 2");
  // Into the zone's 20 m buffer (circle of 30 m at [300, 300]).
  e = errors_of(city + "targets: [{id: zz, start_m: [300, 245], velocity_mps: [0, 1]}]\n");
  EXPECT_HAS(e, "inside no-fly zone 'z' or its 20 m buffer");
}
