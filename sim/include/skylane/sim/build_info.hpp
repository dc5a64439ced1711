#pragma once
#include <string>

namespace skylane::sim {
// "skylane <version> (<compiler>, <build type>)": recorded in every report.
std::string build_info();
}  // namespace skylane::sim
