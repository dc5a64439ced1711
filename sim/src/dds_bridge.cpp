// The Cyclone DDS adapter (see dds_bridge.hpp). The only file that includes dds/dds.h and the
// idlc-generated skylane.h. QoS is decided in one place: qos_for().
#include "skylane/sim/dds_bridge.hpp"

#include <arpa/inet.h>
#include <dds/dds.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <map>
#include <mutex>
#include <thread>

#include "skylane.h"
#include "status_fields.hpp"

namespace skylane::sim {

using namespace msg;  // the message types (messages.hpp)

namespace {

constexpr std::array<const char*, kTopicCount> kTopicNames = {
    "skylane/uav_state", "skylane/route",   "skylane/event",         "skylane/zone",
    "skylane/status",    "skylane/command", "skylane/command_reply", "skylane/telemetry"};

const dds_topic_descriptor_t* descriptor(Topic t) {
  switch (t) {
    case Topic::kUavState:
      return &skylane_UavState_desc;
    case Topic::kRoute:
      return &skylane_Route_desc;
    case Topic::kEvent:
      return &skylane_Event_desc;
    case Topic::kZone:
      return &skylane_Zone_desc;
    case Topic::kStatus:
      return &skylane_Status_desc;
    case Topic::kCommand:
      return &skylane_Command_desc;
    case Topic::kCommandReply:
      return &skylane_CommandReply_desc;
    case Topic::kTelemetry:
      return &skylane_Telemetry_desc;
  }
  return nullptr;
}

constexpr std::size_t idx(Topic t) { return static_cast<std::size_t>(t); }

// Explicitly created domains are shared by every bridge of the process on that domain id; the
// last bridge to close deletes it.
struct DomainRegistry {
  std::mutex mutex;
  std::map<int, std::pair<dds_entity_t, int>> domains;  // id -> (handle, users)
};
DomainRegistry& domain_registry() {
  static DomainRegistry r;
  return r;
}

bool is_ip_address(const std::string& s) {
  unsigned char buf[16];
  return inet_pton(AF_INET, s.c_str(), buf) == 1 || inet_pton(AF_INET6, s.c_str(), buf) == 1;
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

// All QoS decisions, per topic; writers and readers of a topic get the same policy so they
// always match (another vendor's reader must request no more than this to match).
dds_qos_t* qos_for(Topic t, const DdsHistory& h) {
  dds_qos_t* q = dds_create_qos();
  // Writers block at most this long when a reliable reader's window is full; a reader that
  // stopped acknowledging (killed) cannot stall the server for longer per write.
  const dds_duration_t max_blocking = DDS_MSECS(100);
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, max_blocking);
  auto transient_local = [q](int depth) {
    dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
    // Late joiners get as much as the writer keeps (Cyclone's default would be 1 per instance).
    dds_qset_durability_service(q, 0, DDS_HISTORY_KEEP_LAST, depth, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  };
  switch (t) {
    case Topic::kUavState:
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case Topic::kRoute:
    case Topic::kZone:
    case Topic::kStatus:
      transient_local(1);
      break;
    case Topic::kEvent:
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, h.event_depth);
      break;
    case Topic::kCommand:
    case Topic::kCommandReply:
      // Every command gets exactly one reply: no command may be overwritten in the server's
      // reader while it waits for the tick boundary, nor a reply in a sender's reader while it
      // sends more (keep-all; a flood slows its writer down instead of losing samples).
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
      break;
    case Topic::kTelemetry:
      dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, h.telemetry_depth);
      break;
  }
  return q;
}

// ---- core <-> generated type conversions. Outgoing samples borrow the core's strings (the
// write serialises before returning); incoming ones are copied out of the loan.

char* borrow(const std::string& s) { return const_cast<char*>(s.c_str()); }
std::string str(const char* s) { return s ? std::string(s) : std::string(); }

skylane_UavState to_dds(const StateMsg& m) {
  skylane_UavState s{};
  s.uav_id = m.uav_id;
  s.tick = m.tick;
  s.sim_time_s = m.sim_time_s;
  s.lat_deg = m.lat_deg;
  s.lon_deg = m.lon_deg;
  s.alt_m = m.alt_m;
  s.heading_deg = m.heading_deg;
  s.ground_speed_mps = m.ground_speed_mps;
  s.vertical_speed_mps = m.vertical_speed_mps;
  s.roll_rate_dps = m.roll_rate_dps;
  s.echelon = m.echelon;
  s.phase = static_cast<skylane_Phase>(m.phase);
  s.waypoint_index = m.waypoint_index;
  s.waypoint_count = m.waypoint_count;
  return s;
}

StateMsg from_dds(const skylane_UavState& s) {
  StateMsg m;
  m.uav_id = s.uav_id;
  m.tick = s.tick;
  m.sim_time_s = s.sim_time_s;
  m.lat_deg = s.lat_deg;
  m.lon_deg = s.lon_deg;
  m.alt_m = s.alt_m;
  m.heading_deg = s.heading_deg;
  m.ground_speed_mps = s.ground_speed_mps;
  m.vertical_speed_mps = s.vertical_speed_mps;
  m.roll_rate_dps = s.roll_rate_dps;
  m.echelon = s.echelon;
  m.phase = static_cast<Phase>(s.phase);
  m.waypoint_index = s.waypoint_index;
  m.waypoint_count = s.waypoint_count;
  return m;
}

RouteMsg from_dds(const skylane_Route& s) {
  RouteMsg m;
  m.uav_id = s.uav_id;
  m.revision = s.revision;
  m.tick = s.tick;
  m.sim_time_s = s.sim_time_s;
  m.planner = str(s.planner);
  m.length_m = s.length_m;
  m.echelon = s.echelon;
  m.waypoints.reserve(s.waypoints._length);
  for (std::uint32_t i = 0; i < s.waypoints._length; ++i) {
    const auto& w = s.waypoints._buffer[i];
    m.waypoints.push_back({w.lat_deg, w.lon_deg, w.alt_m});
  }
  return m;
}

skylane_Event to_dds(const EventMsg& m) {
  skylane_Event s{};
  s.event_id = m.event_id;
  s.kind = static_cast<skylane_EventKind>(m.kind);
  s.uav_a = m.uav_a;
  s.uav_b = m.uav_b;
  s.other_id = borrow(m.other_id);
  s.tick = m.tick;
  s.start_time_s = m.start_time_s;
  s.end_time_s = m.end_time_s;
  s.ongoing = m.ongoing;
  s.min_distance_m = m.min_distance_m;
  s.min_horizontal_m = m.min_horizontal_m;
  s.min_vertical_m = m.min_vertical_m;
  s.lat_deg = m.lat_deg;
  s.lon_deg = m.lon_deg;
  s.alt_m = m.alt_m;
  return s;
}

EventMsg from_dds(const skylane_Event& s) {
  EventMsg m;
  m.event_id = s.event_id;
  m.kind = static_cast<EventKind>(s.kind);
  m.uav_a = s.uav_a;
  m.uav_b = s.uav_b;
  m.other_id = str(s.other_id);
  m.tick = s.tick;
  m.start_time_s = s.start_time_s;
  m.end_time_s = s.end_time_s;
  m.ongoing = s.ongoing;
  m.min_distance_m = s.min_distance_m;
  m.min_horizontal_m = s.min_horizontal_m;
  m.min_vertical_m = s.min_vertical_m;
  m.lat_deg = s.lat_deg;
  m.lon_deg = s.lon_deg;
  m.alt_m = s.alt_m;
  return m;
}

// `vertices` is scratch storage owned by the caller that must outlive the write.
skylane_Zone to_dds(const ZoneMsg& m, std::vector<skylane_LatLon>& vertices) {
  skylane_Zone s{};
  s.zone_id = borrow(m.zone_id);
  s.shape = static_cast<skylane_ZoneShape>(m.shape);
  vertices.clear();
  for (const auto& v : m.vertices) vertices.push_back({v.lat_deg, v.lon_deg});
  s.vertices._length = s.vertices._maximum = static_cast<std::uint32_t>(vertices.size());
  s.vertices._buffer = vertices.data();
  s.vertices._release = false;
  s.center_lat_deg = m.center_lat_deg;
  s.center_lon_deg = m.center_lon_deg;
  s.radius_m = m.radius_m;
  s.floor_m = m.floor_m;
  s.ceiling_m = m.ceiling_m;
  s.buffer_m = m.buffer_m;
  s.has_window = m.has_window;
  s.start_s = m.start_s;
  s.end_s = m.end_s;
  return s;
}

ZoneMsg from_dds(const skylane_Zone& s) {
  ZoneMsg m;
  m.zone_id = str(s.zone_id);
  m.shape = static_cast<ZoneShape>(s.shape);
  m.vertices.reserve(s.vertices._length);
  for (std::uint32_t i = 0; i < s.vertices._length; ++i) {
    m.vertices.push_back({s.vertices._buffer[i].lat_deg, s.vertices._buffer[i].lon_deg});
  }
  m.center_lat_deg = s.center_lat_deg;
  m.center_lon_deg = s.center_lon_deg;
  m.radius_m = s.radius_m;
  m.floor_m = s.floor_m;
  m.ceiling_m = s.ceiling_m;
  m.buffer_m = s.buffer_m;
  m.has_window = s.has_window;
  m.start_s = s.start_s;
  m.end_s = s.end_s;
  return m;
}

skylane_Status to_dds(const StatusMsg& m) {
  skylane_Status s{};
  s.tick = m.tick;
  s.sim_time_s = m.sim_time_s;
  copy_status_figures(s, m);
  return s;
}

StatusMsg from_dds(const skylane_Status& s) {
  StatusMsg m;
  m.tick = s.tick;
  m.sim_time_s = s.sim_time_s;
  copy_status_figures(m, s);
  return m;
}

skylane_Command to_dds(const CommandMsg& m, std::vector<skylane_LatLon>& vertices) {
  skylane_Command s{};
  s.request_id = m.request_id;
  s.client = borrow(m.client);
  s.kind = static_cast<skylane_CommandKind>(m.kind);
  s.uav_id = m.uav_id;
  s.origin_lat_deg = m.origin_lat_deg;
  s.origin_lon_deg = m.origin_lon_deg;
  s.dest_lat_deg = m.dest_lat_deg;
  s.dest_lon_deg = m.dest_lon_deg;
  s.departure_s = m.departure_s;
  s.echelon = m.echelon;
  s.speed_mps = m.speed_mps;
  s.external = m.external;
  s.zone = to_dds(m.zone, vertices);
  s.zone_id = borrow(m.zone_id);
  s.step_ticks = m.step_ticks;
  s.rate = m.rate;
  return s;
}

CommandMsg from_dds(const skylane_Command& s) {
  CommandMsg m;
  m.request_id = s.request_id;
  m.client = str(s.client);
  m.kind = static_cast<CommandKind>(s.kind);
  m.uav_id = s.uav_id;
  m.origin_lat_deg = s.origin_lat_deg;
  m.origin_lon_deg = s.origin_lon_deg;
  m.dest_lat_deg = s.dest_lat_deg;
  m.dest_lon_deg = s.dest_lon_deg;
  m.departure_s = s.departure_s;
  m.echelon = s.echelon;
  m.speed_mps = s.speed_mps;
  m.external = s.external;
  m.zone = from_dds(s.zone);
  m.zone_id = str(s.zone_id);
  m.step_ticks = s.step_ticks;
  m.rate = s.rate;
  return m;
}

skylane_CommandReply to_dds(const ReplyMsg& m) {
  skylane_CommandReply s{};
  s.request_id = m.request_id;
  s.client = borrow(m.client);
  s.accepted = m.accepted;
  s.reason = borrow(m.reason);
  s.uav_id = m.uav_id;
  s.tick = m.tick;
  return s;
}

ReplyMsg from_dds(const skylane_CommandReply& s) {
  ReplyMsg m;
  m.request_id = s.request_id;
  m.client = str(s.client);
  m.accepted = s.accepted;
  m.reason = str(s.reason);
  m.uav_id = s.uav_id;
  m.tick = s.tick;
  return m;
}

skylane_Telemetry to_dds(const TelemetryMsg& m) {
  skylane_Telemetry s{};
  s.uav_id = m.uav_id;
  s.time_s = m.time_s;
  s.lat_deg = m.lat_deg;
  s.lon_deg = m.lon_deg;
  s.alt_m = m.alt_m;
  s.azimuth_deg = m.azimuth_deg;
  s.ground_speed_mps = m.ground_speed_mps;
  s.vertical_speed_mps = m.vertical_speed_mps;
  s.roll_rate_dps = m.roll_rate_dps;
  return s;
}

TelemetryMsg from_dds(const skylane_Telemetry& s) {
  TelemetryMsg m;
  m.uav_id = s.uav_id;
  m.time_s = s.time_s;
  m.lat_deg = s.lat_deg;
  m.lon_deg = s.lon_deg;
  m.alt_m = s.alt_m;
  m.azimuth_deg = s.azimuth_deg;
  m.ground_speed_mps = s.ground_speed_mps;
  m.vertical_speed_mps = s.vertical_speed_mps;
  m.roll_rate_dps = s.roll_rate_dps;
  return m;
}

std::string rc_text(const char* call, Topic t, int rc) {
  return std::string(call) + "(" + kTopicNames[idx(t)] + "): " + dds_strretcode(rc);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

const char* topic_name(Topic t) { return kTopicNames[idx(t)]; }

std::optional<Topic> topic_from_name(const std::string& name) {
  for (std::uint32_t i = 0; i < kTopicCount; ++i) {
    const std::string full = kTopicNames[i];
    if (name == full || name == full.substr(full.find('/') + 1)) return static_cast<Topic>(i);
  }
  return std::nullopt;
}

DdsOptions DdsOptions::server(int domain) {
  DdsOptions o;
  o.domain = domain;
  o.writers = {Topic::kUavState, Topic::kRoute,  Topic::kEvent,
               Topic::kZone,     Topic::kStatus, Topic::kCommandReply};
  o.readers = {Topic::kCommand, Topic::kTelemetry};
  return o;
}

DdsOptions DdsOptions::client(int domain) {
  DdsOptions o;
  o.domain = domain;
  o.writers = {Topic::kCommand, Topic::kTelemetry};
  o.readers = {Topic::kCommandReply};
  return o;
}

std::string dds_config_xml(const DdsOptions& o) {
  const char* uri = std::getenv("CYCLONEDDS_URI");
  if (uri != nullptr && uri[0] != '\0') return "";
  std::string xml = "<CycloneDDS><Domain id=\"any\"><General><Interfaces>";
  if (o.interface.empty()) {
    // Loopback only: nothing leaves the machine. Unicast discovery needs participant indices
    // (one port pair per process), probed on 127.0.0.1 up to MaxAutoParticipantIndex.
    xml +=
        "<NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
        "<AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        "<MaxAutoParticipantIndex>" +
        std::to_string(o.max_participant_index) +
        "</MaxAutoParticipantIndex>"
        "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>";
  } else {
    const std::string attr = is_ip_address(o.interface) ? "address" : "name";
    xml += "<NetworkInterface " + attr + "=\"" + xml_escape(o.interface) +
           "\"/></Interfaces></General>";
  }
  // Write batching packs a tick's samples into few packets; every publish ends with a flush.
  // The writer's unacknowledged-data high-water mark is raised from Cyclone's 500 kB so one
  // tick of 10,000 states (~1 MB) goes out without waiting for acknowledgements mid-tick.
  xml +=
      "<Internal><WriteBatch>true</WriteBatch><Watermarks><WhcHigh>8MB</WhcHigh>"
      "<WhcHighInit>8MB</WhcHighInit></Watermarks></Internal></Domain></CycloneDDS>";
  return xml;
}

// skylane/uav_state is written on a thread of its own: publish_states() copies the batch (core
// messages, and for publish_local_states() the local positions) into the pending buffers and
// hands it over, so the caller (the tick thread) pays that copy only, while this thread converts
// local positions to geodetic ones (the owner's geodesy function), converts the batch into the
// IDL type, writes and flushes it. Two sets of buffers swap, so nothing is allocated per tick once
// they have grown. At most one batch waits: when the thread is a whole batch behind,
// publish_states() waits for it, so no sample is ever dropped.
struct StateWriter {
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<StateMsg> pending, writing;
  std::vector<double> pending_local, writing_local;  // (3 per state) or empty: already geodetic
  std::vector<skylane_UavState> samples;             // the thread's only
  DdsBridge::StateGeodesy geodesy;                   // called on the thread only
  bool has_pending = false, busy = false, stop = false;
  std::uint64_t errors = 0;  // write failures not yet reported to the bridge
  std::string last_error;
  std::thread thread;

  void run(dds_entity_t writer) {
    std::unique_lock<std::mutex> lock(mutex);
    for (;;) {
      cv.wait(lock, [&] { return has_pending || stop; });
      if (!has_pending) return;  // stopped with nothing left to write
      std::swap(pending, writing);
      std::swap(pending_local, writing_local);
      has_pending = false;
      busy = true;
      lock.unlock();
      cv.notify_all();
      if (!writing_local.empty()) geodesy(writing_local, writing);
      samples.resize(writing.size());
      for (std::size_t i = 0; i < writing.size(); ++i) samples[i] = to_dds(writing[i]);
      std::uint64_t failed = 0;
      dds_return_t bad = 0;
      for (const skylane_UavState& sample : samples) {
        const dds_return_t rc = dds_write(writer, &sample);
        if (rc < 0) {
          ++failed;
          bad = rc;
        }
      }
      dds_write_flush(writer);
      lock.lock();
      busy = false;
      if (failed > 0) {
        errors += failed;
        last_error = rc_text("dds_write", Topic::kUavState, bad);
      }
      cv.notify_all();
    }
  }
  // Writes what is pending, then ends the thread.
  void shutdown() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    cv.notify_all();
    if (thread.joinable()) thread.join();
  }
  void wait_idle() {
    std::unique_lock<std::mutex> lock(mutex);
    cv.wait(lock, [&] { return !has_pending && !busy; });
  }
};

struct DdsBridge::Impl {
  DdsOptions options;
  int domain_id = 0;
  bool own_domain = false;  // registered in domain_registry()
  dds_entity_t participant = 0;
  dds_entity_t publisher = 0;
  dds_entity_t subscriber = 0;
  std::array<dds_entity_t, kTopicCount> topics{};
  std::array<dds_entity_t, kTopicCount> writers{};
  std::array<dds_entity_t, kTopicCount> readers{};
  dds_entity_t waitset = 0;
  std::vector<skylane_Waypoint> waypoint_scratch;
  std::vector<skylane_LatLon> vertex_scratch;
  StateWriter state_writer;

