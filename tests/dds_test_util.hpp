#pragma once
// DDS tests run on a private domain per test process (the machine is shared with other test
// runs), always bound to loopback (the bridge's default).
#include <unistd.h>

namespace skylane::test {

// 100 + pid % 100: distinct for concurrently running test processes in practice, and inside
// Cyclone's port-mapping range [0, 230].
inline int private_dds_domain() { return 100 + static_cast<int>(::getpid() % 100); }

}  // namespace skylane::test
