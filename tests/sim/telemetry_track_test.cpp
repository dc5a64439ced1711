// Recorded telemetry tracks: columns by header name, optional columns, errors with line/column.
#include "skylane/sim/telemetry_track.hpp"

#include <gtest/gtest.h>

#include <sstream>

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {

Result<std::vector<TelemetryMsg>> parse(const std::string& text) {
  std::istringstream in(text);
  return read_telemetry_csv(in, "track.csv", 7);
}

TEST(TelemetryTrack, ReadsColumnsByNameInAnyOrder) {
  const auto t = parse(
      "# recorded 2026-12-01\n"
      "lat_deg,time_s,lon_deg,alt_m,heading_deg,ground_speed_mps,vertical_speed_mps,roll_rate_dps,"
      "extra\n"
      "48.85,0.0,2.35,30,90,10.5,0.5,1.25,x\n"
      "\n"
      "48.8501,0.5,2.3507,30.25,91,10.75,0,-1,y\n");
  ASSERT_TRUE(t.ok()) << t.error();
  ASSERT_EQ(t->size(), 2u);
  const TelemetryMsg& f = (*t)[1];
  EXPECT_EQ(f.uav_id, 7u);
  EXPECT_EQ(f.time_s, 0.5);
  EXPECT_EQ(f.lat_deg, 48.8501);
  EXPECT_EQ(f.lon_deg, 2.3507);
  EXPECT_EQ(f.alt_m, 30.25);
  EXPECT_EQ(f.azimuth_deg, 91.0f);
  EXPECT_EQ(f.ground_speed_mps, 10.75f);
  EXPECT_EQ(f.vertical_speed_mps, 0.0f);
  EXPECT_EQ(f.roll_rate_dps, -1.0f);
}

TEST(TelemetryTrack, OptionalColumnsDefaultToZero) {
  const auto t = parse("time_s,lat_deg,lon_deg,alt_m\n1,48.85,2.35,30\n");
  ASSERT_TRUE(t.ok()) << t.error();
  EXPECT_EQ((*t)[0].azimuth_deg, 0.0f);
  EXPECT_EQ((*t)[0].roll_rate_dps, 0.0f);
}

TEST(TelemetryTrack, ErrorsNameLineColumnAndRule) {
  auto t = parse("time_s,lat_deg,lon_deg\n");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error(), "track.csv:1: header: required column 'alt_m' is missing");
  t = parse("time_s,lat_deg,lon_deg,alt_m\n0,91.5,2,3\n");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error(), "track.csv:2:2: lat_deg: '91.5' is outside [-90, 90]");
  t = parse("time_s,lat_deg,lon_deg,alt_m\n0,1,2,abc\n");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error(), "track.csv:2:4: alt_m: 'abc' is not a finite number");
  t = parse("time_s,lat_deg,lon_deg,alt_m\n0,1,2,nan\n");
  EXPECT_FALSE(t.ok());
  t = parse("time_s,lat_deg,lon_deg,alt_m\n1,1,2,3\n1,1,2,3\n");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error(), "track.csv:3:1: time_s: times must strictly increase");
  t = parse("time_s,lat_deg,lon_deg,alt_m\n0,1,2\n");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.error(), "track.csv:2:4: alt_m: missing value");
  EXPECT_FALSE(parse("").ok());
  EXPECT_FALSE(parse("time_s,lat_deg,lon_deg,alt_m\n").ok());
  EXPECT_FALSE(load_telemetry_csv("/nonexistent/track.csv", 1).ok());
}

}  // namespace
}  // namespace skylane::sim
