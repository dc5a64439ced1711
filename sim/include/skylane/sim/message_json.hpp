#pragma once
// JSON form of every message (messages.hpp), one object per sample with every field under its
// struct field name; enums as their names ("cruise", "loss_of_separation", "zone-add"). Used by
// `skylane echo`, `skylane send` and reports. Non-finite numbers become null (JSON has no NaN).
#include <nlohmann/json.hpp>

#include "skylane/sim/messages.hpp"

namespace skylane::sim {

nlohmann::json to_json(const StateMsg& m);
nlohmann::json to_json(const RouteMsg& m);
nlohmann::json to_json(const EventMsg& m);
nlohmann::json to_json(const ZoneMsg& m);
nlohmann::json to_json(const StatusMsg& m);
nlohmann::json to_json(const CommandMsg& m);
nlohmann::json to_json(const ReplyMsg& m);
nlohmann::json to_json(const TelemetryMsg& m);

}  // namespace skylane::sim
