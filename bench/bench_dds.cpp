// Publishing the state of 10,000 UAVs every tick with one reliable subscriber in another process
// (a forked child with its own Cyclone participant, loopback, private domain):
//   BM_StateTick/N            ticks back to back: publish cost per tick, samples/s offered
//   BM_StateTickPaced/N/ms    ticks paced at a real-time tick period (serve at rate 1)
//   BM_StateTickDeadReader/N  the subscriber was SIGKILLed: does the writer stall?
//   BM_StateToGeodetic/N      the ENU -> WGS84 conversion of every state (LocalFrame), alone
//   BM_TickThreadStates/N/L   what the tick thread pays to publish N states from ENU positions,
//                             paced at 100 ms: L = 0 converts them on the tick thread, then
//                             publish_states() (the path before); L = 1 hands the ENU batch over
//                             with publish_local_states() and the writer thread converts it (the
//                             path run / serve take now, dds_wire.cpp)
// Counters: delivered = fraction of published samples the subscriber took, delivered_per_s,
// cost_per_tick_ms (wall time of publish_states on the tick thread), cpu_per_tick_ms (the whole
// process: Cyclone's and the bridge's writer threads included), tick_ms (the tick period as
// measured in this run: wall time / ticks), share_of_tick = cost_per_tick_ms / tick_ms.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <thread>
#include <vector>

#include "skylane/planner/local_frame.hpp"
#include "skylane/sim/dds_bridge.hpp"

namespace {

using skylane::sim::DdsBridge;
using skylane::sim::DdsOptions;
using skylane::sim::Topic;
using skylane::sim::msg::StateMsg;

int g_domain = 0;
pid_t g_child = -1;
int g_count_fd = -1;  // child's running sample count, 8 bytes at a time
std::uint64_t g_last_count = 0;
std::unique_ptr<DdsBridge> g_server;

std::atomic<bool> g_stop{false};
void on_term(int) { g_stop = true; }

// The subscriber: takes every state sample and reports its running total every 20 ms.
[[noreturn]] void subscriber(int out_fd) {
  signal(SIGTERM, on_term);
  DdsOptions o;
  o.domain = g_domain;
  o.readers = {Topic::kUavState};
  auto b = DdsBridge::open(o);
  if (!b) {
    std::fprintf(stderr, "subscriber: %s\n", b.error().c_str());
    _exit(1);
  }
  std::uint64_t count = 0;
  auto last_report = std::chrono::steady_clock::now();
  while (!g_stop) {
    if ((*b)->wait_for_data(0.02)) count += (*b)->take_states().size();
    const auto now = std::chrono::steady_clock::now();
    if (now - last_report > std::chrono::milliseconds(20)) {
      if (write(out_fd, &count, sizeof count) < 0) break;
      last_report = now;
    }
  }
  _exit(0);
}

std::uint64_t subscriber_count() {
  std::uint64_t v;
  while (read(g_count_fd, &v, sizeof v) == static_cast<ssize_t>(sizeof v)) g_last_count = v;
  return g_last_count;
}

// Waits until the subscriber's count stops moving (or reaches `target`).
std::uint64_t settle(std::uint64_t target) {
  std::uint64_t prev = subscriber_count();
  for (int stable = 0; stable < 10;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const std::uint64_t now = subscriber_count();
    if (now >= target) return now;
    stable = now == prev ? stable + 1 : 0;
    prev = now;
  }
  return prev;
}

std::vector<StateMsg> fleet(std::size_t n) {
  std::vector<StateMsg> v(n);
  for (std::size_t i = 0; i < n; ++i) {
    v[i].uav_id = static_cast<std::uint32_t>(i);
    v[i].lat_deg = 48.85 + 1e-5 * static_cast<double>(i % 1000);
    v[i].lon_deg = 2.35 + 1e-5 * static_cast<double>(i / 1000);
    v[i].alt_m = 60;
    v[i].phase = skylane::sim::msg::Phase::kCruise;
    v[i].waypoint_count = 8;
  }
  return v;
}

double process_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

void run_ticks(benchmark::State& st, double period_ms) {
  const auto n = static_cast<std::size_t>(st.range(0));
  auto states = fleet(n);
  const std::uint64_t before = settle(0);
  std::uint64_t tick = 0;
  double publish_s = 0;
  const double cpu0 = process_cpu_s();
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : st) {
    ++tick;
    const auto start = std::chrono::steady_clock::now();
    for (auto& s : states) {
      s.tick = tick;
      s.sim_time_s = 0.1 * static_cast<double>(tick);
    }
    if (!g_server->publish_states(states)) st.SkipWithError(g_server->last_error().c_str());
    const auto end = std::chrono::steady_clock::now();
    const double dt = std::chrono::duration<double>(end - start).count();
    publish_s += dt;
    if (period_ms > 0) {
      st.SetIterationTime(dt);
      std::this_thread::sleep_until(start + std::chrono::duration<double, std::milli>(period_ms));
    }
  }
  const double ticks_wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu_s = process_cpu_s() - cpu0;
  const std::uint64_t published = tick * n;
  const std::uint64_t delivered = settle(before + published) - before;
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  st.counters["delivered"] = static_cast<double>(delivered) / static_cast<double>(published);
  st.counters["delivered_per_s"] = static_cast<double>(delivered) / wall_s;
  const double ticks = static_cast<double>(tick);
  st.counters["cost_per_tick_ms"] = 1e3 * publish_s / ticks;
  st.counters["cpu_per_tick_ms"] = 1e3 * cpu_s / ticks;
  st.counters["tick_ms"] = 1e3 * ticks_wall_s / ticks;
  st.counters["share_of_tick"] = publish_s / ticks_wall_s;
  st.SetItemsProcessed(static_cast<std::int64_t>(published));
}

