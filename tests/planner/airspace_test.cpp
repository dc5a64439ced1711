// Airspace: exact volumes against hand-computed distances, the octree against the voxel-centre
// rule evaluated point by point, the planning grids against brute-force exact distances, and the
// .bt file read back with OctoMap itself.
#include "skylane/planner/airspace.hpp"

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "skylane/planner/polygon.hpp"

namespace skylane::planner {
namespace {

// Uniform in [lo, hi) from raw bits (bit-identical everywhere).
double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1.0p-53);
}

Ring rect(double x0, double y0, double x1, double y1) {
  return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

// A random star-shaped (so simple, usually concave) ring around c.
Ring star(std::mt19937_64& rng, const Eigen::Vector2d& c, double r_min, double r_max, int n) {
  Ring ring;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * (i + uniform(rng, 0.1, 0.9)) / n;
    const double r = uniform(rng, r_min, r_max);
    ring.emplace_back(c.x() + r * std::cos(a), c.y() + r * std::sin(a));
  }
  return ring;
}

AirspaceSpec base_spec() {
  AirspaceSpec s;
  s.area = {-500, -500, 500, 500, 150};
  s.resolution_m = 2;
  s.uav_radius_m = 0.5;
  s.zone_buffer_m = 20;
  s.echelons = {{60, 72}, {72, 84}};
  return s;
}

Airspace make(const AirspaceSpec& s) {
  auto r = Airspace::build(s);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error());
  return std::move(*r);
}

// The map of record as OctoMap itself reads it from the written .bt file (null: not written).
std::unique_ptr<octomap::OcTree> read_back(const Airspace& air, const std::string& file) {
  const auto path = std::filesystem::temp_directory_path() / file;
  if (!air.write_bt(path).ok()) return nullptr;
  auto tree = std::make_unique<octomap::OcTree>(path.string());
  std::filesystem::remove(path);
  return tree;
}

Eigen::Vector3d voxel_centre(const Eigen::Vector3d& p, double res) {
  return res * ((p / res).array().floor() + 0.5).matrix();
}

TEST(Airspace, BuildingVolumeIsTheFootprintGrownByTheUavRadius) {
  AirspaceSpec s = base_spec();
  s.buildings.push_back({"b0", {rect(-10, -10, 10, 10), {}}, 30});
  const Airspace air = make(s);
  // Walls: inflated by 0.5 m.
  EXPECT_FALSE(air.is_free({10.49, 0, 10}, 0));
  EXPECT_TRUE(air.is_free({10.51, 0, 10}, 0));
  EXPECT_FALSE(air.is_free({0, -10.49, 29.9}, 0));
  // Roof: the cap is 0.5 m high.
  EXPECT_FALSE(air.is_free({0, 0, 30.49}, 0));
  EXPECT_TRUE(air.is_free({0, 0, 30.51}, 0));
  // Rounded corner: distance sqrt(2) * 0.3 = 0.424 inside, sqrt(2) * 0.36 = 0.509 outside.
  EXPECT_FALSE(air.is_free({10.3, 10.3, 5}, 0));
  EXPECT_TRUE(air.is_free({10.36, 10.36, 5}, 0));
  // Over the roof edge: (0.3, 0.3) away in (x, z) is 0.424 < 0.5.
  EXPECT_FALSE(air.is_free({10.3, 0, 30.3}, 0));
  EXPECT_TRUE(air.is_free({10.36, 0, 30.36}, 0));
  const Occupant o = air.occupant({0, 0, 1}, 0);
  EXPECT_EQ(o.kind, Occupant::Kind::kBuilding);
  EXPECT_EQ(o.id, "b0");
  EXPECT_NEAR(air.clearance_m({15, 0, 10}, 0), 4.5, 1e-12);
  EXPECT_NEAR(air.clearance_m({0, 0, 40}, 0), 9.5, 1e-12);
  EXPECT_NEAR(air.clearance_m({13, 14, 30}, 0), 5.0 - 0.5, 1e-12);
}

