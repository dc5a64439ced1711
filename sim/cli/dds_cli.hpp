#pragma once
// The DDS options every DDS-speaking subcommand takes (--domain, --dds-interface,
// --dds-partition), in one place.
#include <CLI/CLI.hpp>
#include <string>

#include "skylane/sim/dds_bridge.hpp"

namespace skylane::cli {

struct DdsCliOptions {
  int domain = 0;
  std::string interface;  // empty: loopback only
  std::string partition;  // empty: the default partition

  // The bridge options for these, with the given endpoints.
  sim::DdsOptions bridge_options(sim::TopicSet writers, sim::TopicSet readers) const {
    sim::DdsOptions o;
    o.domain = domain;
    o.interface = interface;
    o.partition = partition;
    o.writers = writers;
    o.readers = readers;
    return o;
  }
};

inline void add_dds_options(CLI::App* app, DdsCliOptions& o) {
  app->add_option("--domain", o.domain, "DDS domain id")
      ->check(CLI::Range(0, 230))
      ->capture_default_str();
  app->add_option("--dds-interface", o.interface,
                  "network interface name or address to use instead of loopback-only "
                  "(CYCLONEDDS_URI, when set, wins)");
  app->add_option("--dds-partition", o.partition,
                  "DDS partition to publish and subscribe in (default: the default partition)");
}

}  // namespace skylane::cli
