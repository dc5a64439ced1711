// command_problem / zone_problem: every rejection class, the valid forms of every kind, and
// thousands of randomly corrupted commands that must all be rejected.
#include "skylane/sim/command_validation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

CommandMsg spawn() {
  CommandMsg c;
  c.kind = CommandKind::kSpawn;
  c.origin_lat_deg = 48.85;
  c.origin_lon_deg = 2.35;
  c.dest_lat_deg = 48.86;
  c.dest_lon_deg = 2.36;
  c.departure_s = 10;
  c.echelon = 2;
  c.speed_mps = 12;
  return c;
}

// A 200 m square near Paris, counter-clockwise.
ZoneMsg square_zone() {
  ZoneMsg z;
  z.zone_id = "z1";
  z.shape = ZoneShape::kPolygon;
  z.vertices = {{48.850, 2.350}, {48.850, 2.353}, {48.852, 2.353}, {48.852, 2.350}};
  z.floor_m = 0;
  z.ceiling_m = 120;
  z.buffer_m = 20;
  return z;
}

CommandMsg zone_add() {
  CommandMsg c;
  c.kind = CommandKind::kZoneAdd;
  c.zone = square_zone();
  return c;
}

CommandMsg of_kind(CommandKind k) {
  CommandMsg c;
  c.kind = k;
  return c;
}

// Rejected, and the reason names the expected field or rule.
void expect_rejected(const CommandMsg& c, const std::string& mention) {
  const auto p = command_problem(c);
  ASSERT_TRUE(p.has_value()) << "accepted, expected a reason mentioning '" << mention << "'";
  EXPECT_NE(p->find(mention), std::string::npos) << "reason: " << *p;
}

TEST(CommandValidation, WellFormedCommandsOfEveryKindAreAccepted) {
  EXPECT_EQ(command_problem(spawn()), std::nullopt);
  auto ext = spawn();
  ext.external = true;
  ext.echelon = -1;
  ext.speed_mps = 0;
  ext.departure_s = -1;  // next tick
  EXPECT_EQ(command_problem(ext), std::nullopt);
  auto cancel = of_kind(CommandKind::kCancel);
  cancel.uav_id = 7;
  EXPECT_EQ(command_problem(cancel), std::nullopt);
  EXPECT_EQ(command_problem(zone_add()), std::nullopt);
  auto circle = zone_add();
  circle.zone.shape = ZoneShape::kCircle;
  circle.zone.vertices.clear();
  circle.zone.center_lat_deg = 48.85;
  circle.zone.center_lon_deg = 2.35;
  circle.zone.radius_m = 150;
  circle.zone.has_window = true;
  circle.zone.start_s = 0;
  circle.zone.end_s = kInf;  // active until the end
  EXPECT_EQ(command_problem(circle), std::nullopt);
  auto rm = of_kind(CommandKind::kZoneRemove);
  rm.zone_id = "z1";
  EXPECT_EQ(command_problem(rm), std::nullopt);
  EXPECT_EQ(command_problem(of_kind(CommandKind::kPause)), std::nullopt);
  EXPECT_EQ(command_problem(of_kind(CommandKind::kResume)), std::nullopt);
  EXPECT_EQ(command_problem(of_kind(CommandKind::kShutdown)), std::nullopt);
  auto step = of_kind(CommandKind::kStep);
  step.step_ticks = 1;
  EXPECT_EQ(command_problem(step), std::nullopt);
  auto rate = of_kind(CommandKind::kSetRate);
  rate.rate = 0.5;
  EXPECT_EQ(command_problem(rate), std::nullopt);
}

TEST(CommandValidation, RejectsNaNAndInfinities) {
  auto c = spawn();
  c.origin_lat_deg = kNaN;
  expect_rejected(c, "origin_lat_deg is NaN");
  c = spawn();
  c.dest_lon_deg = kInf;
  expect_rejected(c, "dest_lon_deg");
  c = spawn();
  c.departure_s = kNaN;
  expect_rejected(c, "departure_s is NaN");
  c = spawn();
  c.departure_s = kInf;
  expect_rejected(c, "departure_s");
  c = spawn();
  c.speed_mps = kNaN;
  expect_rejected(c, "speed_mps is NaN");
  auto r = of_kind(CommandKind::kSetRate);
  r.rate = kNaN;
  expect_rejected(r, "rate is NaN");
  auto z = zone_add();
  z.zone.vertices[2].lon_deg = kNaN;
  expect_rejected(z, "vertices[2].lon_deg is NaN");
  z = zone_add();
  z.zone.ceiling_m = kNaN;
  expect_rejected(z, "ceiling_m is NaN");
}