TEST(Airspace, ZoneBufferEdgeIsExactAndTheOctreeWithinOneVoxel) {
  AirspaceSpec s = base_spec();
  NoFlyZone z;
  z.id = "z0";
  z.polygon = {rect(100, 100, 200, 200), {}};
  z.floor_m = 0;
  z.ceiling_m = 100;
  s.zones.push_back(z);
  const Airspace air = make(s);
  // Exact: the buffer edge is 20 m from the polygon, horizontally only.
  EXPECT_FALSE(air.is_free({219.99, 150, 50}, 0));
  EXPECT_TRUE(air.is_free({220.01, 150, 50}, 0));
  EXPECT_FALSE(air.is_free({150, 80.01, 50}, 0));
  EXPECT_TRUE(air.is_free({150, 79.99, 50}, 0));
  EXPECT_TRUE(air.is_free({150, 80.01, 100.01}, 0));  // above the ceiling: no vertical buffer
  // Round buffer corner: 20 m from (200, 200) along the diagonal.
  const double d = 20 / std::sqrt(2.0);
  EXPECT_FALSE(air.is_free({200 + d - 0.01, 200 + d - 0.01, 50}, 0));
  EXPECT_TRUE(air.is_free({200 + d + 0.01, 200 + d + 0.01, 50}, 0));
  EXPECT_EQ(air.occupant({219, 150, 50}, 0).kind, Occupant::Kind::kZone);
  // The octree: one voxel (2 m) inside the edge is occupied, one voxel outside is not.
  for (double y = 101; y < 200; y += 7.3) {
    EXPECT_TRUE(air.octree_occupied({220 - 2, y, 50})) << y;
    EXPECT_FALSE(air.octree_occupied({220 + 2, y, 50})) << y;
    EXPECT_TRUE(air.octree_occupied({y, 80 + 2, 50})) << y;
    EXPECT_FALSE(air.octree_occupied({y, 80 - 2, 50})) << y;
  }
  EXPECT_TRUE(air.octree_occupied({150, 150, 1}));
  EXPECT_TRUE(air.octree_occupied({150, 150, 99}));
  EXPECT_FALSE(air.octree_occupied({150, 150, 103}));
}

// The tracking margin grows the planned volume of a zone (not of a building) by exactly that much:
// with a 20 m buffer and a 3 m margin the edge is 23 m from the polygon, and clearance_m counts
// from there. Grids follow the volume, so a planned route keeps the margin too.
TEST(Airspace, ZoneMarginGrowsTheZoneVolumeBeyondTheBuffer) {
  AirspaceSpec s = base_spec();
  NoFlyZone z;
  z.polygon = {rect(100, 100, 200, 200), {}};
  s.zones.push_back(z);
  s.buildings.push_back({"b0", {rect(-10, -10, 10, 10), {}}, 30});
  s.zone_margin_m = 3;
  const Airspace air = make(s);
  EXPECT_FALSE(air.is_free({222.99, 150, 50}, 0));
  EXPECT_TRUE(air.is_free({223.01, 150, 50}, 0));
  EXPECT_NEAR(air.clearance_m({230, 150, 50}, 0), 30.0 - 23.0, 1e-9);
  EXPECT_NEAR(air.clearance_m({150, 150, 50}, 0), -23.0, 1e-9);  // inside: distance counts 0
  // Buildings keep the UAV radius alone.
  EXPECT_FALSE(air.is_free({10.49, 0, 10}, 0));
  EXPECT_TRUE(air.is_free({10.51, 0, 10}, 0));
  // The echelon grid: the cell [222, 224) x [150, 152) reaches to 221 m grown by half a cell
  // (kRecord), inside 23 m: blocked; [226, 228) reaches 225 m: free.
  const auto g = air.grid_for_echelon(0, 0);
  auto cell = [&](double e_m, double n_m) {
    return g->is_blocked(static_cast<int>(std::floor((e_m - g->origin_m.x()) / g->res_m)),
                         static_cast<int>(std::floor((n_m - g->origin_m.y()) / g->res_m)), 0);
  };
  EXPECT_TRUE(cell(223, 151));
  EXPECT_FALSE(cell(227, 151));
  s.zone_margin_m = -1;
  const auto bad = Airspace::build(s);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("zone_margin_m"), std::string::npos) << bad.error();
}

