#pragma once
// SIGINT / SIGTERM -> an atomic flag that the step loop checks at tick boundaries, so `run` can
// stop cleanly, write its report marked interrupted and exit 130 (SIGINT) or 143 (SIGTERM).
// The handler only stores into lock-free atomics (async-signal-safe).
#include <atomic>

namespace skylane::sim {

// Installs the handlers for SIGINT and SIGTERM (sigaction, SA_RESTART) and clears the flag.
void install_stop_handler();
// Restores the default dispositions (a second Ctrl-C then kills at once).
void restore_default_signals();
// The flag to pass to Simulation::run.
const std::atomic<bool>& stop_flag();
bool stop_requested();
// The signal that raised the flag (0 if none).
int stop_signal();
// 128 + signal for an interrupted run (130 SIGINT, 143 SIGTERM), 0 when not interrupted.
int interrupted_exit_code();
// Sets the flag as the handler would (tests, and callers that stop a run for other reasons).
void request_stop(int signal_number);
void clear_stop();

}  // namespace skylane::sim
