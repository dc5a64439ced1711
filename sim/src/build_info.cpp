#include "skylane/sim/build_info.hpp"

namespace skylane::sim {
std::string build_info() {
  std::string compiler;
#if defined(__clang__)
  compiler = "clang " __clang_version__;
#elif defined(__GNUC__)
  compiler = "gcc " __VERSION__;
#else
  compiler = "unknown compiler";
#endif
  return std::string("skylane ") + SKYLANE_VERSION + " (" + compiler + ")";
}
}  // namespace skylane::sim