TEST(CommandValidation, RejectsLatitudesAndLongitudesOutOfRange) {
  auto c = spawn();
  c.origin_lat_deg = 91;
  expect_rejected(c, "origin_lat_deg = 91 is outside [-90, 90]");
  c = spawn();
  c.dest_lat_deg = -90.000001;
  expect_rejected(c, "dest_lat_deg");
  c = spawn();
  c.origin_lon_deg = 180.5;
  expect_rejected(c, "origin_lon_deg = 180.5 is outside [-180, 180]");
  auto z = zone_add();
  z.zone.vertices[0].lat_deg = 95;
  expect_rejected(z, "vertices[0].lat_deg");
  z = zone_add();
  z.zone.shape = ZoneShape::kCircle;
  z.zone.vertices.clear();
  z.zone.center_lon_deg = -181;
  z.zone.radius_m = 10;
  expect_rejected(z, "center_lon_deg");
}

TEST(CommandValidation, RejectsSpawnPayloadsOutOfRange) {
  auto c = spawn();
  c.dest_lat_deg = c.origin_lat_deg;
  c.dest_lon_deg = c.origin_lon_deg;
  expect_rejected(c, "same point");
  c = spawn();
  c.departure_s = 2e7;
  expect_rejected(c, "departure_s");
  c = spawn();
  c.echelon = -2;
  expect_rejected(c, "echelon = -2");
  c = spawn();
  c.echelon = 255;
  expect_rejected(c, "echelon = 255");
  c = spawn();
  c.speed_mps = -1;
  expect_rejected(c, "speed_mps = -1");
  c = spawn();
  c.speed_mps = 101;
  expect_rejected(c, "speed_mps = 101");
  c = spawn();
  c.uav_id = kNoUav;
  expect_rejected(c, "reserved");
}

TEST(CommandValidation, RejectsUnknownKindsAndShapes) {
  CommandMsg c;
  c.kind = static_cast<CommandKind>(9);
  expect_rejected(c, "kind = 9 is not a known command");
  c.kind = static_cast<CommandKind>(0xFFFFFFFFu);
  expect_rejected(c, "not a known command");
  auto z = zone_add();
  z.zone.shape = static_cast<ZoneShape>(2);
  expect_rejected(z, "shape = 2 is not a known shape");
}

TEST(CommandValidation, RejectsBadPolygons) {
  auto z = zone_add();
  // Bow tie: edges 0 and 2 cross.
  z.zone.vertices = {{48.850, 2.350}, {48.852, 2.353}, {48.852, 2.350}, {48.850, 2.353}};
  expect_rejected(z, "self-intersecting");
  z = zone_add();
  z.zone.vertices.resize(2);
  expect_rejected(z, "needs >= 3");
  z = zone_add();
  z.zone.vertices = {{48.85, 2.35}, {48.851, 2.351}, {48.852, 2.352}};  // collinear
  expect_rejected(z, "zero area");
  z = zone_add();
  z.zone.vertices[3] = z.zone.vertices[1];
  expect_rejected(z, "same point");
  z = zone_add();
  z.zone.vertices = {{0, 0}, {0, 10}, {10, 10}, {10, 0}};  // ~1,100 km across
  expect_rejected(z, "span more than");
}

TEST(CommandValidation, RejectsOversizedSequencesWhateverTheKind) {
  auto z = zone_add();
  // 1,001 points on a circle of 500 m: a valid simple polygon, only too many points.
  z.zone.vertices.clear();
  for (int i = 0; i < 1001; ++i) {
    const double a = 2 * M_PI * i / 1001;
    z.zone.vertices.push_back({48.85 + 0.0045 * std::sin(a), 2.35 + 0.0068 * std::cos(a)});
  }
  expect_rejected(z, "1001 points (at most 1000)");
  z.zone.vertices.resize(1000000);
  expect_rejected(z, "1000000 points");
  // Also when the kind does not read the zone at all.
  auto p = of_kind(CommandKind::kPause);
  p.zone.vertices.resize(1000000);
  expect_rejected(p, "1000000 points");
  // 1,000 is within the cap and accepted.
  z.zone.vertices.resize(1000);
  for (int i = 0; i < 1000; ++i) {
    const double a = 2 * M_PI * i / 1000;
    z.zone.vertices[i] = {48.85 + 0.0045 * std::sin(a), 2.35 + 0.0068 * std::cos(a)};
  }
  EXPECT_EQ(command_problem(z), std::nullopt);
}

TEST(CommandValidation, RejectsBadZoneVolumesAndWindows) {
  auto z = zone_add();
  z.zone.ceiling_m = z.zone.floor_m;
  expect_rejected(z, "is not above floor_m");
  z = zone_add();
  z.zone.floor_m = -5;
  expect_rejected(z, "floor_m = -5");
  z = zone_add();
  z.zone.ceiling_m = 20000;
  expect_rejected(z, "ceiling_m = 20000");
  z = zone_add();
  z.zone.buffer_m = -1;
  expect_rejected(z, "buffer_m = -1");
  z = zone_add();
  z.zone.has_window = true;
  z.zone.start_s = -1;
  z.zone.end_s = 10;
  expect_rejected(z, "start_s = -1");
  z = zone_add();
  z.zone.has_window = true;
  z.zone.start_s = 100;
  z.zone.end_s = 50;
  expect_rejected(z, "end_s = 50 is not after start_s = 100");
  z = zone_add();
  z.zone.shape = ZoneShape::kCircle;
  z.zone.vertices.clear();
  z.zone.center_lat_deg = 48.85;
  z.zone.center_lon_deg = 2.35;
  z.zone.radius_m = 0;
  expect_rejected(z, "radius_m must be > 0");
  z.zone.radius_m = 2e5;
  expect_rejected(z, "radius_m = 200000");
}

