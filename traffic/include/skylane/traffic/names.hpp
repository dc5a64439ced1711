#pragma once
// The names of enum settings as they appear in scenarios, the CLI and reports.
#include <optional>
#include <string_view>

#include "skylane/traffic/traffic_spec.hpp"

namespace skylane::traffic {

std::string_view to_string(EchelonPolicy p);
std::optional<EchelonPolicy> echelon_policy_from_string(std::string_view s);
std::string_view to_string(AvoidanceMode m);
std::optional<AvoidanceMode> avoidance_mode_from_string(std::string_view s);
std::string_view to_string(DepartureProcess d);
std::optional<DepartureProcess> departure_process_from_string(std::string_view s);

}  // namespace skylane::traffic
