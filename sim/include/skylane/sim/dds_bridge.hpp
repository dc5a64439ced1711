#pragma once
// The one adapter between skylane and Cyclone DDS: owns the domain, participant, topics, writers
// and readers; converts the core messages (messages.hpp) to and from the idlc-generated types.
// Only dds_bridge.cpp includes dds/dds.h and the generated header.
//
// The same class serves both sides: the server (writes state, routes, events, zones, status and
// replies; reads commands and telemetry) and a client such as `skylane echo` / `skylane send`
// (reads whatever it asks for; writes commands or telemetry). DdsOptions::server() and
// DdsOptions::client() give the two usual sets of endpoints.
//
// Network, safe by default: unless `interface` is given or CYCLONEDDS_URI is set, the domain is
// created with an explicit configuration that binds to the loopback interface only, multicast
// off, unicast discovery to 127.0.0.1 (see dds_config_xml()).
//
// Threading: one thread uses a bridge at a time (Cyclone itself is thread-safe; the bridge's
// scratch buffers and error counters are not).
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "skylane/planner/result.hpp"
#include "skylane/sim/messages.hpp"

namespace skylane::sim {

enum class Topic : std::uint32_t {
  kUavState,
  kRoute,
  kEvent,
  kZone,
  kStatus,
  kCommand,
  kCommandReply,
  kTelemetry,
};
inline constexpr std::uint32_t kTopicCount = 8;

// "skylane/uav_state", ... (the fixed public names).
const char* topic_name(Topic t);
// Accepts the full name or its short form ("uav_state", "route", ...).
std::optional<Topic> topic_from_name(const std::string& name);

// A set of topics, as a bit mask.
class TopicSet {
 public:
  TopicSet() = default;
  TopicSet(std::initializer_list<Topic> topics) {
    for (Topic t : topics) add(t);
  }
  TopicSet& add(Topic t) {
    bits_ |= 1u << static_cast<std::uint32_t>(t);
    return *this;
  }
  bool has(Topic t) const { return (bits_ >> static_cast<std::uint32_t>(t)) & 1u; }

 private:
  std::uint32_t bits_ = 0;
};

// History depths (the QoS table of docs/dds.md). Writers and readers of a topic use the same;
// commands and replies are keep-all.
struct DdsHistory {
  int event_depth = 1000;   // per event instance; deep enough for a slow reader
  int telemetry_depth = 8;  // per external UAV
};

struct DdsOptions {
  int domain = 0;         // DDS domain id, [0, 230] (Cyclone's port mapping limit)
  std::string interface;  // empty: loopback only; else a network interface name or address
  // DDS partition of every reader and writer; empty: the default partition. Lets several
  // servers share a domain (and keeps concurrently running tests apart).
  std::string partition;
  TopicSet writers;  // topics this process publishes
  TopicSet readers;  // topics this process subscribes to
  DdsHistory history;
  // Highest DDSI participant index for unicast discovery on loopback; each process on the host
  // in the same domain takes one (so this many + 1 processes at most).
  int max_participant_index = 40;

  static DdsOptions server(int domain);  // writes outputs + replies, reads commands + telemetry
  static DdsOptions client(int domain);  // writes commands + telemetry, reads replies
};

// The XML configuration the bridge gives dds_create_domain for `options` (empty string when the
// user's CYCLONEDDS_URI is to be used instead). Exposed for the docs and tests.
std::string dds_config_xml(const DdsOptions& options);

class DdsBridge {
 public:
  // Creates every entity the options ask for. Errors name the DDS call, the topic and Cyclone's
  // return code ("dds_create_writer(skylane/route): Bad parameter").
  static Result<std::unique_ptr<DdsBridge>> open(const DdsOptions& options);
  ~DdsBridge();
  DdsBridge(const DdsBridge&) = delete;
  DdsBridge& operator=(const DdsBridge&) = delete;