TEST(CommandValidation, RejectsBadIds) {
  auto z = zone_add();
  z.zone.zone_id = "";
  expect_rejected(z, "zone_id is empty");
  z.zone.zone_id = std::string(65, 'a');
  expect_rejected(z, "65 bytes long");
  z.zone.zone_id = std::string("a\nb");
  expect_rejected(z, "non-printable");
  auto rm = of_kind(CommandKind::kZoneRemove);
  expect_rejected(rm, "zone-remove: zone_id is empty");
  auto c = of_kind(CommandKind::kPause);
  c.client = std::string(1000, 'x');
  expect_rejected(c, "client is 1000 bytes");
  auto cancel = of_kind(CommandKind::kCancel);
  cancel.uav_id = kNoUav;
  expect_rejected(cancel, "reserved");
}

TEST(CommandValidation, RejectsStepAndRateOutOfRange) {
  auto s = of_kind(CommandKind::kStep);
  s.step_ticks = 0;
  expect_rejected(s, "step_ticks = 0 is outside [1, 1000000]");
  s.step_ticks = 1000001;
  expect_rejected(s, "step_ticks = 1000001");
  auto r = of_kind(CommandKind::kSetRate);
  r.rate = 0;
  expect_rejected(r, "must be > 0");
  r.rate = -2;
  expect_rejected(r, "rate = -2");
  r.rate = 1e6;
  expect_rejected(r, "rate = 1000000");
}

TEST(CommandValidation, LimitsAreHonoured) {
  CommandLimits tight;
  tight.max_vertices = 3;
  tight.max_echelon = 2;
  EXPECT_TRUE(command_problem(zone_add(), tight).has_value());  // 4 vertices > 3
  auto c = spawn();
  c.echelon = 3;
  EXPECT_TRUE(command_problem(c, tight).has_value());
  c.echelon = 2;
  EXPECT_EQ(command_problem(c, tight), std::nullopt);
}

// Thousands of commands, each a valid one with one corruption known to break a rule: every one
// must come back with a reason (and none may crash).
TEST(CommandValidation, ThousandsOfRandomMalformedCommandsAreAllRejected) {
  std::mt19937_64 rng(20261213);
  auto pick = [&](std::uint64_t n) { return rng() % n; };
  const double bad_numbers[] = {kNaN, kInf, -kInf, 1e300, -1e300, 91, -91, 181, -181};
  int rejected = 0;
  constexpr int kCount = 5000;
  for (int i = 0; i < kCount; ++i) {
    CommandMsg c;
    const double bad = bad_numbers[pick(std::size(bad_numbers))];
    switch (pick(12)) {
      case 0:
        c = spawn();
        c.origin_lat_deg = bad;
        break;
      case 1:
        c = spawn();
        c.dest_lon_deg = bad == 91 || bad == -91 ? 200 : bad;
        break;
      case 2:
        c = spawn();
        c.speed_mps = bad < 0 ? bad : (bad == 91 ? 1e9 : bad);
        break;
      case 3:
        c = spawn();
        c.echelon = static_cast<std::int16_t>(-2 - static_cast<int>(pick(30000)));
        break;
      case 4:
        c = zone_add();
        c.zone.vertices[pick(4)].lat_deg = bad == 181 ? 100 : bad;
        break;
      case 5:
        c = zone_add();
        c.zone.vertices.resize(1001 + pick(100000));
        break;
      case 6:
        c = zone_add();
        std::swap(c.zone.vertices[0], c.zone.vertices[1]);
        break;  // bow tie
      case 7:
        c = zone_add();
        c.zone.ceiling_m = c.zone.floor_m - static_cast<double>(pick(100));
        break;
      case 8:
        c.kind = static_cast<CommandKind>(kCommandKindCount + pick(1u << 31));
        break;
      case 9:
        c = of_kind(CommandKind::kStep);
        c.step_ticks = pick(2) ? 0 : 1000001 + pick(1u << 30);
        break;
      case 10: {
        const double bad_rates[] = {kNaN, kInf, -kInf, 0, -1, 1e300, 1000.5};
        c = of_kind(CommandKind::kSetRate);
        c.rate = bad_rates[pick(std::size(bad_rates))];
        break;
      }
      default:
        c = zone_add();
        c.zone.zone_id = std::string(65 + pick(1000), 'z');
        break;
    }
    if (command_problem(c).has_value())
      ++rejected;
    else
      ADD_FAILURE() << "malformed command " << i << " accepted";
  }
  EXPECT_EQ(rejected, kCount);
}

}  // namespace
}  // namespace skylane::sim
