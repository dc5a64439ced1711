#pragma once
// The status figures shared by the IDL's skylane_Status and the core's msg::StatusMsg: one field
// list for the copies between them (both name the fields the same). tick and sim_time_s are not
// in it: each caller sets those from its own clock.

namespace skylane::sim {

template <class To, class From>
void copy_status_figures(To& to, const From& from) {
  to.wall_time_s = from.wall_time_s;
  to.real_time_factor = from.real_time_factor;
  to.target_rate = from.target_rate;
  to.paused = from.paused;
  to.uavs_total = from.uavs_total;
  to.waiting = from.waiting;
  to.airborne = from.airborne;
  to.landed = from.landed;
  to.aborted = from.aborted;
  to.crashed = from.crashed;
  to.external_uavs = from.external_uavs;
  to.lost = from.lost;
  to.conflicts = from.conflicts;
  to.losses_of_separation = from.losses_of_separation;
  to.collisions = from.collisions;
  to.intrusions = from.intrusions;
  to.replans = from.replans;
  to.zones = from.zones;
  to.commands_accepted = from.commands_accepted;
  to.commands_rejected = from.commands_rejected;
}

}  // namespace skylane::sim
