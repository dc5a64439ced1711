#include "skylane/sim/signals.hpp"

#include <csignal>

namespace skylane::sim {

namespace {
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free,
              "the signal handler needs lock-free atomics");

extern "C" void on_stop_signal(int sig) {
  g_signal.store(sig, std::memory_order_relaxed);
  g_stop.store(true, std::memory_order_relaxed);
}
}  // namespace

void install_stop_handler() {
  clear_stop();
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

void restore_default_signals() {
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

const std::atomic<bool>& stop_flag() { return g_stop; }
bool stop_requested() { return g_stop.load(std::memory_order_relaxed); }
int stop_signal() { return g_signal.load(std::memory_order_relaxed); }

int interrupted_exit_code() {
  const int s = stop_signal();
  return s > 0 ? 128 + s : 0;
}

void request_stop(int sig) { on_stop_signal(sig); }

void clear_stop() {
  g_signal.store(0, std::memory_order_relaxed);
  g_stop.store(false, std::memory_order_relaxed);
}

}  // namespace skylane::sim
