#pragma once
// Planar polygon geometry in ENU metres: exact predicates used by validation, the airspace
// builder and the test oracles.
#include <optional>
#include <string>

#include "skylane/planner/airspace_spec.hpp"

namespace skylane::planner {

// Signed area of a ring (m^2): > 0 counter-clockwise.
double signed_area(const Ring& ring);

// Even-odd point-in-ring test; points exactly on an edge count as inside.
bool point_in_ring(const Ring& ring, const Eigen::Vector2d& p);

// Inside the outer ring and not strictly inside any hole.
bool point_in_polygon(const Polygon& poly, const Eigen::Vector2d& p);

// Euclidean distance from p to the ring's boundary (m).
double distance_to_ring(const Ring& ring, const Eigen::Vector2d& p);

// Distance from p to the polygon's area: 0 inside, else distance to the nearest boundary.
double distance_to_polygon(const Polygon& poly, const Eigen::Vector2d& p);

// Do segments [a, b] and [c, d] intersect (touching included)?
bool segments_intersect(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                        const Eigen::Vector2d& c, const Eigen::Vector2d& d);

// Why the ring is not a valid simple polygon (fewer than 3 distinct vertices, zero area, two
// non-adjacent edges that cross, repeated vertex), or nullopt when it is. O(n^2): rings are
// small; callers bound their size first.
std::optional<std::string> ring_problem(const Ring& ring);

}  // namespace skylane::planner