  ~Impl() {
    state_writer.shutdown();  // the last batch goes out before the writer is deleted
    if (participant > 0) dds_delete(participant);  // deletes topics, writers, readers, waitset
    if (!own_domain) return;
    auto& reg = domain_registry();
    std::lock_guard<std::mutex> lock(reg.mutex);
    auto it = reg.domains.find(domain_id);
    if (it != reg.domains.end() && --it->second.second == 0) {
      dds_delete(it->second.first);
      reg.domains.erase(it);
    }
  }
};

DdsBridge::DdsBridge(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DdsBridge::~DdsBridge() = default;

int DdsBridge::domain() const { return impl_->domain_id; }

bool DdsBridge::fail(const char* call, Topic t, int rc) {
  ++errors_;
  last_error_ = rc_text(call, t, rc);
  return false;
}

Result<std::unique_ptr<DdsBridge>> DdsBridge::open(const DdsOptions& o) {
  if (o.domain < 0 || o.domain > 230) {
    return Error{"dds domain " + std::to_string(o.domain) +
                 " is outside [0, 230] (Cyclone's port mapping)"};
  }
  if (o.max_participant_index < 1 || o.max_participant_index > 119) {
    return Error{"dds max_participant_index " + std::to_string(o.max_participant_index) +
                 " is outside [1, 119]"};
  }
  auto impl = std::make_unique<Impl>();
  impl->options = o;
  impl->domain_id = o.domain;

  const std::string xml = dds_config_xml(o);
  if (!xml.empty()) {
    auto& reg = domain_registry();
    std::lock_guard<std::mutex> lock(reg.mutex);
    auto it = reg.domains.find(o.domain);
    if (it != reg.domains.end()) {
      ++it->second.second;
    } else {
      const dds_entity_t d = dds_create_domain(static_cast<dds_domainid_t>(o.domain), xml.c_str());
      if (d < 0) {
        return Error{"dds_create_domain(" + std::to_string(o.domain) + "): " + dds_strretcode(d) +
                     " (config " + xml + ")"};
      }
      reg.domains[o.domain] = {d, 1};
    }
    impl->own_domain = true;
  }

  impl->participant =
      dds_create_participant(static_cast<dds_domainid_t>(o.domain), nullptr, nullptr);
  if (impl->participant < 0) {
    return Error{"dds_create_participant(domain " + std::to_string(o.domain) +
                 "): " + dds_strretcode(impl->participant)};
  }
  // One publisher and one subscriber, in the options' partition ("" = the default partition).
  {
    dds_qos_t* pq = dds_create_qos();
    dds_qset_partition1(pq, o.partition.c_str());
    impl->publisher = dds_create_publisher(impl->participant, pq, nullptr);
    impl->subscriber = dds_create_subscriber(impl->participant, pq, nullptr);
    dds_delete_qos(pq);
    if (impl->publisher < 0) {
      return Error{std::string("dds_create_publisher: ") + dds_strretcode(impl->publisher)};
    }
    if (impl->subscriber < 0) {
      return Error{std::string("dds_create_subscriber: ") + dds_strretcode(impl->subscriber)};
    }
  }
  impl->waitset = dds_create_waitset(impl->participant);
  if (impl->waitset < 0) {
    return Error{std::string("dds_create_waitset: ") + dds_strretcode(impl->waitset)};
  }

  for (std::uint32_t i = 0; i < kTopicCount; ++i) {
    const Topic t = static_cast<Topic>(i);
    if (!o.writers.has(t) && !o.readers.has(t)) continue;
    dds_qos_t* qos = qos_for(t, o.history);
    impl->topics[i] =
        dds_create_topic(impl->participant, descriptor(t), kTopicNames[i], qos, nullptr);
    if (impl->topics[i] < 0) {
      const int rc = impl->topics[i];
      dds_delete_qos(qos);
      return Error{rc_text("dds_create_topic", t, rc)};
    }
    if (o.writers.has(t)) {
      impl->writers[i] = dds_create_writer(impl->publisher, impl->topics[i], qos, nullptr);
      if (impl->writers[i] < 0) {
        const int rc = impl->writers[i];
        dds_delete_qos(qos);
        return Error{rc_text("dds_create_writer", t, rc)};
      }
    }
    if (o.readers.has(t)) {
      impl->readers[i] = dds_create_reader(impl->subscriber, impl->topics[i], qos, nullptr);
      if (impl->readers[i] < 0) {
        const int rc = impl->readers[i];
        dds_delete_qos(qos);
        return Error{rc_text("dds_create_reader", t, rc)};
      }
      // Triggers while any sample (data or dispose) sits in the reader's cache.
      const dds_entity_t cond = dds_create_readcondition(impl->readers[i], DDS_ANY_STATE);
      if (cond < 0) {
        dds_delete_qos(qos);
        return Error{rc_text("dds_create_readcondition", t, cond)};
      }
      const dds_return_t rc = dds_waitset_attach(impl->waitset, cond, static_cast<dds_attach_t>(i));
      if (rc < 0) {
        dds_delete_qos(qos);
        return Error{rc_text("dds_waitset_attach", t, rc)};
      }
    }
    dds_delete_qos(qos);
  }
  return std::unique_ptr<DdsBridge>(new DdsBridge(std::move(impl)));
}

// ---- publishing ---------------------------------------------------------------------------

namespace {
dds_entity_t writer_of(const DdsBridge::Impl& impl, Topic t) { return impl.writers[idx(t)]; }
}  // namespace

#define SKYLANE_REQUIRE_WRITER(t)               \
  const dds_entity_t wr = writer_of(*impl_, t); \
  if (wr <= 0)                                  \
  return fail("write (no writer for this topic in DdsOptions)", t, DDS_RETCODE_PRECONDITION_NOT_MET)

bool DdsBridge::write_flush(int writer, const void* sample, Topic t) {
  dds_return_t rc = dds_write(writer, sample);
  if (rc < 0) return fail("dds_write", t, rc);
  dds_write_flush(writer);  // void in Cyclone 0.10
  return true;
}

bool DdsBridge::dispose_flush(int writer, const void* key_sample, Topic t) {
  // Dispose tells current readers; unregistering lets the writer forget the instance, so late
  // joiners do not receive it at all.
  dds_return_t rc = dds_dispose(writer, key_sample);
  if (rc < 0) return fail("dds_dispose", t, rc);
  rc = dds_unregister_instance(writer, key_sample);
  if (rc < 0) return fail("dds_unregister_instance", t, rc);
  dds_write_flush(writer);
  return true;
}

bool DdsBridge::publish_states(std::span<const StateMsg> states) {
  return publish_local_states(states, {});
}

void DdsBridge::set_state_geodesy(StateGeodesy geodesy) {
  StateWriter& w = impl_->state_writer;
  std::lock_guard<std::mutex> lock(w.mutex);
  w.geodesy = std::move(geodesy);
}

bool DdsBridge::publish_local_states(std::span<const StateMsg> states,
                                     std::span<const double> local_m) {
  SKYLANE_REQUIRE_WRITER(Topic::kUavState);
  StateWriter& w = impl_->state_writer;
  std::unique_lock<std::mutex> lock(w.mutex);
  if (!local_m.empty() && (!w.geodesy || local_m.size() != 3 * states.size())) {
    lock.unlock();
    return fail(w.geodesy ? "publish_local_states (3 local coordinates per state needed)"
                          : "publish_local_states (no geodesy function set)",
                Topic::kUavState, DDS_RETCODE_BAD_PARAMETER);
  }
  if (!w.thread.joinable()) w.thread = std::thread([&w, wr] { w.run(wr); });
  w.cv.wait(lock, [&] { return !w.has_pending; });
  w.pending.assign(states.begin(), states.end());
  w.pending_local.assign(local_m.begin(), local_m.end());
  w.has_pending = true;
  // Failures of earlier batches (the thread's) are reported here, on the caller's thread.
  bool ok = true;
  if (w.errors > 0) {
    errors_ += w.errors;
    last_error_ = w.last_error;
    w.errors = 0;
    ok = false;
  }
  lock.unlock();
  w.cv.notify_all();
  return ok;
}

bool DdsBridge::publish(const StateMsg& state) { return publish_states({&state, 1}); }

bool DdsBridge::publish(const RouteMsg& m) {
  SKYLANE_REQUIRE_WRITER(Topic::kRoute);
  skylane_Route s{};
  s.uav_id = m.uav_id;
  s.revision = m.revision;
  s.tick = m.tick;
  s.sim_time_s = m.sim_time_s;
  s.planner = borrow(m.planner);
  s.length_m = m.length_m;
  s.echelon = m.echelon;
  auto& w = impl_->waypoint_scratch;
  w.clear();
  for (const auto& p : m.waypoints) w.push_back({p.lat_deg, p.lon_deg, p.alt_m});
  s.waypoints._length = s.waypoints._maximum = static_cast<std::uint32_t>(w.size());
  s.waypoints._buffer = w.data();
  s.waypoints._release = false;
  return write_flush(wr, &s, Topic::kRoute);
}

bool DdsBridge::remove_route(std::uint32_t uav_id) {
  SKYLANE_REQUIRE_WRITER(Topic::kRoute);
  skylane_Route s{};
  s.uav_id = uav_id;
  s.planner = borrow(std::string());
  return dispose_flush(wr, &s, Topic::kRoute);
}

bool DdsBridge::publish(const EventMsg& m) {
  SKYLANE_REQUIRE_WRITER(Topic::kEvent);
  const skylane_Event s = to_dds(m);
  return write_flush(wr, &s, Topic::kEvent);
}

bool DdsBridge::publish(const ZoneMsg& m) {
  SKYLANE_REQUIRE_WRITER(Topic::kZone);
  const skylane_Zone s = to_dds(m, impl_->vertex_scratch);
  return write_flush(wr, &s, Topic::kZone);
}

bool DdsBridge::remove_zone(const std::string& zone_id) {
  SKYLANE_REQUIRE_WRITER(Topic::kZone);
  ZoneMsg key;
  key.zone_id = zone_id;
  const skylane_Zone s = to_dds(key, impl_->vertex_scratch);
  return dispose_flush(wr, &s, Topic::kZone);
}

bool DdsBridge::publish(const StatusMsg& m) {
  SKYLANE_REQUIRE_WRITER(Topic::kStatus);
  const skylane_Status s = to_dds(m);
  return write_flush(wr, &s, Topic::kStatus);
}

bool DdsBridge::send(const CommandMsg& m) {
  SKYLANE_REQUIRE_WRITER(Topic::kCommand);
  const skylane_Command s = to_dds(m, impl_->vertex_scratch);
  return write_flush(wr, &s, Topic::kCommand);
}

bool DdsBridge::reply(const ReplyMsg& m) {
  SKYLANE_REQUIRE_WRITER(Topic::kCommandReply);
  const skylane_CommandReply s = to_dds(m);
  return write_flush(wr, &s, Topic::kCommandReply);
}

bool DdsBridge::publish(const TelemetryMsg& m) {
  SKYLANE_REQUIRE_WRITER(Topic::kTelemetry);
  const skylane_Telemetry s = to_dds(m);
  return write_flush(wr, &s, Topic::kTelemetry);
}

#undef SKYLANE_REQUIRE_WRITER

// ---- taking -------------------------------------------------------------------------------

namespace {

// Takes everything in the reader's cache on loan, converting each valid sample with `convert`
// and each dispose notification with `on_dispose` (nullptr: ignored). Returns the first negative
// DDS return code, or 0.
template <class C, class M, class Convert, class OnDispose>
dds_return_t take_all(dds_entity_t rd, std::vector<M>& out, Convert convert, OnDispose on_dispose) {
  constexpr int kBatch = 256;
  for (;;) {
    std::array<void*, kBatch> samples{};
    std::array<dds_sample_info_t, kBatch> infos{};
    const dds_return_t n = dds_take(rd, samples.data(), infos.data(), kBatch, kBatch);
    if (n < 0) return n;
    for (int i = 0; i < n; ++i) {
      const C& s = *static_cast<const C*>(samples[i]);
      if (infos[i].valid_data) {
        out.push_back(convert(s));
      } else if (infos[i].instance_state == DDS_IST_NOT_ALIVE_DISPOSED) {
        on_dispose(s, out);  // only the key fields of s are meaningful
      }
    }
    if (n > 0) {
      const dds_return_t rc = dds_return_loan(rd, samples.data(), n);
      if (rc < 0) return rc;
    }
    if (n < kBatch) return 0;
  }
}

template <class C, class M>
void ignore_dispose(const C&, std::vector<M>&) {}

}  // namespace

#define SKYLANE_TAKE(TOPIC, CTYPE, MTYPE, ON_DISPOSE)                   \
  std::vector<MTYPE> out;                                               \
  const dds_entity_t rd = impl_->readers[idx(TOPIC)];                   \
  if (rd <= 0) {                                                        \
    fail("dds_take (no reader for this topic in DdsOptions)", TOPIC,    \
         DDS_RETCODE_PRECONDITION_NOT_MET);                             \
    return out;                                                         \
  }                                                                     \
  const dds_return_t rc = take_all<CTYPE, MTYPE>(                       \
      rd, out, [](const CTYPE& s) { return from_dds(s); }, ON_DISPOSE); \
  if (rc < 0) fail("dds_take", TOPIC, rc);                              \
  return out

std::vector<CommandMsg> DdsBridge::poll_commands() {
  SKYLANE_TAKE(Topic::kCommand, skylane_Command, CommandMsg,
               (ignore_dispose<skylane_Command, CommandMsg>));
}
std::vector<TelemetryMsg> DdsBridge::poll_telemetry() {
  SKYLANE_TAKE(Topic::kTelemetry, skylane_Telemetry, TelemetryMsg,
               (ignore_dispose<skylane_Telemetry, TelemetryMsg>));
}
std::vector<StateMsg> DdsBridge::take_states() {
  SKYLANE_TAKE(Topic::kUavState, skylane_UavState, StateMsg,
               (ignore_dispose<skylane_UavState, StateMsg>));
}
std::vector<RouteMsg> DdsBridge::take_routes() {
  SKYLANE_TAKE(Topic::kRoute, skylane_Route, RouteMsg, (ignore_dispose<skylane_Route, RouteMsg>));
}
std::vector<EventMsg> DdsBridge::take_events() {
  SKYLANE_TAKE(Topic::kEvent, skylane_Event, EventMsg, (ignore_dispose<skylane_Event, EventMsg>));
}
std::vector<ZoneMsg> DdsBridge::take_zones() {
  SKYLANE_TAKE(Topic::kZone, skylane_Zone, ZoneMsg,
               ([](const skylane_Zone& s, std::vector<ZoneMsg>& v) {
                 ZoneMsg m;
                 m.zone_id = str(s.zone_id);
                 m.removed = true;
                 v.push_back(std::move(m));
               }));
}
std::vector<StatusMsg> DdsBridge::take_status() {
  SKYLANE_TAKE(Topic::kStatus, skylane_Status, StatusMsg,
               (ignore_dispose<skylane_Status, StatusMsg>));
}
std::vector<ReplyMsg> DdsBridge::take_replies() {
  SKYLANE_TAKE(Topic::kCommandReply, skylane_CommandReply, ReplyMsg,
               (ignore_dispose<skylane_CommandReply, ReplyMsg>));
}

#undef SKYLANE_TAKE

// ---- waiting ------------------------------------------------------------------------------

bool DdsBridge::wait_for_data(double timeout_s) {
  std::array<dds_attach_t, kTopicCount> triggered{};
  const dds_duration_t timeout = timeout_s <= 0 ? 0 : static_cast<dds_duration_t>(timeout_s * 1e9);
  const dds_return_t n =
      dds_waitset_wait(impl_->waitset, triggered.data(), triggered.size(), timeout);
  if (n < 0) {
    ++errors_;
    last_error_ = std::string("dds_waitset_wait: ") + dds_strretcode(n);
    return false;
  }
  return n > 0;
}

bool DdsBridge::wait_for_acks(Topic t, double timeout_s) {
  if (t == Topic::kUavState) impl_->state_writer.wait_idle();  // handed over is not yet sent
  const dds_entity_t wr = impl_->writers[idx(t)];
  if (wr <= 0)
    return fail("dds_wait_for_acks (no writer for this topic)", t,
                DDS_RETCODE_PRECONDITION_NOT_MET);
  const dds_return_t rc =
      dds_wait_for_acks(wr, static_cast<dds_duration_t>(std::max(0.0, timeout_s) * 1e9));
  if (rc == DDS_RETCODE_TIMEOUT) return false;
  return rc < 0 ? fail("dds_wait_for_acks", t, rc) : true;
}

int DdsBridge::matched(Topic t) const {
  const dds_entity_t wr = impl_->writers[idx(t)];
  if (wr > 0) {
    dds_publication_matched_status_t st;
    if (dds_get_publication_matched_status(wr, &st) < 0) return -1;
    return static_cast<int>(st.current_count);
  }
  const dds_entity_t rd = impl_->readers[idx(t)];
  if (rd > 0) {
    dds_subscription_matched_status_t st;
    if (dds_get_subscription_matched_status(rd, &st) < 0) return -1;
    return static_cast<int>(st.current_count);
  }
  return -1;
}

bool DdsBridge::wait_for_match(Topic t, int n, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(timeout_s));
  for (;;) {
    const int m = matched(t);
    if (m < 0) {
      ++errors_;
      last_error_ = std::string("matched status of ") + topic_name(t) +
                    ": no writer or reader for this topic, or a DDS error";
      return false;
    }
    if (m >= n) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace skylane::sim
