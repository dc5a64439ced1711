#pragma once
// The `skylane` CLI's subcommand registry. Each subcommand lives in its own cmd_<name>.cpp and
// registers itself with a static SKYLANE_COMMAND; main.cpp knows none of them by name.
//
// Exit codes shared by every subcommand: 0 success, 1 a run/check that completed with a failing
// result, 2 bad input (file, field, argument), 130/143 interrupted by SIGINT/SIGTERM.
#include <functional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace skylane::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitBadInput = 2;

// setup adds the subcommand to `app` and returns the function that runs it once parsed.
struct Command {
  std::string name;
  int order;  // position in --help
  std::function<std::function<int()>(CLI::App& app)> setup;
};

std::vector<Command>& registry();

struct Registrar {
  explicit Registrar(Command c) { registry().push_back(std::move(c)); }
};

}  // namespace skylane::cli

#define SKYLANE_CONCAT_INNER(a, b) a##b
#define SKYLANE_CONCAT(a, b) SKYLANE_CONCAT_INNER(a, b)
#define SKYLANE_COMMAND(name, order, setup_fn)                                             \
  static const ::skylane::cli::Registrar SKYLANE_CONCAT(skylane_cmd_, __LINE__) {        \
    ::skylane::cli::Command { name, order, setup_fn }                                     \
  }