// The building margin grows every building's volume beyond the UAV radius, walls and roof alike:
// radius 0.5 m + margin 1.5 m puts the surface 2 m from the footprint, clearance_m counts from
// there, columns and grids follow. Zones keep their own growth.
TEST(Airspace, BuildingMarginGrowsTheBuildingVolumeBeyondTheUavRadius) {
  AirspaceSpec s = base_spec();
  s.buildings.push_back({"b0", {rect(-10, -10, 10, 10), {}}, 100});
  NoFlyZone z;
  z.polygon = {rect(100, 100, 200, 200), {}};
  s.zones.push_back(z);
  const auto cell_at = [](const VoxelGrid& g, double e_m, double n_m) {
    return g.is_blocked(static_cast<int>(std::floor((e_m - g.origin_m.x()) / g.res_m)),
                        static_cast<int>(std::floor((n_m - g.origin_m.y()) / g.res_m)), 0);
  };
  {
    // Without a margin, the cell [12, 14) x [0, 2) grown by half a cell reaches 11 m: 1 m from
    // the wall, outside the 0.5 m radius: free.
    const Airspace air = make(s);
    EXPECT_FALSE(cell_at(*air.grid_for_echelon(0, 0), 13, 1));
  }
  s.building_margin_m = 1.5;
  const Airspace air = make(s);
  EXPECT_FALSE(air.is_free({11.99, 0, 10}, 0));
  EXPECT_TRUE(air.is_free({12.01, 0, 10}, 0));
  EXPECT_FALSE(air.is_free({0, -11.99, 50}, 0));
  EXPECT_FALSE(air.is_free({0, 0, 101.99}, 0));  // the roof cap is 2 m high
  EXPECT_TRUE(air.is_free({0, 0, 102.01}, 0));
  // Rounded corner: 1.40 * sqrt(2) = 1.980 inside, 1.42 * sqrt(2) = 2.008 outside.
  EXPECT_FALSE(air.is_free({11.40, 11.40, 5}, 0));
  EXPECT_TRUE(air.is_free({11.42, 11.42, 5}, 0));
  EXPECT_EQ(air.occupant({11.5, 0, 10}, 0).kind, Occupant::Kind::kBuilding);
  EXPECT_NEAR(air.clearance_m({15, 0, 10}, 0), 5.0 - 2.0, 1e-12);
  EXPECT_NEAR(air.clearance_m({0, 0, 110}, 0), 10.0 - 2.0, 1e-12);
  EXPECT_NEAR(air.clearance_m({13, 14, 100}, 0), 5.0 - 2.0, 1e-12);
  EXPECT_FALSE(air.column_free({11.5, 0}, 0, 60, 0));
  EXPECT_TRUE(air.column_free({12.5, 0}, 0, 60, 0));
  // The zone's volume is the 20 m buffer as before.
  EXPECT_FALSE(air.is_free({219.99, 150, 50}, 0));
  EXPECT_TRUE(air.is_free({220.01, 150, 50}, 0));
  // The echelon grid: [12, 14) grown to 11 m is now inside 2 m: blocked; [14, 16) reaches 13 m,
  // 3 m from the wall: free.
  const auto g = air.grid_for_echelon(0, 0);
  EXPECT_TRUE(cell_at(*g, 13, 1));
  EXPECT_FALSE(cell_at(*g, 15, 1));
  s.building_margin_m = -0.5;
  const auto bad = Airspace::build(s);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("building_margin_m"), std::string::npos) << bad.error();
}

TEST(Airspace, ConcaveFootprintsAndHoles) {
  AirspaceSpec s = base_spec();
  // An L: the square [0, 40]^2 without its top-right quarter.
  Ring l{{0, 0}, {40, 0}, {40, 20}, {20, 20}, {20, 40}, {0, 40}};
  s.buildings.push_back({"L", {l, {}}, 20});
  // A courtyard block: 60 m square with a 30 m hole.
  s.buildings.push_back({"court", {rect(100, 0, 160, 60), {rect(115, 15, 145, 45)}}, 25});
  const Airspace air = make(s);
  EXPECT_FALSE(air.is_free({10, 10, 5}, 0));
  EXPECT_FALSE(air.is_free({30, 10, 5}, 0));
  EXPECT_TRUE(air.is_free({30, 30, 5}, 0));      // in the notch
  EXPECT_TRUE(air.is_free({20.6, 20.6, 5}, 0));  // 0.6 from the inner corner (both walls)
  EXPECT_FALSE(air.is_free({20.4, 25, 5}, 0));   // 0.4 from the inner wall
  EXPECT_TRUE(air.is_free({130, 30, 5}, 0));     // in the courtyard
  EXPECT_FALSE(air.is_free({115.4, 30, 5}, 0));  // 0.4 from the courtyard wall
  EXPECT_TRUE(air.is_free({115.6, 30, 5}, 0));
  EXPECT_FALSE(air.is_free({105, 30, 5}, 0));  // in the ring of the block
  EXPECT_TRUE(air.octree_occupied({105, 30, 5}));
  EXPECT_FALSE(air.octree_occupied({131, 31, 5}));
  EXPECT_FALSE(air.octree_occupied({31, 31, 5}));
  EXPECT_TRUE(air.octree_occupied({11, 11, 5}));
}

// A hole smaller than a cell, around the cell's centre: the cell still holds building.
TEST(Airspace, CellAroundATinyHoleIsBlocked) {
  AirspaceSpec s = base_spec();
  s.buildings.push_back({"pierced", {rect(0, 0, 30, 30), {rect(12.6, 12.6, 13.4, 13.4)}}, 20});
  const Airspace air = make(s);
  EXPECT_FALSE(air.is_free({13, 13, 10}, 0));  // 0.4 m from the hole's walls
  const VoxelGrid g = air.grid_for_cells({0, 0, 0}, {15, 15, 10}, 0);
  EXPECT_TRUE(g.is_blocked(6, 6, 5));  // the cell [12, 14]^2 around the hole
}

