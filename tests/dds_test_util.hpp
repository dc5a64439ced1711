#pragma once
// DDS tests run on a private domain per test process (the machine is shared with other test
// runs), always bound to loopback (the bridge's default).
#include <unistd.h>

#include <string>

namespace skylane::test {

// 100 + pid % 100: distinct for concurrently running test processes in practice, and inside
// Cyclone's port-mapping range [0, 230].
inline int private_dds_domain() { return 100 + static_cast<int>(::getpid() % 100); }

// A partition of this test process's own: even when two processes land on the same domain (here
// or another engineer's run on the same machine), their samples never mix.
inline std::string private_dds_partition() { return "skylane-test-" + std::to_string(::getpid()); }

}  // namespace skylane::test
