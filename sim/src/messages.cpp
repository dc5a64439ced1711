// Names of the message enums, shared by the CLI, JSON output and reports.
#include "skylane/sim/messages.hpp"

#include <array>

namespace skylane::sim::msg {
namespace {
constexpr std::array<const char*, kPhaseCount> kPhaseNames = {
    "waiting", "takeoff", "cruise",  "avoiding", "landing",
    "landed",  "aborted", "crashed", "lost",     "external"};
constexpr std::array<const char*, kEventKindCount> kEventNames = {"conflict", "loss_of_separation",
                                                                  "collision", "intrusion", "lost"};
constexpr std::array<const char*, kZoneShapeCount> kShapeNames = {"polygon", "circle"};
constexpr std::array<const char*, kCommandKindCount> kCommandNames = {
    "spawn", "cancel", "zone-add", "zone-remove", "pause", "resume", "step", "rate", "shutdown"};

// Out-of-range values can arrive from other vendors' writers; they get a name, never UB.
template <std::size_t N>
const char* name_of(const std::array<const char*, N>& names, std::uint32_t v) {
  return v < N ? names[v] : "unknown";
}
}  // namespace

const char* phase_name(Phase p) { return name_of(kPhaseNames, static_cast<std::uint32_t>(p)); }
const char* event_kind_name(EventKind k) {
  return name_of(kEventNames, static_cast<std::uint32_t>(k));
}
const char* zone_shape_name(ZoneShape s) {
  return name_of(kShapeNames, static_cast<std::uint32_t>(s));
}
const char* command_kind_name(CommandKind k) {
  return name_of(kCommandNames, static_cast<std::uint32_t>(k));
}

bool command_kind_from_name(const std::string& name, CommandKind& out) {
  for (std::uint32_t i = 0; i < kCommandKindCount; ++i) {
    if (name == kCommandNames[i]) {
      out = static_cast<CommandKind>(i);
      return true;
    }
  }
  return false;
}

}  // namespace skylane::sim::msg
