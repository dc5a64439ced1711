#include "skylane/sim/signals.hpp"

#include <gtest/gtest.h>

#include <csignal>

namespace skylane::sim {
namespace {

TEST(Signals, SigintAndSigtermRaiseTheFlagAndGiveTheExitCode) {
  install_stop_handler();
  EXPECT_FALSE(stop_requested());
  EXPECT_EQ(interrupted_exit_code(), 0);
  std::raise(SIGINT);
  EXPECT_TRUE(stop_requested());
  EXPECT_TRUE(stop_flag().load());
  EXPECT_EQ(stop_signal(), SIGINT);
  EXPECT_EQ(interrupted_exit_code(), 130);
  install_stop_handler();  // clears
  EXPECT_FALSE(stop_requested());
  std::raise(SIGTERM);
  EXPECT_EQ(interrupted_exit_code(), 143);
  clear_stop();
  restore_default_signals();
  EXPECT_FALSE(stop_requested());
}

}  // namespace
}  // namespace skylane::sim