TEST(Airspace, ZonesCrossingTheAreaEdge) {
  AirspaceSpec s = base_spec();
  NoFlyZone c;
  c.id = "edge-circle";
  c.shape = NoFlyZone::Shape::kCircle;
  c.center_m = {490, 0};
  c.radius_m = 50;
  c.floor_m = 0;
  c.ceiling_m = 400;  // above the map top
  s.zones.push_back(c);
  NoFlyZone p;
  p.id = "corner";
  p.polygon = {rect(-700, -700, -450, -450), {}};
  p.floor_m = 10;
  p.ceiling_m = 50;
  s.zones.push_back(p);
  const Airspace air = make(s);
  EXPECT_EQ(air.occupant({499, 0, 140}, 0).kind, Occupant::Kind::kZone);
  EXPECT_EQ(air.occupant({501, 0, 140}, 0).kind, Occupant::Kind::kOutside);
  EXPECT_EQ(air.occupant({-499, -499, 30}, 0).kind, Occupant::Kind::kZone);
  EXPECT_TRUE(air.is_free({-499, -499, 5}, 0));   // below the floor
  EXPECT_TRUE(air.is_free({-420, -499, 30}, 0));  // 30 m from the polygon
  EXPECT_TRUE(air.octree_occupied({499, 0, 149}));
  EXPECT_TRUE(air.octree_occupied({-499, -499, 31}));
  EXPECT_FALSE(air.octree_occupied({503, 0, 50}));   // nothing is drawn outside the area
  EXPECT_FALSE(air.octree_occupied({499, 0, 153}));  // nor above it
  const auto g = air.grid_for_echelon(0, 0);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->nx, 500);
  EXPECT_TRUE(g->is_blocked(g->nx - 1, g->ny / 2, 0));
  EXPECT_FALSE(g->is_blocked(g->nx / 2, g->ny / 2, 0));
}

TEST(Airspace, TimeWindowsAndSwitchesRebuildTheGrids) {
  AirspaceSpec s = base_spec();
  NoFlyZone z;
  z.id = "event";
  z.shape = NoFlyZone::Shape::kCircle;
  z.center_m = {0, 0};
  z.radius_m = 30;
  z.floor_m = 0;
  z.ceiling_m = 150;
  z.active = TimeWindow{100, 200};
  s.zones.push_back(z);
  Airspace air = make(s);
  const Eigen::Vector3d p(0, 0, 65);
  EXPECT_TRUE(air.is_free(p, 99.9));
  EXPECT_FALSE(air.is_free(p, 100));
  EXPECT_FALSE(air.is_free(p, 199.9));
  EXPECT_TRUE(air.is_free(p, 200));
  const auto before = air.grid_for_echelon(0, 50);
  const auto during = air.grid_for_echelon(0, 150);
  const int cx = 250, cy = 250;  // the cell holding (1, 1)
  EXPECT_FALSE(before->is_blocked(cx, cy, 0));
  EXPECT_TRUE(during->is_blocked(cx, cy, 0));
  EXPECT_EQ(during.get(), air.grid_for_echelon(0, 160).get());  // cached: same active set
  const auto rev = air.revision();
  air.set_zone_active(0, false);
  EXPECT_GT(air.revision(), rev);
  EXPECT_TRUE(air.is_free(p, 150));
  EXPECT_FALSE(air.grid_for_echelon(0, 150)->is_blocked(cx, cy, 0));
  air.set_zone_active(0, true);
  NoFlyZone extra;
  extra.id = "added";
  extra.polygon = {rect(300, 300, 320, 320), {}};
  extra.floor_m = 0;
  extra.ceiling_m = 150;
  const int idx = air.add_zone(extra);
  EXPECT_EQ(idx, 1);
  EXPECT_FALSE(air.is_free({310, 310, 65}, 0));
  EXPECT_TRUE(air.grid_for_echelon(0, 0)->is_blocked(405, 405, 0));
  air.remove_zone(0);
  EXPECT_TRUE(air.is_free(p, 150));
  EXPECT_EQ(air.occupant({310, 310, 65}, 0).index, 0);
  EXPECT_FALSE(air.try_add_zone(NoFlyZone{}).ok());  // an empty polygon is refused
}

TEST(Airspace, EchelonGridCoversTheBandCentres) {
  AirspaceSpec s = base_spec();
  const Airspace air = make(s);
  const auto g = air.grid_for_echelon(0, 0);  // [60, 72] at 2 m: centres 61 ... 71
  ASSERT_TRUE(g);
  EXPECT_EQ(g->nz, 6);
  EXPECT_DOUBLE_EQ(g->center(0, 0, 0).z(), 61);
  EXPECT_DOUBLE_EQ(g->center(0, 0, 5).z(), 71);
  EXPECT_DOUBLE_EQ(g->center(0, 0, 0).x(), -499);
  EXPECT_EQ(g->nx, 500);
  EXPECT_EQ(g->ny, 500);
  EXPECT_EQ(air.grid_for_echelon(7, 0), nullptr);
  const auto full = air.full_grid(0);
  EXPECT_EQ(full->nz, 75);
}

