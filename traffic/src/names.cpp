#include "skylane/traffic/names.hpp"

#include <array>
#include <utility>

namespace skylane::traffic {
namespace {

template <class E, std::size_t N>
std::string_view name_of(const std::array<std::pair<E, std::string_view>, N>& table, E v) {
  for (const auto& [e, s] : table) {
    if (e == v) return s;
  }
  return "?";
}

template <class E, std::size_t N>
std::optional<E> value_of(const std::array<std::pair<E, std::string_view>, N>& table,
                          std::string_view s) {
  for (const auto& [e, name] : table) {
    if (name == s) return e;
  }
  return std::nullopt;
}

constexpr std::array<std::pair<EchelonPolicy, std::string_view>, 4> kPolicies{{
    {EchelonPolicy::kSingle, "single"},
    {EchelonPolicy::kHeading, "heading"},
    {EchelonPolicy::kLength, "length"},
    {EchelonPolicy::kConflictAware, "conflict-aware"},
}};
constexpr std::array<std::pair<AvoidanceMode, std::string_view>, 2> kAvoidance{{
    {AvoidanceMode::kNone, "none"},
    {AvoidanceMode::kCircular, "circular"},
}};
constexpr std::array<std::pair<DepartureProcess, std::string_view>, 2> kDepartures{{
    {DepartureProcess::kUniform, "uniform"},
    {DepartureProcess::kPoisson, "poisson"},
}};

}  // namespace

std::string_view to_string(EchelonPolicy p) { return name_of(kPolicies, p); }
std::optional<EchelonPolicy> echelon_policy_from_string(std::string_view s) {
  return value_of(kPolicies, s);
}
std::string_view to_string(AvoidanceMode m) { return name_of(kAvoidance, m); }
std::optional<AvoidanceMode> avoidance_mode_from_string(std::string_view s) {
  return value_of(kAvoidance, s);
}
std::string_view to_string(DepartureProcess d) { return name_of(kDepartures, d); }
std::optional<DepartureProcess> departure_process_from_string(std::string_view s) {
  return value_of(kDepartures, s);
}

}  // namespace skylane::traffic