  // --- publishing: false on a DDS error (counted; last_error() says what). Never throws.
  // The state batch is copied and handed to the bridge's writer thread, which writes it and
  // flushes it as a whole (one tick's worth); the call waits only when the thread is still a
  // whole batch behind (no sample is dropped). A write failure of the thread is returned (false)
  // by the next call; wait_for_acks(kUavState) first waits for the thread.
  bool publish_states(std::span<const msg::StateMsg> states);
  // The same for states whose positions are still in the owner's local frame: local_m holds 3
  // numbers per state (east, north, up in m), and the writer thread fills each state's lat_deg,
  // lon_deg and alt_m from them with the function given to set_state_geodesy() before writing.
  // So the caller (the tick thread) pays a copy of the batch only, not the conversion. False
  // (counted) without a geodesy function or when local_m.size() != 3 * states.size().
  bool publish_local_states(std::span<const msg::StateMsg> states, std::span<const double> local_m);
  // Fills out[i]'s lat_deg, lon_deg, alt_m from local_m[3i .. 3i+2]; runs on the writer thread
  // only (it must not share mutable state with the caller). Set before the first publish.
  using StateGeodesy =
      std::function<void(std::span<const double> local_m, std::span<msg::StateMsg> out)>;
  void set_state_geodesy(StateGeodesy geodesy);
  bool publish(const msg::StateMsg& state);
  bool publish(const msg::RouteMsg& route);
  bool remove_route(std::uint32_t uav_id);  // disposes the instance (flight gone from the run)
  bool publish(const msg::EventMsg& event);
  bool publish(const msg::ZoneMsg& zone);
  bool remove_zone(const std::string& zone_id);  // disposes: late joiners no longer see it
  bool publish(const msg::StatusMsg& status);
  bool send(const msg::CommandMsg& command);
  bool reply(const msg::ReplyMsg& reply);
  bool publish(const msg::TelemetryMsg& telemetry);

  // --- taking: every sample received since the last call, oldest first (empty on error).
  std::vector<msg::CommandMsg> poll_commands();
  std::vector<msg::TelemetryMsg> poll_telemetry();
  std::vector<msg::StateMsg> take_states();
  std::vector<msg::RouteMsg> take_routes();
  std::vector<msg::EventMsg> take_events();
  std::vector<msg::ZoneMsg> take_zones();  // disposed zones come back with removed = true
  std::vector<msg::StatusMsg> take_status();
  std::vector<msg::ReplyMsg> take_replies();
  std::vector<msg::CommandMsg> take_commands() { return poll_commands(); }
  std::vector<msg::TelemetryMsg> take_telemetry() { return poll_telemetry(); }

  // Blocks until one of this bridge's readers has data, or timeout_s passes. True when data.
  bool wait_for_data(double timeout_s);
  // Blocks until the writer of `t` is matched with at least n readers (or the reader with n
  // writers, when this bridge only reads `t`), or timeout_s passes. True when matched.
  bool wait_for_match(Topic t, int n, double timeout_s);
  // Blocks until every matched reliable reader acknowledged what the writer of `t` sent (e.g.
  // before a short-lived tool exits), or timeout_s passes. True when all were acknowledged.
  bool wait_for_acks(Topic t, double timeout_s);
  int matched(Topic t) const;  // current matched count (readers for a writer, else writers)

  std::uint64_t error_count() const { return errors_; }
  const std::string& last_error() const { return last_error_; }
  int domain() const;

  struct Impl;

 private:
  explicit DdsBridge(std::unique_ptr<Impl> impl);
  bool fail(const char* call, Topic t, int rc);
  bool write_flush(int writer, const void* sample, Topic t);        // dds_write + dds_write_flush
  bool dispose_flush(int writer, const void* key_sample, Topic t);  // dispose + unregister
  std::unique_ptr<Impl> impl_;
  std::uint64_t errors_ = 0;
  std::string last_error_;
};

}  // namespace skylane::sim