// The grid rule, brute force: every point of a free cell is clear (checked at its centre and its
// corners with the exact polygon distance), and every blocked cell's centre comes within one cell
// diagonal of the clearance (the grid is not blocked needlessly: it tests the cell grown by half a
// cell on each side).
TEST(Airspace, GridInflationIsConservativeAgainstExactDistances) {
  std::mt19937_64 rng(20260513);
  for (int layout = 0; layout < 6; ++layout) {
    AirspaceSpec s = base_spec();
    s.area = {-150, -150, 150, 150, 120};
    s.resolution_m = layout % 2 == 0 ? 2.0 : 3.0;
    s.echelons = {{60, 66}};
    std::vector<Polygon> polys;
    for (int k = 0; k < 4; ++k) {
      NoFlyZone z;
      z.id = "z" + std::to_string(k);
      const Eigen::Vector2d c(uniform(rng, -130, 130), uniform(rng, -130, 130));
      z.polygon.outer = star(rng, c, 10, 60, 7 + k);
      if (k == 3) z.polygon.holes.push_back(star(rng, c, 3, 6, 5));
      z.floor_m = 0;
      z.ceiling_m = 100;
      polys.push_back(z.polygon);
      s.zones.push_back(z);
    }
    std::vector<Building> blds;
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector2d c(uniform(rng, -130, 130), uniform(rng, -130, 130));
      s.buildings.push_back(
          {"b" + std::to_string(k), {star(rng, c, 4, 15, 6), {}}, uniform(rng, 55, 70)});
    }
    const Airspace air = make(s);
    const auto g = air.grid_for_echelon(0, 0);
    ASSERT_TRUE(g);
    const double half = 0.5 * s.resolution_m;
    int free_cells = 0, blocked_cells = 0;
    for (int z = 0; z < g->nz; ++z) {
      for (int y = 0; y < g->ny; ++y) {
        for (int x = 0; x < g->nx; ++x) {
          const Eigen::Vector3d c = g->center(x, y, z);
          double zone_d = std::numeric_limits<double>::infinity();
          for (const auto& p : polys)
            zone_d = std::min(zone_d, distance_to_polygon(p, c.head<2>()));
          double bld_d = std::numeric_limits<double>::infinity();
          for (const auto& b : s.buildings) {
            const double dh = distance_to_polygon(b.footprint, c.head<2>());
            const double dv = std::max(0.0, c.z() - b.height_m);
            bld_d = std::min(bld_d, std::hypot(dh, dv));
          }
          if (!g->is_blocked(x, y, z)) {
            ++free_cells;
            ASSERT_GT(zone_d, s.zone_buffer_m) << layout << " " << x << " " << y;
            ASSERT_GT(bld_d, s.uav_radius_m) << layout << " " << x << " " << y;
            // Corners of one free cell in five (the centre test above covers them all).
            for (int corner = 0; (x + y + z) % 5 == 0 && corner < 8; ++corner) {
              const Eigen::Vector3d q =
                  c + half * Eigen::Vector3d(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1,
                                             corner & 4 ? 1 : -1);
              // Edge cells may reach past the area box; the clearance is what must hold there.
              ASSERT_GT(air.clearance_m(q, 0), 0) << layout << " corner of " << x << " " << y;
              for (const auto& p : polys)
                ASSERT_GT(distance_to_polygon(p, q.head<2>()), s.zone_buffer_m);
            }
          } else {
            ++blocked_cells;
            // The grid tests the cell grown by half a cell on each side: its corners are a
            // full cell diagonal from the centre.
            const double h3 = std::sqrt(3.0) * s.resolution_m;
            ASSERT_TRUE(zone_d <= s.zone_buffer_m + h3 || bld_d <= s.uav_radius_m + h3)
                << "needlessly blocked " << layout << " " << x << " " << y << " " << z;
          }
        }
      }
    }
    EXPECT_GT(free_cells, 0);
    EXPECT_GT(blocked_cells, 0);
  }
}

