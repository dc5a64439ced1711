#include "skylane/traffic/event_tracker.hpp"

#include <algorithm>
#include <tuple>

namespace skylane::traffic {

void EventTracker::expire(Map& m, double t_s) {
  for (auto it = m.begin(); it != m.end();) {
    if (it->second.cleared && t_s - it->second.ev.end_s > sep_.hysteresis_s) {
      closed_.push_back(it->second.ev);
      it = m.erase(it);
    } else {
      ++it;
    }
  }
}

void EventTracker::observe(Map& m, PairEventKind kind, double t_s, const Conflict& c,
                           std::uint8_t pa, std::uint8_t pb) {
  // Pairs are keyed by id; the smaller id is "a" whatever the slot order.
  const bool swap = c.id_b < c.id_a;
  const std::uint32_t ia = swap ? c.id_b : c.id_a, ib = swap ? c.id_a : c.id_b;
  const std::uint64_t key = (static_cast<std::uint64_t>(ia) << 32) | ib;
  auto [it, fresh] = m.try_emplace(key);
  Live& live = it->second;
  PairEvent& ev = live.ev;
  if (fresh) {
    ev.kind = kind;
    ev.id_a = ia;
    ev.id_b = ib;
    ev.start_s = t_s;
    ev.phase_a = swap ? pb : pa;
    ev.phase_b = swap ? pa : pb;
    (kind == PairEventKind::kConflict ? counters_.conflicts : counters_.los) += 1;
  }
  live.cleared = false;  // a re-onset inside the hysteresis window continues the event
  live.seen = serial_;
  ev.end_s = t_s;
  ev.samples += 1;
  ev.min_h_m = std::min(ev.min_h_m, c.geo.dist_h_m);
  ev.min_v_m = std::min(ev.min_v_m, c.geo.dist_v_m);
  ev.min_dcpa_m = std::min(ev.min_dcpa_m, c.geo.dcpa_m);
  if (kind == PairEventKind::kLoS && !ev.severe && ev.min_h_m < 0.5 * sep_.rpz_m) {
    ev.severe = true;
    counters_.severe_los += 1;
  }
}

void EventTracker::clear_unseen(Map& m, double t_s) {
  for (auto& [key, live] : m) {
    if (live.seen != serial_ && !live.cleared) {
      live.cleared = true;
      live.ev.end_s = t_s;
    }
  }
}

void EventTracker::update(double t_s, std::span<const Conflict> conflicts,
                          std::span<const std::uint8_t> phase_by_slot) {
  ++serial_;
  expire(conflict_, t_s);
  expire(los_, t_s);
  for (const Conflict& c : conflicts) {
    const std::uint8_t pa = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_a];
    const std::uint8_t pb = phase_by_slot.empty() ? 0 : phase_by_slot[c.slot_b];
    observe(conflict_, PairEventKind::kConflict, t_s, c, pa, pb);
    if (c.geo.los) observe(los_, PairEventKind::kLoS, t_s, c, pa, pb);
  }
  clear_unseen(conflict_, t_s);
  clear_unseen(los_, t_s);
}

void EventTracker::record_collision(double t_s, std::uint32_t id_a, std::uint32_t id_b) {
  counters_.collisions += 1;
  collisions_.push_back({t_s, id_a, id_b});
}

void EventTracker::finish(double t_s) {
  for (Map* m : {&conflict_, &los_}) {
    for (auto& [key, live] : *m) {
      if (!live.cleared) {
        live.ev.end_s = t_s;
        live.ev.open_at_end = true;
      }
      closed_.push_back(live.ev);
    }
    m->clear();
  }
}

std::vector<PairEvent> EventTracker::events() const {
  std::vector<PairEvent> all(closed_.begin(), closed_.end());
  for (const Map* m : {&conflict_, &los_})
    for (const auto& [key, live] : *m) all.push_back(live.ev);
  std::sort(all.begin(), all.end(), [](const PairEvent& x, const PairEvent& y) {
    return std::tie(x.start_s, x.kind, x.id_a, x.id_b) <
           std::tie(y.start_s, y.kind, y.id_a, y.id_b);
  });
  return all;
}

}  // namespace skylane::traffic
