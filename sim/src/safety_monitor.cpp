// The safety monitor (safety_monitor.hpp).
#include "skylane/sim/safety_monitor.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "skylane/planner/airspace.hpp"
#include "skylane/planner/polygon.hpp"

namespace skylane::sim {

SafetyMonitor::SafetyMonitor(const planner::Airspace& air, std::size_t flights)
    : air_(air), state_(flights) {
  index_zones();
}

void SafetyMonitor::index_zones() {
  const auto& spec = air_.spec();
  const auto& a = spec.area;
  revision_ = air_.revision();
  buffer_m_ = spec.zone_buffer_m;
  bucket_m_ = 50.0;
  x0_ = a.min_e_m;
  y0_ = a.min_n_m;
  nx_ = std::max(1, static_cast<int>(std::ceil((a.max_e_m - a.min_e_m) / bucket_m_)));
  ny_ = std::max(1, static_cast<int>(std::ceil((a.max_n_m - a.min_n_m) / bucket_m_)));
  begin_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
  zones_.clear();
  std::vector<std::vector<int>> lists(static_cast<std::size_t>(nx_) * ny_);
  for (int zi = 0; zi < static_cast<int>(spec.zones.size()); ++zi) {
    const auto& z = spec.zones[zi];
    Eigen::Vector2d lo, hi;
    if (z.shape == planner::NoFlyZone::Shape::kCircle) {
      lo = z.center_m.array() - z.radius_m;
      hi = z.center_m.array() + z.radius_m;
    } else {
      lo = hi = z.polygon.outer.front();
      for (const auto& p : z.polygon.outer) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
    }
    lo.array() -= buffer_m_ + 1e-6;
    hi.array() += buffer_m_ + 1e-6;
    const int ix0 =
        std::clamp(static_cast<int>(std::floor((lo.x() - x0_) / bucket_m_)), 0, nx_ - 1);
    const int ix1 =
        std::clamp(static_cast<int>(std::floor((hi.x() - x0_) / bucket_m_)), 0, nx_ - 1);
    const int iy0 =
        std::clamp(static_cast<int>(std::floor((lo.y() - y0_) / bucket_m_)), 0, ny_ - 1);
    const int iy1 =
        std::clamp(static_cast<int>(std::floor((hi.y() - y0_) / bucket_m_)), 0, ny_ - 1);
    for (int iy = iy0; iy <= iy1; ++iy)
      for (int ix = ix0; ix <= ix1; ++ix)
        lists[static_cast<std::size_t>(iy) * nx_ + ix].push_back(zi);
  }
  for (std::size_t b = 0; b < lists.size(); ++b) {
    begin_[b + 1] = begin_[b] + static_cast<std::uint32_t>(lists[b].size());
    zones_.insert(zones_.end(), lists[b].begin(), lists[b].end());
  }
}

void SafetyMonitor::zones_changed(const World& world, double t_s) {
  index_zones();
  // Episodes in a zone that is no longer there end now (ids are unique among the zones in force).
  const auto& zones = air_.spec().zones;
  for (auto it = open_.begin(); it != open_.end();) {
    Episode& e = state_[it->uav].ep[it->kind];
    const bool present = std::any_of(
        zones.begin(), zones.end(), [&](const planner::NoFlyZone& z) { return z.id == e.zone_id; });
    if (!present) {
      close(e, it->uav, it->kind, t_s);
      it = open_.erase(it);
    } else {
      ++it;
    }
  }
  // Who is inside a zone now: a UAV already inside one that was just added is an intrusion from
  // t_s.
  ++serial_;
  scan(world.id, world.pos_m, world.phase, t_s);
}

void SafetyMonitor::on_tick(const TickView& v, Simulation&) {
  if (air_.revision() != revision_) index_zones();
  ++serial_;
  scan(v.ids, v.pos_m, v.phase, v.t_s);
  // Close the episodes not seen this tick.
  for (auto it = open_.begin(); it != open_.end();) {
    Episode& e = state_[it->uav].ep[it->kind];
    if (e.seen != serial_) {
      close(e, it->uav, it->kind, v.t_s);
      it = open_.erase(it);
    } else {
      ++it;
    }
  }
}

void SafetyMonitor::scan(std::span<const UavId> ids, std::span<const Eigen::Vector3d> pos_m,
                         std::span<const Phase> phase, double t_s) {
  const auto& spec = air_.spec();
  for (std::size_t s = 0; s < ids.size(); ++s) {
    const Eigen::Vector3d& p = pos_m[s];
    const int ix = static_cast<int>(std::floor((p.x() - x0_) / bucket_m_));
    const int iy = static_cast<int>(std::floor((p.y() - y0_) / bucket_m_));
    if (ix < 0 || iy < 0 || ix >= nx_ || iy >= ny_) continue;  // outside: the engine aborts it
    const std::size_t b = static_cast<std::size_t>(iy) * nx_ + ix;
    for (std::uint32_t k = begin_[b]; k < begin_[b + 1]; ++k) {
      const int zi = zones_[k];
      const auto& z = spec.zones[zi];
      if (p.z() < z.floor_m || p.z() > z.ceiling_m || !air_.zone_active(zi, t_s)) continue;
      const Eigen::Vector2d en = p.head<2>();
      const double d = z.shape == planner::NoFlyZone::Shape::kCircle
                           ? std::max(0.0, (en - z.center_m).norm() - z.radius_m)
                           : planner::distance_to_polygon(z.polygon, en);
      if (d > buffer_m_) continue;
      observe(ids[s], zi, d <= 0.0 ? IntrusionKind::kZone : IntrusionKind::kBuffer, d, p, phase[s],
              t_s);
    }
  }
}

void SafetyMonitor::finish(double t_s) {
  for (const auto& o : open_) close(state_[o.uav].ep[o.kind], o.uav, o.kind, t_s);
  open_.clear();
  std::stable_sort(events_.begin(), events_.end(), [](const ReportEvent& a, const ReportEvent& b) {
    return a.start_s != b.start_s ? a.start_s < b.start_s : a.a < b.a;
  });
}

void SafetyMonitor::observe(UavId id, int zone, IntrusionKind kind, double d,
                            const Eigen::Vector3d& p, Phase ph, double t_s) {
  if (id >= state_.size()) state_.resize(id + 1);
  const int k = static_cast<int>(kind);
  Episode& e = state_[id].ep[k];
  if (!e.open) {
    const std::string& zone_id = air_.spec().zones[zone].id;
    e = Episode{true, serial_, episodes_++, zone, zone_id, t_s, d, p, ph};
    ++count_[k];
    open_.push_back({id, k});
    log_change(e, id, k, true, -1);
    spdlog::warn("{} intrusion: UAV {} in zone {} at t {:.1f} s, ENU ({:.1f}, {:.1f}, {:.1f})",
                 kind == IntrusionKind::kZone ? "zone" : "buffer", id, zone_id, t_s, p.x(), p.y(),
                 p.z());
  }
  e.seen = serial_;
  e.min_d_m = std::min(e.min_d_m, d);
}

void SafetyMonitor::close(Episode& e, UavId id, int kind, double t_s) {
  ReportEvent r;
  r.type = kind == 0 ? "zone-intrusion" : "buffer-intrusion";
  r.start_s = e.start_s;
  r.end_s = t_s;
  r.a = id;
  r.b = static_cast<std::uint32_t>(e.zone);
  r.min_h_m = e.min_d_m;
  r.phase_a = to_string(e.phase);
  r.where_m = e.where_m;
  events_.push_back(std::move(r));
  log_change(e, id, kind, false, t_s);
  e.open = false;
}

void SafetyMonitor::log_change(const Episode& e, UavId id, int kind, bool onset, double end_s) {
  IntrusionChange c;
  c.onset = onset;
  c.episode = e.serial;
  c.kind = static_cast<IntrusionKind>(kind);
  c.uav = id;
  c.zone = e.zone;
  c.zone_id = e.zone_id;
  c.start_s = e.start_s;
  c.end_s = end_s;
  c.min_distance_m = e.min_d_m;
  c.where_m = e.where_m;
  c.phase = e.phase;
  changes_.push_back(std::move(c));
}

}  // namespace skylane::sim