const skylane::planner::LocalFrame g_frame({48.85, 2.35, 35});

void BM_TickThreadStates(benchmark::State& st) {
  const auto n = static_cast<std::size_t>(st.range(0));
  const bool local = st.range(1) != 0;
  auto states = fleet(n);
  std::vector<double> enu(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    enu[3 * i] = static_cast<double>(i % 1000);
    enu[3 * i + 1] = static_cast<double>(i / 1000) * 3.0;
    enu[3 * i + 2] = 60;
  }
  const std::uint64_t before = settle(0);
  std::uint64_t tick = 0;
  double publish_s = 0;
  for (auto _ : st) {
    ++tick;
    const auto start = std::chrono::steady_clock::now();
    for (auto& s : states) s.tick = tick;
    bool ok;
    if (local) {
      ok = g_server->publish_local_states(states, enu);
    } else {
      for (std::size_t i = 0; i < n; ++i) {
        const auto g = g_frame.to_geodetic({enu[3 * i], enu[3 * i + 1], enu[3 * i + 2]});
        states[i].lat_deg = g.lat_deg;
        states[i].lon_deg = g.lon_deg;
        states[i].alt_m = g.alt_m;
      }
      ok = g_server->publish_states(states);
    }
    if (!ok) st.SkipWithError(g_server->last_error().c_str());
    const double dt =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    publish_s += dt;
    st.SetIterationTime(dt);
    std::this_thread::sleep_until(start + std::chrono::milliseconds(100));
  }
  const std::uint64_t published = tick * n;
  const std::uint64_t delivered = settle(before + published) - before;
  st.counters["delivered"] = static_cast<double>(delivered) / static_cast<double>(published);
  st.counters["cost_per_tick_ms"] = 1e3 * publish_s / static_cast<double>(tick);
  st.SetItemsProcessed(static_cast<std::int64_t>(published));
}

void BM_StateTick(benchmark::State& st) { run_ticks(st, 0); }
void BM_StateTickPaced(benchmark::State& st) { run_ticks(st, static_cast<double>(st.range(1))); }
void BM_StateTickDeadReader(benchmark::State& st) {
  if (g_child > 0) {
    kill(g_child, SIGKILL);  // the subscriber this bench started; its lease is still valid
    waitpid(g_child, nullptr, 0);
    g_child = -1;
  }
  run_ticks(st, static_cast<double>(st.range(1)));
}

void BM_StateToGeodetic(benchmark::State& st) {
  const auto n = static_cast<std::size_t>(st.range(0));
  const skylane::planner::LocalFrame frame({48.85, 2.35, 35});
  auto states = fleet(n);
  for (auto _ : st) {
    for (std::size_t i = 0; i < n; ++i) {
      const auto g = frame.to_geodetic({static_cast<double>(i % 1000), static_cast<double>(i), 60});
      states[i].lat_deg = g.lat_deg;
      states[i].lon_deg = g.lon_deg;
      states[i].alt_m = g.alt_m;
    }
    benchmark::DoNotOptimize(states.data());
  }
  st.SetItemsProcessed(static_cast<std::int64_t>(st.iterations() * n));
}

BENCHMARK(BM_StateToGeodetic)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TickThreadStates)
    ->ArgsProduct({{1000, 10000}, {0, 1}})
    ->Iterations(30)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StateTick)->Arg(1000)->Arg(10000)->Iterations(30)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StateTickPaced)
    ->Args({10000, 100})
    ->Iterations(30)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_StateTickDeadReader)
    ->Args({10000, 100})
    ->Iterations(30)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  unsetenv("CYCLONEDDS_URI");
  g_domain = 100 + static_cast<int>(getpid() % 100);
  int fds[2];
  if (pipe(fds) != 0) return 1;
  // Fork before any DDS entity exists in this process (Cyclone's threads do not survive fork).
  g_child = fork();
  if (g_child == 0) {
    close(fds[0]);
    subscriber(fds[1]);
  }
  close(fds[1]);
  g_count_fd = fds[0];
  fcntl(g_count_fd, F_SETFL, O_NONBLOCK);
  auto b = DdsBridge::open(DdsOptions::server(g_domain));
  if (!b) {
    std::fprintf(stderr, "%s\n", b.error().c_str());
    return 1;
  }
  g_server = std::move(*b);
  // What wire::Link installs: the states' conversion on the writer thread.
  g_server->set_state_geodesy(
      [frame = g_frame](std::span<const double> l, std::span<StateMsg> out) {
        for (std::size_t i = 0; i < out.size(); ++i) {
          const auto g = frame.to_geodetic({l[3 * i], l[3 * i + 1], l[3 * i + 2]});
          out[i].lat_deg = g.lat_deg;
          out[i].lon_deg = g.lon_deg;
          out[i].alt_m = g.alt_m;
        }
      });
  if (!g_server->wait_for_match(Topic::kUavState, 1, 10)) {
    std::fprintf(stderr, "the subscriber process never matched\n");
    return 1;
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  g_server.reset();
  if (g_child > 0) {
    kill(g_child, SIGTERM);
    waitpid(g_child, nullptr, 0);
  }
  return 0;
}
