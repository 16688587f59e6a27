// What the HTTP listener costs the control loop (issue 7: "costs the control loop nothing
// measurable; measure it"). One replay daemon (lockstep, rendered camera, so /map.png is real)
// runs the paper tray; windows with no HTTP client alternate with windows where 4 pages are
// open: 4 event streams, and their polling (the map and the graph, each once a second per page)
// plus a Prometheus scrape, all 4 times a second. Per window: the control cycles' mean wall
// duration (from /metrics' own histogram), and the io thread's CPU per cycle (schedstat), whose
// rise is the time the loop's thread gave to HTTP. Printed; the asserts only catch a loop that
// HTTP clients really slow down, since a shared machine swings these figures by 2x.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>

#include "daemon/daemon_fixture.hpp"
#include "daemon/http_client.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double io_thread_cpu_s(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/schedstat");
  double ns = 0;
  in >> ns;
  return ns / 1e9;
}

// coverd_control_cycles_total and the cycle duration histogram's _sum, from /metrics.
std::pair<double, double> cycle_counters(int port) {
  const HttpReply r = http_get(port, "/metrics");
  double cycles = 0, sum = 0;
  std::istringstream in(r.body);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("coverd_control_cycles_total ", 0) == 0) cycles = std::stod(line.substr(28));
    if (line.rfind("coverd_control_cycle_duration_seconds_sum ", 0) == 0)
      sum = std::stod(line.substr(42));
  }
  return {cycles, sum};
}

struct Window {
  double cycles = 0, duration_s = 0, io_s = 0, wall_s = 0;
  double cycles_per_s() const { return cycles / wall_s; }
  double mean_cycle_us() const { return duration_s / cycles * 1e6; }
  double io_us_per_cycle() const { return io_s / cycles * 1e6; }
};

Window measure(int port, pid_t pid, RpcClient& control, std::chrono::milliseconds length) {
  for (;;) {
    if (control.call("status")["result"]["state"] == "idle") control.call("start");
    const auto [c0, s0] = cycle_counters(port);
    const double io0 = io_thread_cpu_s(pid);
    const auto t0 = Clock::now();
    std::this_thread::sleep_for(length);
    const auto [c1, s1] = cycle_counters(port);
    const double io1 = io_thread_cpu_s(pid);
    if (c1 - c0 < 50) continue;  // a run ended in the window: take it again
    return {c1 - c0, s1 - s0, io1 - io0, std::chrono::duration<double>(Clock::now() - t0).count()};
  }
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Four open pages: their event streams and their polling, on threads of their own.
struct Pages {
  std::atomic<bool> quit{false};
  std::atomic<long> events{0}, requests{0}, failures{0};
  std::vector<std::thread> threads;

  explicit Pages(int port) {
    for (int i = 0; i < 4; ++i)
      threads.emplace_back([this, port] {
        SseClient stream(port);
        while (!quit)
          if (stream.next(std::chrono::milliseconds(50))) ++events;
      });
    threads.emplace_back([this, port] {
      while (!quit) {
        for (const char* target : {"/map.png", "/api/graph", "/metrics"})
          (http_get(port, target).status == 200 ? requests : failures) += 1;
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
      }
    });
  }
  ~Pages() {
    quit = true;
    for (auto& t : threads) t.join();
  }
};

TEST(HttpLoad, FourOpenPagesAndScrapesCostTheControlLoopNothingMeasurable) {
  TempDir dir;
  DaemonSetup setup;
  setup.world = COVERD_SOURCE_DIR "/worlds/paper-tray.json";
  setup.camera = "sim";
  setup.extra = {{"http", {{"listen", "127.0.0.1:0"}}}};
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient control(daemon.socket);
  wait_serial_up(control);
  const int port = url_port(control.call("status")["result"]["http"]["url"].get<std::string>());
  ASSERT_EQ(control.call("start")["result"].is_object(), true);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  constexpr int kRounds = 5;
  constexpr auto kLength = std::chrono::milliseconds(600);
  std::vector<Window> idle, loaded;
  long events = 0, requests = 0, failures = 0;
  for (int round = 0; round < kRounds; ++round) {
    idle.push_back(measure(port, daemon.child.pid, control, kLength));
    Pages pages(port);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    loaded.push_back(measure(port, daemon.child.pid, control, kLength));
    events += pages.events;
    requests += pages.requests;
    failures += pages.failures;
  }
  auto med = [](const std::vector<Window>& w, double (Window::*f)() const) {
    std::vector<double> v;
    for (const auto& x : w) v.push_back((x.*f)());
    return median(v);
  };
  const double idle_cycle = med(idle, &Window::mean_cycle_us);
  const double loaded_cycle = med(loaded, &Window::mean_cycle_us);
  const double idle_io = med(idle, &Window::io_us_per_cycle);
  const double loaded_io = med(loaded, &Window::io_us_per_cycle);
  std::vector<double> http_share;
  for (const auto& w : loaded) http_share.push_back((w.io_s - idle_io / 1e6 * w.cycles) / w.wall_s);
  const double http_pct = 100.0 * median(http_share);
  std::printf(
      "http load: 4 event streams + map, graph and /metrics 4x a second, lockstep paper tray "
      "with the rendered camera, medians of %d x %lld ms:\n"
      "  control cycle (H, N, planner, D) mean %.1f us without HTTP clients, %.1f us with them "
      "(%+.1f %%)\n"
      "  io thread CPU per cycle %.1f us -> %.1f us: HTTP took %.2f %% of the io thread's wall "
      "time\n"
      "  %.0f cycles/s; %ld events streamed, %ld requests answered, %ld failed\n",
      kRounds, static_cast<long long>(kLength.count()), idle_cycle, loaded_cycle,
      100.0 * (loaded_cycle - idle_cycle) / idle_cycle, idle_io, loaded_io, http_pct,
      med(loaded, &Window::cycles_per_s), events, requests, failures);
  EXPECT_EQ(failures, 0);
  EXPECT_GT(events, 4L * kRounds * 3);  // metrics reached every stream
  EXPECT_GT(requests, 0);
  // Only a loop that HTTP really slows down doubles its cycle; the figure above is the answer.
  EXPECT_LT(loaded_cycle, 2.0 * idle_cycle + 200.0);
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

}  // namespace
}  // namespace coverd::testing
