// JSON form of the messages: field names as in the IDL, enums by name, floats in their shortest
// decimal form, non-finite numbers as null.
#include "skylane/sim/message_json.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {

TEST(MessageJson, StateHasEveryIdlFieldWithFloatsInShortestForm) {
  StateMsg s;
  s.uav_id = 3;
  s.heading_deg = 12.3f;  // 12.300000190734863 as a double
  s.phase = Phase::kLanding;
  const auto j = to_json(s);
  EXPECT_EQ(j.size(), 14u);
  EXPECT_EQ(j.at("heading_deg").get<double>(), 12.3);
  EXPECT_EQ(j.at("phase"), "landing");
  EXPECT_EQ(j.at("echelon"), 255);
  for (const char* f : {"uav_id", "tick", "sim_time_s", "lat_deg", "lon_deg", "alt_m",
                        "heading_deg", "ground_speed_mps", "vertical_speed_mps", "roll_rate_dps",
                        "echelon", "phase", "waypoint_index", "waypoint_count"}) {
    EXPECT_TRUE(j.contains(f)) << f;
  }
}

TEST(MessageJson, NonFiniteNumbersBecomeNull) {
  CommandMsg c;
  c.kind = CommandKind::kSetRate;
  c.rate = std::numeric_limits<double>::quiet_NaN();
  c.speed_mps = std::numeric_limits<double>::infinity();
  const auto j = to_json(c);
  EXPECT_TRUE(j.at("rate").is_null());
  EXPECT_TRUE(j.at("speed_mps").is_null());
  EXPECT_EQ(j.at("kind"), "rate");
  EXPECT_NO_THROW((void)j.dump());
}

TEST(MessageJson, RemovedZoneCarriesOnlyItsId) {
  ZoneMsg z;
  z.zone_id = "z";
  z.removed = true;
  const auto j = to_json(z);
  EXPECT_EQ(j, (nlohmann::json{{"zone_id", "z"}, {"removed", true}}));
}

TEST(MessageJson, RouteWaypointsAndEventKind) {
  RouteMsg r;
  r.waypoints = {{1, 2, 3}, {4, 5, 6}};
  const auto jr = to_json(r);
  ASSERT_EQ(jr.at("waypoints").size(), 2u);
  EXPECT_EQ(jr["waypoints"][1],
            (nlohmann::json{{"lat_deg", 4.0}, {"lon_deg", 5.0}, {"alt_m", 6.0}}));
  EventMsg e;
  e.kind = EventKind::kCollision;
  EXPECT_EQ(to_json(e).at("kind"), "collision");
}

}  // namespace
}  // namespace skylane::sim
