// The daemon under client load (issue 6, "Load"): subscribers at the fastest interval and
// clients that never read, next to the control loop.
//
// What is measured: the lockstep cycle rate (robot cycles per wall second, from status
// `cycles`). In realtime the loop runs a cycle every 20 ms of robot time by design, so its rate
// cannot show a slowdown until it overruns; in lockstep cycles go back to back with a post
// between them, so every microsecond the io thread spends on clients is a cycle lost: the
// worst case. On a shared machine the wall rate swings by 5x from one second to the next, and
// CPU time per cycle (schedstat) by 2x with it, so the end-to-end test prints both (the io
// thread's time beyond its idle CPU per cycle is its time on clients) and asserts only a bound
// that a real regression breaks. The figure that decides (the target: < 5 %) is the bench's
// below: the io thread's CPU per event fanned out, times the daemon's 10 metrics events a
// second, which needs no wall clock.
//
// The issue's load, end to end: 1 controlling client + 32 subscribers + 8 that never read
// (control.max_clients defaults to 64). The in-process bench takes the same 32 + 8 and prints
// the io thread's CPU per metrics event fanned out: the loop's share lost to them.

#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <future>
#include <memory>

#include "daemon/daemon_fixture.hpp"
#include "daemon/service/control_server.hpp"
#include "support/sanitizers.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr int kReaders = 32;
constexpr int kStuck = 8;

// CPU time in ns of one thread (the main thread is the io thread), or of every thread.
double cpu_ns(pid_t pid, bool io_thread_only) {
  double total = 0;
  for (const auto& task : fs::directory_iterator("/proc/" + std::to_string(pid) + "/task")) {
    if (io_thread_only && task.path().filename() != std::to_string(pid)) continue;
    std::ifstream in(task.path() / "schedstat");
    double ns = 0;
    in >> ns;
    total += ns;
  }
  return total;
}

long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

// A subscriber that reads everything on its own thread.
struct Reader {
  RpcClient client;
  std::atomic<long> events{0};
  std::atomic<bool> quit{false};
  std::thread thread;

  explicit Reader(const std::string& socket) : client(socket) {
    client.send_raw(R"({"jsonrpc":"2.0","id":1,"method":"subscribe","params":{"interval_ms":0}})"
                    "\n");
    thread = std::thread([this] {
      while (!quit && !client.closed())
        if (auto m = client.next(std::chrono::milliseconds(50)); m && m->contains("method"))
          ++events;
    });
  }
  ~Reader() {
    quit = true;
    thread.join();
  }
};

// Subscribes to everything and then never reads a byte.
std::unique_ptr<RpcClient> stuck_client(const std::string& socket) {
  auto c = std::make_unique<RpcClient>(socket);
  c->send_raw(R"({"jsonrpc":"2.0","id":1,"method":"subscribe"})"
              "\n");
  return c;
}

// The run's cycles so far; a new run when the last one ended (nullopt then).
std::optional<std::uint64_t> cycles(RpcClient& control) {
  const json s = control.call("status")["result"];
  if (s["state"] == "running" && s["cycles"].is_number()) return s["cycles"].get<std::uint64_t>();
  if (s["state"] == "idle") control.call("start");
  return std::nullopt;
}

struct Window {
  double cycles = 0;
  double wall_s = 0;
  double io_s = 0;       // io thread CPU
  double process_s = 0;  // the daemon's CPU (io thread, built-in emulator, ...)
  double rate() const { return cycles / wall_s; }
  double io_us_per_cycle() const { return io_s / cycles * 1e6; }
};