// The grids against the map of record read back from its .bt file (OctoMap's own reader, not the
// airspace's code): no free cell of an echelon grid or of the full grid comes nearer than one
// cell to an occupied leaf box (exact box-box distance, brute force over every leaf), so a leg
// through free cells never meets an occupied voxel, whatever probe radius below one cell the FCL
// check uses. Lattice-aligned blocks (walls on cell faces, the case that failed: downtown-dense)
// and random concave footprints, at 1 m and 2 m, with a zone.
TEST(Airspace, FreeCellsKeepOneCellFromEveryOccupiedOctreeLeaf) {
  std::mt19937_64 rng(20261213);
  for (const double res : {1.0, 2.0}) {
    AirspaceSpec s = base_spec();
    s.resolution_m = res;
    s.area = {-30, -30, 30, 30, 32};
    s.echelons = {{20, 26}, {26, 30}};  // under the tallest blocks (35 m)
    for (int bx = -2; bx < 2; ++bx) {   // 16 m blocks, 4 m streets, walls on the lattice
      for (int by = -2; by < 2; ++by) {
        const double x0 = bx * 20.0 + 2, y0 = by * 20.0 + 2;
        s.buildings.push_back(
            {"blk", {rect(x0, y0, x0 + 16, y0 + 16), {}}, std::floor(uniform(rng, 15, 35))});
      }
    }
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d c(uniform(rng, -35, 35), uniform(rng, -35, 35));
      s.buildings.push_back({"star", {star(rng, c, 1.5, 4, 6), {}}, uniform(rng, 18, 28)});
    }
    NoFlyZone z;
    z.shape = NoFlyZone::Shape::kCircle;
    z.center_m = {-28, 25};
    z.radius_m = 3;
    z.floor_m = 0;
    z.ceiling_m = 32;
    s.zones.push_back(z);
    const Airspace air = make(s);
    const auto back_ptr = read_back(air, "skylane_grid_vs_octree.bt");
    ASSERT_TRUE(back_ptr);
    const octomap::OcTree& back = *back_ptr;
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> leaves;  // (lo, hi) boxes
    for (auto it = back.begin_leafs(), end = back.end_leafs(); it != end; ++it) {
      if (!back.isNodeOccupied(*it)) continue;
      const Eigen::Vector3d c(it.getX(), it.getY(), it.getZ());
      const Eigen::Vector3d h = Eigen::Vector3d::Constant(0.5 * it.getSize());
      leaves.emplace_back(c - h, c + h);
    }
    ASSERT_GT(leaves.size(), 100u);
    // Sorted by lo.x: only leaves with lo.x in [cell lo.x - res - largest leaf, cell hi.x + res]
    // can come nearer than res along x (an exact filter, not an approximation).
    std::sort(leaves.begin(), leaves.end(),
              [](const auto& a, const auto& b) { return a.first.x() < b.first.x(); });
    double largest = 0;
    for (const auto& [llo, lhi] : leaves) largest = std::max(largest, lhi.x() - llo.x());
    auto box_distance = [](const Eigen::Vector3d& alo, const Eigen::Vector3d& ahi,
                           const Eigen::Vector3d& blo, const Eigen::Vector3d& bhi) {
      const Eigen::Vector3d gap = (blo - ahi).cwiseMax(alo - bhi).cwiseMax(Eigen::Vector3d::Zero());
      return gap.norm();
    };
    std::vector<std::shared_ptr<const VoxelGrid>> grids{
        air.grid_for_echelon(0, 0), air.grid_for_echelon(1, 0), air.full_grid(0)};
    for (const auto& g : grids) {
      ASSERT_TRUE(g);
      int free_cells = 0;
      for (int z = 0; z < g->nz; ++z) {
        for (int y = 0; y < g->ny; ++y) {
          for (int x = 0; x < g->nx; ++x) {
            if (g->is_blocked(x, y, z)) continue;
            ++free_cells;
            const Eigen::Vector3d lo = g->center(x, y, z) - Eigen::Vector3d::Constant(0.5 * res);
            const Eigen::Vector3d hi = lo + Eigen::Vector3d::Constant(res);
            auto it = std::lower_bound(leaves.begin(), leaves.end(), lo.x() - res - largest - 1e-9,
                                       [](const auto& l, double v) { return l.first.x() < v; });
            for (; it != leaves.end() && it->first.x() <= hi.x() + res; ++it) {
              const auto& [llo, lhi] = *it;
              ASSERT_GE(box_distance(lo, hi, llo, lhi), res * (1 - 1e-9))
                  << "res " << res << " free cell " << x << " " << y << " " << z << " near leaf "
                  << llo.transpose();
            }
          }
        }
      }
      EXPECT_GT(free_cells, g->nx * g->ny / 4) << "res " << res;
    }
  }
}

