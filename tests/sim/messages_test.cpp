// Message enum names: the CLI/JSON vocabulary, in the IDL enumerators' order.
#include "skylane/sim/messages.hpp"

#include <gtest/gtest.h>

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)
namespace {

TEST(Messages, PhaseNamesFollowTheIdlOrder) {
  const char* expected[] = {"waiting", "takeoff", "cruise",  "avoiding", "landing",
                            "landed",  "aborted", "crashed", "lost",     "external"};
  for (std::uint32_t i = 0; i < kPhaseCount; ++i) {
    EXPECT_STREQ(phase_name(static_cast<Phase>(i)), expected[i]);
  }
  EXPECT_STREQ(phase_name(static_cast<Phase>(kPhaseCount)), "unknown");
}

TEST(Messages, EventAndShapeNames) {
  EXPECT_STREQ(event_kind_name(EventKind::kLossOfSeparation), "loss_of_separation");
  EXPECT_STREQ(event_kind_name(EventKind::kLost), "lost");
  EXPECT_STREQ(event_kind_name(static_cast<EventKind>(99)), "unknown");
  EXPECT_STREQ(zone_shape_name(ZoneShape::kCircle), "circle");
  EXPECT_STREQ(zone_shape_name(static_cast<ZoneShape>(2)), "unknown");
}

TEST(Messages, CommandNamesRoundTripAndMatchTheSendSubcommands) {
  const char* cli[] = {"spawn",  "cancel", "zone-add", "zone-remove", "pause",
                       "resume", "step",   "rate",     "shutdown"};
  for (std::uint32_t i = 0; i < kCommandKindCount; ++i) {
    CommandKind k{};
    ASSERT_TRUE(command_kind_from_name(cli[i], k)) << cli[i];
    EXPECT_EQ(static_cast<std::uint32_t>(k), i);
    EXPECT_STREQ(command_kind_name(k), cli[i]);
  }
  CommandKind k{};
  EXPECT_FALSE(command_kind_from_name("launch", k));
  EXPECT_STREQ(command_kind_name(static_cast<CommandKind>(kCommandKindCount)), "unknown");
}

}  // namespace
}  // namespace skylane::sim