// One window within one run (a run that ends meanwhile is replaced and the window taken again).
Window measure(RpcClient& control, pid_t pid, std::chrono::milliseconds window) {
  for (;;) {
    const auto c0 = cycles(control);
    const double io0 = cpu_ns(pid, true), all0 = cpu_ns(pid, false);
    const auto t0 = Clock::now();
    std::this_thread::sleep_for(window);
    const auto c1 = cycles(control);
    const double io1 = cpu_ns(pid, true), all1 = cpu_ns(pid, false);
    if (!c0 || !c1 || *c1 <= *c0) continue;
    return {static_cast<double>(*c1 - *c0),
            std::chrono::duration<double>(Clock::now() - t0).count(), (io1 - io0) / 1e9,
            (all1 - all0) / 1e9};
  }
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename F>
double median_of(const std::vector<Window>& windows, F f) {
  std::vector<double> v;
  for (const auto& w : windows) v.push_back(f(w));
  return median(v);
}

std::string rates(const std::vector<Window>& windows) {
  std::string text;
  for (const auto& w : windows)
    text += (text.empty() ? "" : " ") + std::to_string(std::lround(w.rate()));
  return text;
}

TEST(Load, SubscribersAndStuckClientsDoNotSlowTheControlLoop) {
  TempDir dir;
  DaemonSetup setup;  // built-in emulator, lockstep, no camera
  setup.world = COVERD_SOURCE_DIR "/worlds/paper-tray.json";  // a run long enough to measure
  setup.dt_ms = 5;                                            // in many short cycles
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  const pid_t pid = daemon.child.pid;
  RpcClient control(daemon.socket);
  wait_serial_up(control);
  ASSERT_EQ(error_code(control.call("start")), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  // Alternating windows, so that the machine's other load falls on both sides alike.
  constexpr auto kWindow = std::chrono::milliseconds(500);
  constexpr int kRounds = 7;
  std::vector<Window> idle, loaded;
  const long rss_before = rss_kib(pid);
  long rss_loaded = 0, reader_events = 0;
  for (int round = 0; round < kRounds; ++round) {
    idle.push_back(measure(control, pid, kWindow));
    std::vector<std::unique_ptr<Reader>> readers;
    std::vector<std::unique_ptr<RpcClient>> stuck;
    for (int i = 0; i < kReaders; ++i) readers.push_back(std::make_unique<Reader>(daemon.socket));
    for (int i = 0; i < kStuck; ++i) stuck.push_back(stuck_client(daemon.socket));
    // Every client counted (connected clients are accepted as the loop gets to them).
    nlohmann::json clients;
    for (int i = 0; i < 150 && clients != 1 + kReaders + kStuck; ++i) {
      if (i > 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      clients = control.call("status")["result"]["clients"];
    }
    EXPECT_EQ(clients, 1 + kReaders + kStuck);
    loaded.push_back(measure(control, pid, kWindow));
    rss_loaded = std::max(rss_loaded, rss_kib(pid));
    for (const auto& r : readers) reader_events += r->events;
  }
  const double idle_rate = median_of(idle, [](const Window& w) { return w.rate(); });
  const double loaded_rate = median_of(loaded, [](const Window& w) { return w.rate(); });
  const double idle_io = median_of(idle, [](const Window& w) { return w.io_us_per_cycle(); });
  const double loaded_io = median_of(loaded, [](const Window& w) { return w.io_us_per_cycle(); });
  const double idle_all =
      median_of(idle, [](const Window& w) { return w.process_s / w.cycles * 1e6; });
  // The io thread's time beyond what its cycles take: time on clients, a share of the wall.
  const double client_pct = 100.0 * median_of(loaded, [&](const Window& w) {
                              return (w.io_s - idle_io / 1e6 * w.cycles) / w.wall_s;
                            });
  const double wall_drop_pct = 100.0 * (idle_rate - loaded_rate) / idle_rate;
  std::printf(
      "load: %d subscribers (interval 0) + %d never reading, lockstep, medians of %d x %lld ms:\n"
      "  io thread CPU per cycle %.1f us idle, %.1f us loaded (daemon %.1f us per idle cycle);\n"
      "  io thread time on clients: %.2f %% of the wall time -> cycle rate drop %.2f %%\n"
      "  wall cycle rate %.0f/s idle, %.0f/s loaded: %+.1f %% (windows idle %s, loaded %s: the "
      "machine's own load)\n"
      "  %.1f events per subscriber per loaded window; daemon RSS %ld -> %ld KiB\n",
      kReaders, kStuck, kRounds, static_cast<long long>(kWindow.count()), idle_io, loaded_io,
      idle_all, client_pct, client_pct, idle_rate, loaded_rate, wall_drop_pct, rates(idle).c_str(),
      rates(loaded).c_str(), static_cast<double>(reader_events) / (kRounds * kReaders), rss_before,
      rss_loaded);
  EXPECT_GT(idle_rate, 50.0);
  // What the clients cost the loop, in the daemon's own CPU time: its io thread's time on
  // them, a share of the wall time (9 % on a loaded 2-core machine).
  EXPECT_LT(client_pct, 50.0);
  // The wall rate swings with the machine's own load (5x between windows), and the 32 readers
  // of this test process take CPU from the daemon on a small machine: a loaded median at 35 %
  // of the idle one was seen beside another test on 2 cores, with the clients costing the io
  // thread 9 % of the wall time. A loop that a stuck client blocks falls to almost nothing.
  // The decisive figure is the bench's below.
  EXPECT_GT(loaded_rate, 0.2 * idle_rate);
  EXPECT_GT(reader_events, 3L * kReaders * 5);  // metrics reached every subscriber
  EXPECT_TRUE(rss_bound_holds(rss_loaded - rss_before, 16 * 1024)) << rss_loaded - rss_before;
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

TEST(Load, ClientsThatNeverReadTheirAnswersAreDroppedAndTheOthersKeepReceiving) {
  TempDir dir;
  DaemonSetup setup;
  setup.world = COVERD_SOURCE_DIR "/worlds/paper-tray.json";
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient control(daemon.socket);
  wait_serial_up(control);
  ASSERT_EQ(error_code(control.call("start")), 0);
  const long rss_before = rss_kib(daemon.child.pid);

  std::vector<std::unique_ptr<Reader>> readers;
  for (int i = 0; i < kReaders; ++i) readers.push_back(std::make_unique<Reader>(daemon.socket));
  // Each stuck client asks for far more answers than its socket buffer and its queue of 256
  // lines hold, and reads none: answers must not be dropped, so the client is.
  constexpr int kRequests = 3000;
  std::string burst;
  for (int i = 0; i < kRequests; ++i)
    burst += R"({"jsonrpc":"2.0","id":)" + std::to_string(i + 2) +
             R"(,"method":"status"})"
             "\n";
  std::vector<std::unique_ptr<RpcClient>> stuck;
  std::vector<std::thread> senders;
  for (int i = 0; i < kStuck; ++i) {
    stuck.push_back(stuck_client(daemon.socket));
    // send() blocks while the daemon holds back; it fails once the daemon hangs up.
    senders.emplace_back([fd = stuck.back()->fd(), &burst] {
      for (std::size_t done = 0; done < burst.size();) {
        const ssize_t n = ::send(fd, burst.data() + done, burst.size() - done, MSG_NOSIGNAL);
        if (n <= 0) return;
        done += static_cast<std::size_t>(n);
      }
    });
  }
  const auto t0 = Clock::now();
  json status;
  while (Clock::now() - t0 < std::chrono::seconds(20)) {
    status = control.call("status")["result"];
    // Both: right after the connects the daemon may not have accepted the stuck clients yet.
    if (status["clients"] == 1 + kReaders && status["disconnected"] == kStuck) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const double dropped_after_s = std::chrono::duration<double>(Clock::now() - t0).count();
  for (auto& t : senders) t.join();
  EXPECT_EQ(status["clients"], 1 + kReaders) << status.dump();
  EXPECT_EQ(status["disconnected"], kStuck) << status.dump();
  EXPECT_EQ(status["state"], "running");

  // What reached each stuck client before the daemon hung up: its socket buffer's worth.
  long delivered = 0;
  for (auto& c : stuck) {
    long lines = 0;
    while (c->next(std::chrono::seconds(2))) ++lines;
    EXPECT_TRUE(c->closed()) << "a stuck client was not disconnected";
    EXPECT_LT(lines, kRequests);
    delivered += lines;
  }
  // The others still get metrics.
  std::vector<long> before;
  for (const auto& r : readers) before.push_back(r->events);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  for (std::size_t i = 0; i < readers.size(); ++i)
    EXPECT_GT(readers[i]->events, before[i] + 2) << "subscriber " << i << " starved";
  const long rss_after = rss_kib(daemon.child.pid);
  std::printf(
      "stuck clients: %d of %d disconnected %.2f s after they began asking (%d requests each, "
      "none read; %ld lines had reached each one's socket, +256 queued); %d subscribers kept "
      "receiving; daemon RSS %ld -> %ld KiB\n",
      status["disconnected"].get<int>(), kStuck, dropped_after_s, kRequests, delivered / kStuck,
      kReaders, rss_before, rss_after);
  EXPECT_TRUE(rss_bound_holds(rss_after - rss_before, 16 * 1024)) << rss_after - rss_before;
  readers.clear();
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

class NoMethods : public daemon::RequestHandler {
 public:
  void on_request(const daemon::PeerCredentials&, const daemon::rpc::Request& request,
                  const daemon::Responder& respond) override {
    respond.error(daemon::rpc::make_error(daemon::rpc::Code::method_not_found, request.method));
  }
};

double thread_cpu_s() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) / 1e9;
}

// Bench-like: the issue's 32 subscribers + 8 that never read, on the daemon's ControlServer
// in-process. The io thread publishes a metrics event every millisecond (100 x the daemon's
// rate); its CPU time with the 40 clients, less the same ticks with none, is what fanning one
// event out costs. At the daemon's 10 events a second that is the share of the loop's thread
// time, i.e. of lockstep cycles, the clients take.
TEST(Load, BenchFanningMetricsOutTo32SubscribersAnd8StuckClients) {
  TempDir dir;
  asio::io_context io(1);
  NoMethods handler;
  daemon::ControlServerOptions o;
  o.hello = {{"daemon", "bench"}};
  // The stuck clients must outlast the burst, whose 2000 ticks of 1 ms took up to 19 s under a
  // sanitizer on a loaded machine (the default stuck_after is 10 s): dropping them when stuck is
  // Load.ClientsThatNeverRead...'s to check, this bench measures the fan-out.
  o.stuck_after = std::chrono::seconds(120);
  daemon::ControlServer server(io.get_executor(), handler, o);
  const std::string path = dir / "s.sock";
  server.listen(path, std::nullopt);
  server.start();
  std::thread io_thread([&io] {
    auto guard = asio::make_work_guard(io);
    io.run();
  });
  auto on_io = [&io](auto f) {
    std::packaged_task<decltype(f())()> task(std::move(f));
    auto result = task.get_future();
    asio::post(io, [&task] { task(); });
    return result.get();
  };
  // A daemon-sized metrics event (about 450 bytes).
  const json params = json::parse(
      R"({"seq":1,"run":"20261215T120000Z","t_s":12.34,"C":45.6,"D_a":1.234,"D_m":10.6,
          "E":0.25,"A_t":262144,"A_o":12000,"A_r":114000,"state":"running",
          "pose":{"x_m":0.3456,"y_m":0.1234,"theta_deg":90.12},"C_stale":false})");
  constexpr int kEvents = 2000;
  // `events` ticks of 1 ms on the io thread, publishing or not; its CPU time in seconds.
  auto ticks = [&](bool publish) {
    std::promise<double> done;
    asio::steady_timer timer(io);
    double cpu0 = 0;
    int n = 0;
    std::function<void(const boost::system::error_code&)> tick;
    tick = [&](const boost::system::error_code&) {
      if (n == 0) cpu0 = thread_cpu_s();
      if (n++ == kEvents) return done.set_value(thread_cpu_s() - cpu0);
      if (publish) server.publish(daemon::Topic::metrics, "metrics", params);
      timer.expires_after(std::chrono::milliseconds(1));
      timer.async_wait(tick);
    };
    asio::post(io, [&] { tick({}); });
    return done.get_future().get();
  };

  const double idle_s = ticks(false);
  std::vector<std::unique_ptr<Reader>> readers;
  std::vector<std::unique_ptr<RpcClient>> stuck;
  for (int i = 0; i < 32; ++i) readers.push_back(std::make_unique<Reader>(path));
  for (int i = 0; i < 8; ++i) stuck.push_back(stuck_client(path));
  for (int i = 0; i < 100 && on_io([&] { return server.stats().clients; }) < 40; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // subscribed
  const double loaded_s = ticks(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the readers catch up
  const auto stats = on_io([&] { return server.stats(); });
  long least = kEvents;
  for (const auto& r : readers) least = std::min<long>(least, r->events);
  const double per_event_us = (loaded_s - idle_s) / kEvents * 1e6;
  const double share_pct = per_event_us * 10 / 1e6 * 100;  // at 10 events a second
  std::printf(
      "bench fan-out: one metrics event to 32 subscribers + 8 stuck clients costs the io thread "
      "%.1f us of CPU; at the daemon's 10 events/s that is %.3f %% of its time (the lockstep "
      "cycle rate drop). Least events a subscriber got: %ld of %d; "
      "clients %zu, metrics dropped from the stuck clients' queues %llu, disconnected %llu\n",
      per_event_us, share_pct, least, kEvents, stats.clients,
      static_cast<unsigned long long>(stats.dropped),
      static_cast<unsigned long long>(stats.disconnected));
  EXPECT_LT(share_pct, 5.0);
  EXPECT_EQ(stats.clients, 40u);  // within stuck_after a stuck subscriber only loses old metrics
  EXPECT_GT(stats.dropped, 0u);   // ... once its bounded queue is full
  EXPECT_GT(least, kEvents / 2);
  readers.clear();
  stuck.clear();
  on_io([&] {
    server.stop();
    return 0;
  });
  io.stop();
  io_thread.join();
}

}  // namespace
}  // namespace coverd::testing