// GridRule::kExact (the simulator's manoeuvre veto) tests the closed cell itself: every free
// kRecord cell is free there too, and every free kExact cell is still clear at its centre and
// corners (exact distances), with blocked kExact cells within half a diagonal of the clearance.
TEST(Airspace, ExactRuleGridIsTheUngrownCellTest) {
  std::mt19937_64 rng(5);
  AirspaceSpec s = base_spec();
  s.area = {-100, -100, 100, 100, 100};
  s.echelons = {{60, 66}};
  for (int k = 0; k < 12; ++k) {
    const Eigen::Vector2d c(uniform(rng, -90, 90), uniform(rng, -90, 90));
    s.buildings.push_back({"b", {star(rng, c, 3, 12, 6), {}}, uniform(rng, 55, 70)});
  }
  const Airspace air = make(s);
  const auto rec = air.grid_for_echelon(0, 0);
  const auto ex = air.grid_for_echelon(0, 0, GridRule::kExact);
  ASSERT_TRUE(rec && ex);
  const double half = 0.5 * s.resolution_m;
  int only_exact = 0;
  for (int z = 0; z < ex->nz; ++z) {
    for (int y = 0; y < ex->ny; ++y) {
      for (int x = 0; x < ex->nx; ++x) {
        if (!rec->is_blocked(x, y, z)) {
          ASSERT_FALSE(ex->is_blocked(x, y, z)) << x << " " << y;
        }
        const Eigen::Vector3d c = ex->center(x, y, z);
        if (ex->is_blocked(x, y, z)) {
          ASSERT_LE(air.clearance_m(c, 0), std::sqrt(3.0) * half + 1e-9) << x << " " << y;
          continue;
        }
        only_exact += rec->is_blocked(x, y, z);
        for (int corner = 0; corner < 8; ++corner) {
          const Eigen::Vector3d q =
              c +
              half * Eigen::Vector3d(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
          ASSERT_GT(air.clearance_m(q, 0), 0) << x << " " << y << " " << z;
        }
      }
    }
  }
  EXPECT_GT(only_exact, 100);  // the kRecord ring the veto may use
}

// The octree's rule, point by point: a voxel is occupied exactly when its centre is not free
// (checked at random points against the exact volumes; blocks of every size are exercised).
TEST(Airspace, OctreeFollowsTheVoxelCentreRule) {
  std::mt19937_64 rng(7);
  AirspaceSpec s = base_spec();
  s.area = {-300, -300, 300, 300, 120};
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector2d c(uniform(rng, -290, 290), uniform(rng, -290, 290));
    Polygon fp{star(rng, c, 5, 25, 5 + k % 5), {}};
    if (k % 7 == 0) fp.holes.push_back(star(rng, c, 1, 3, 4));
    s.buildings.push_back({"b" + std::to_string(k), fp, uniform(rng, 8, 110)});
  }
  NoFlyZone z;
  z.id = "z";
  z.polygon = {star(rng, {100, -100}, 30, 90, 9), {}};
  z.floor_m = 20;
  z.ceiling_m = 90;
  s.zones.push_back(z);
  NoFlyZone c;
  c.id = "c";
  c.shape = NoFlyZone::Shape::kCircle;
  c.center_m = {-250, 250};
  c.radius_m = 70;
  c.floor_m = 0;
  c.ceiling_m = 1000;
  s.zones.push_back(c);
  const Airspace air = make(s);
  int occupied = 0;
  for (int i = 0; i < 200000; ++i) {
    const Eigen::Vector3d p(uniform(rng, -299.9, 299.9), uniform(rng, -299.9, 299.9),
                            uniform(rng, 0.01, 119.9));
    const Eigen::Vector3d centre = voxel_centre(p, s.resolution_m);
    const bool expect = !air.is_free(centre, 0);
    ASSERT_EQ(air.octree_occupied(p), expect)
        << p.transpose() << " occupant " << static_cast<int>(air.occupant(centre, 0).kind) << " "
        << air.occupant(centre, 0).index << " margin " << air.clearance_m(centre, 0);
    occupied += expect;
  }
  EXPECT_GT(occupied, 10000);
  const AirspaceStats st = air.stats();
  EXPECT_GT(st.occupied_leaves, 0u);
  EXPECT_GT(st.memory_bytes, 0u);
}

// clearance_m against brute force over every obstacle (polygon distances from polygon.hpp), and
// is_free <=> clearance > 0 inside the area; the full grid's free columns are free columns.
TEST(Airspace, ClearanceIsTheNearestSurfaceAndColumnsAgreeWithTheFullGrid) {
  std::mt19937_64 rng(99);
  AirspaceSpec s = base_spec();
  s.area = {-200, -200, 200, 200, 100};
  for (int k = 0; k < 60; ++k) {
    const Eigen::Vector2d c(uniform(rng, -190, 190), uniform(rng, -190, 190));
    s.buildings.push_back(
        {"b" + std::to_string(k), {star(rng, c, 2, 9, 5), {}}, uniform(rng, 5, 90)});
  }
  NoFlyZone z;
  z.polygon = {star(rng, {-50, 80}, 10, 30, 6), {}};
  z.floor_m = 30;
  z.ceiling_m = 70;
  s.zones.push_back(z);
  const Airspace air = make(s);
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d p(uniform(rng, -199, 199), uniform(rng, -199, 199), uniform(rng, 0, 99));
    double want = std::numeric_limits<double>::infinity();
    for (const auto& b : s.buildings) {
      const double dh = distance_to_polygon(b.footprint, p.head<2>());
      want = std::min(want, std::hypot(dh, std::max(0.0, p.z() - b.height_m)) - s.uav_radius_m);
    }
    if (p.z() >= z.floor_m && p.z() <= z.ceiling_m) {
      want = std::min(want, distance_to_polygon(z.polygon, p.head<2>()) - s.zone_buffer_m);
    }
    ASSERT_NEAR(air.clearance_m(p, 0), want, 1e-9) << p.transpose();
    ASSERT_EQ(air.is_free(p, 0), want > 0) << p.transpose();
  }
  const auto g = air.full_grid(0);
  int free_columns = 0;
  for (int y = 0; y < g->ny; y += 3) {
    for (int x = 0; x < g->nx; x += 3) {
      bool all_free = true;
      for (int k = 0; k < g->nz && all_free; ++k) all_free = !g->is_blocked(x, y, k);
      if (!all_free) continue;
      ++free_columns;
      const Eigen::Vector3d c = g->center(x, y, 0);
      ASSERT_TRUE(air.column_free(c.head<2>(), c.z(), g->center(x, y, g->nz - 1).z(), 0))
          << x << " " << y;
    }
  }
  EXPECT_GT(free_columns, 100);
}

