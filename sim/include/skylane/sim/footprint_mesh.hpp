#pragma once
// Buildings as closed triangle meshes: a footprint polygon (outer ring and holes, ENU metres) is
// triangulated by ear clipping with the holes bridged into the outer ring, then extruded into a
// prism [0, height]: bottom cap, top cap and one quad (two triangles) per ring edge. The dynamics
// turns the result into a Bullet btBvhTriangleMeshShape, so collisions follow the real footprint
// (a courtyard is empty air), not its convex hull and not the planning voxels.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "skylane/planner/airspace_spec.hpp"

namespace skylane::sim {

struct Triangulation {
  std::vector<Eigen::Vector2d> vertices_m;  // outer ring then every hole, in input order
  std::vector<std::array<std::uint32_t, 3>> triangles;  // counter-clockwise index triples
};

// Ear-clipping triangulation of a simple polygon with holes (any winding on input). A ring with
// n vertices and h holes gives n + sum(hole sizes) + 2h - 2 triangles. Degenerate input (zero
// area ears, touching holes) still terminates: when no proper ear is left, the least-bad convex
// vertex is clipped.
Triangulation triangulate(const planner::Polygon& footprint);

struct PrismMesh {
  std::vector<Eigen::Vector3d> vertices_m;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

// Closed prism over the footprint from floor_m to top_m (ENU z).
PrismMesh extrude(const planner::Polygon& footprint, double floor_m, double top_m);

}  // namespace skylane::sim
