#pragma once
// JSON form of every message (messages.hpp), one object per sample with every field under its
// struct field name; enums as their names ("cruise", "loss_of_separation", "zone-add"). Used by
// `skylane echo`, `skylane send` and reports. Non-finite numbers become null (JSON has no NaN).
#include <nlohmann/json.hpp>

#include "skylane/sim/messages.hpp"

namespace skylane::sim {

nlohmann::json to_json(const msg::StateMsg& m);
nlohmann::json to_json(const msg::RouteMsg& m);
nlohmann::json to_json(const msg::EventMsg& m);
nlohmann::json to_json(const msg::ZoneMsg& m);
nlohmann::json to_json(const msg::StatusMsg& m);
nlohmann::json to_json(const msg::CommandMsg& m);
nlohmann::json to_json(const msg::ReplyMsg& m);
nlohmann::json to_json(const msg::TelemetryMsg& m);

}  // namespace skylane::sim