TEST(Airspace, BtRoundTripKeepsEveryOccupiedLeaf) {
  std::mt19937_64 rng(11);
  AirspaceSpec s = base_spec();
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector2d c(uniform(rng, -450, 450), uniform(rng, -450, 450));
    s.buildings.push_back(
        {"b" + std::to_string(k), {star(rng, c, 5, 20, 6), {}}, uniform(rng, 10, 90)});
  }
  NoFlyZone z;
  z.polygon = {rect(-100, -100, 0, 50), {}};
  z.floor_m = 0;
  z.ceiling_m = 120;
  s.zones.push_back(z);
  const Airspace air = make(s);
  const auto back_ptr = read_back(air, "skylane_airspace_roundtrip.bt");
  ASSERT_TRUE(back_ptr);
  const octomap::OcTree& back = *back_ptr;
  EXPECT_DOUBLE_EQ(back.getResolution(), 2.0);
  std::set<std::tuple<int, int, int, int>> leaves;
  for (auto it = back.begin_leafs(), end = back.end_leafs(); it != end; ++it) {
    if (back.isNodeOccupied(*it)) {
      leaves.emplace(it.getKey()[0], it.getKey()[1], it.getKey()[2],
                     static_cast<int>(it.getDepth()));
    }
  }
  EXPECT_EQ(leaves.size(), air.stats().occupied_leaves);
  // Every read-back leaf agrees with the airspace's own octree at its centre.
  std::size_t checked = 0;
  for (auto it = back.begin_leafs(), end = back.end_leafs(); it != end && checked < 20000;
       ++it, ++checked) {
    const auto c = it.getCoordinate();
    ASSERT_EQ(back.isNodeOccupied(*it), air.octree_occupied({c.x(), c.y(), c.z()}));
  }
}

TEST(Airspace, ColumnsAndBadInput) {
  AirspaceSpec s = base_spec();
  s.buildings.push_back({"b0", {rect(-10, -10, 10, 10), {}}, 30});
  NoFlyZone z;
  z.polygon = {rect(100, 100, 120, 120), {}};
  z.floor_m = 50;
  z.ceiling_m = 80;
  s.zones.push_back(z);
  const Airspace air = make(s);
  EXPECT_FALSE(air.column_free({0, 0}, 0, 100, 0));
  EXPECT_TRUE(air.column_free({0, 0}, 31, 100, 0));
  EXPECT_FALSE(air.column_free({0, 0}, 30.4, 100, 0));
  EXPECT_TRUE(air.column_free({50, 50}, 0, 120, 0));
  EXPECT_FALSE(air.column_free({110, 110}, 0, 120, 0));
  EXPECT_TRUE(air.column_free({110, 110}, 0, 49, 0));
  EXPECT_FALSE(air.column_free({600, 0}, 0, 10, 0));  // outside the area

  AirspaceSpec bad = base_spec();
  bad.buildings.push_back({"bow", {{{0, 0}, {10, 10}, {10, 0}, {0, 10}}, {}}, 10});
  auto r = Airspace::build(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("airspace.buildings[0] (bow): footprint"), std::string::npos)
      << r.error();
  bad = base_spec();
  bad.resolution_m = 0;
  EXPECT_FALSE(Airspace::build(bad).ok());
  bad = base_spec();
  bad.area.max_e_m = 70000;
  EXPECT_NE(Airspace::build(bad).error().find("octree"), std::string::npos);
  bad = base_spec();
  bad.zones.push_back(z);
  bad.zones[0].ceiling_m = 10;
  EXPECT_NE(Airspace::build(bad).error().find("airspace.zones[0]"), std::string::npos);
}

}  // namespace
}  // namespace skylane::planner
