#pragma once
// The DDS options every DDS-speaking subcommand takes (--domain, --dds-interface), in one place.
#include <CLI/CLI.hpp>
#include <string>

namespace skylane::cli {

struct DdsCliOptions {
  int domain = 0;
  std::string interface;  // empty: loopback only
};

inline void add_dds_options(CLI::App* app, DdsCliOptions& o) {
  app->add_option("--domain", o.domain, "DDS domain id")
      ->check(CLI::Range(0, 230))
      ->capture_default_str();
  app->add_option("--dds-interface", o.interface,
                  "network interface name or address to use instead of loopback-only "
                  "(CYCLONEDDS_URI, when set, wins)");
}

}  // namespace skylane::cli
