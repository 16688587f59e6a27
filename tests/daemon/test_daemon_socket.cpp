// The control socket of a running coverd daemon (PRODUCT.md, "Control socket"), coverctl's
// exit codes, the client cap, sd_notify and socket activation.

#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>

#include "daemon/daemon_fixture.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;

// One daemon (replay mode, lockstep) for the protocol cases.
class DaemonSocket : public SharedReplayDaemon {};

TEST_F(DaemonSocket, SaysHelloOnConnect) {
  RpcClient c(socket());
  const auto hello = c.next();
  ASSERT_TRUE(hello);
  EXPECT_EQ(*hello, json::parse(R"({"jsonrpc":"2.0","method":"hello","params":{"daemon":"coverd",
      "version":")" COVERD_VERSION R"(","proto":{"major":1,"minor":3}}})"));
}

TEST_F(DaemonSocket, StatusNamesTheStateAndTheLinks) {
  RpcClient c(socket());
  const json s = c.call("status")["result"];
  EXPECT_EQ(s["state"], "idle");
  EXPECT_TRUE(s["run"].is_null());
  EXPECT_EQ(s["link"]["serial"]["state"], "up");
  EXPECT_EQ(s["link"]["camera"]["state"], "none");
}

// Malformed requests, each with its code, are in test_hostile_input.cpp; these are the errors
// of well-formed requests that the daemon's state refuses.
TEST_F(DaemonSocket, StateErrorsCarryTheirCodeAndClass) {
  RpcClient c(socket());
  struct Case {
    std::string method;
    int code;
    std::string cls;
  };
  const std::vector<Case> cases = {
      {"stop", -32002, "no_run"},
      {"map", -32004, "device_unavailable"},
      {"reference", -32004, "device_unavailable"},
  };
  for (const auto& k : cases) {
    const json answer = c.call(k.method);
    EXPECT_EQ(answer["error"]["code"], k.code) << k.method;
    EXPECT_EQ(answer["error"]["data"]["class"], k.cls) << k.method;
    EXPECT_FALSE(answer["error"]["message"].get<std::string>().empty());
  }
  EXPECT_EQ(c.call("status")["result"]["state"], "idle");
}

TEST_F(DaemonSocket, AtMostMaxClientsTheDefault64) {
  std::vector<RpcClient> clients;
  // This fixture's own probes may still be closing: count from what status says.
  RpcClient first(socket());
  const int others = first.call("status")["result"]["clients"].get<int>() - 1;
  clients.push_back(std::move(first));
  for (int i = 1 + others; i < 64; ++i) {
    clients.emplace_back(socket());
    ASSERT_TRUE(clients.back().next_event("hello", std::chrono::seconds(5))) << i;
  }
  RpcClient extra(socket());
  const auto refusal = extra.next();
  ASSERT_TRUE(refusal);
  EXPECT_EQ((*refusal)["error"]["data"]["class"], "too_many_clients");
  // coverctl tells the user so, not that something other than coverd holds the socket.
  const auto ctl = run({kCoverctl, "--socket", socket(), "status"});
  EXPECT_EQ(ctl.code, 3);
  EXPECT_NE(ctl.err.find("refused the connection: too many clients"), std::string::npos) << ctl.err;
  clients.pop_back();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  RpcClient later(socket());
  EXPECT_TRUE(later.next_event("hello", std::chrono::seconds(5)));
  // Leave the daemon as found: the next test's clients must not meet a full house.
  clients.clear();
  for (int i = 0; i < 100 && later.call("status")["result"]["clients"] != 1; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(later.call("status")["result"]["clients"], 1);
}

TEST_F(DaemonSocket, StartWhileRunningIsRefusedAndRunsAreListed) {
  RpcClient c(socket());
  c.call("subscribe", {{"topics", {"run"}}});
  const json started = c.call("start", {{"name", "first"}});
  ASSERT_EQ(error_code(started), 0) << started.dump();
  const json again = c.call("start");
  // A lockstep run of the small tray lasts a fraction of a second: either still active
  // (-32001) or already finished (then this start worked and is stopped below).
  if (error_code(again) != 0) {
    EXPECT_EQ(error_code(again), -32001);
    EXPECT_EQ(again["error"]["data"]["class"], "run_active");
  }
  for (int ended = 0; ended < (error_code(again) == 0 ? 2 : 1);) {
    auto e = c.next_event("run", std::chrono::seconds(30));
    ASSERT_TRUE(e);
    if ((*e)["params"]["state"] != "started") ++ended;
  }
  const json runs = c.call("runs")["result"]["runs"];
  ASSERT_GE(runs.size(), 1u);
  EXPECT_EQ(runs[0]["name"], "first");
  EXPECT_EQ(runs[0]["state"], "finished");
}

TEST_F(DaemonSocket, SubscribeAndUnsubscribe) {
  RpcClient c(socket());
  const json sub = c.call("subscribe", {{"topics", {"metrics", "link"}}, {"interval_ms", 500}});
  EXPECT_EQ(sub["result"]["topics"], json({"metrics", "link"}));
  EXPECT_EQ(sub["result"]["interval_ms"], 500);
  EXPECT_EQ(c.call("unsubscribe", {{"topics", {"metrics"}}})["result"]["topics"], json({"link"}));
  EXPECT_EQ(c.call("unsubscribe")["result"]["topics"], json::array());
  EXPECT_EQ(error_code(c.call("subscribe", {{"interval_ms", -1}})), -32602);
}

// Peer access, the socket's mode and the absence of TCP/UDP sockets: test_access.cpp.

TEST_F(DaemonSocket, CoverctlExitCodes) {
  const std::string s = socket();
  auto r = run({kCoverctl, "--socket", s, "status"});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("idle"), std::string::npos) << r.out;
  r = run({kCoverctl, "--socket", s, "status", "--json"});
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(json::parse(r.out)["state"], "idle");
  r = run({kCoverctl, "--socket", s, "stop"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no run is active"), std::string::npos) << r.err;
  r = run({kCoverctl, "--socket", s, "map", "--out", *dir_ / "map.png"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("camera"), std::string::npos) << r.err;
  r = run({kCoverctl, "--socket", s, "map"});
  EXPECT_EQ(r.code, 2);
  r = run({kCoverctl, "--socket", s, "frobnicate"});
  EXPECT_EQ(r.code, 2);
  r = run({kCoverctl});
  EXPECT_EQ(r.code, 2);
  // An option without its value is named as such, not as an unknown option.
  r = run({kCoverctl, "--socket"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--socket needs a PATH"), std::string::npos) << r.err;
  r = run({kCoverctl, "--socket", s, "start", "--name"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--name needs a value"), std::string::npos) << r.err;
  r = run({kCoverctl, "--socket", *dir_ / "nothing.sock", "status"});
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("not running"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("there is no " + (*dir_ / "nothing.sock")), std::string::npos) << r.err;
  // A path that is no socket at all (a mistyped --socket) is named as such.
  r = run({kCoverctl, "--socket", dir_->path.string(), "status"});
  EXPECT_EQ(r.code, 3);
  EXPECT_NE(r.err.find("is not a socket"), std::string::npos) << r.err;
  // tail first: the lockstep run may end before a tail started after it would subscribe, and
  // tail then waits for the next run. It says so on stderr once it has subscribed.
  Child tail = spawn({kCoverctl, "--socket", s, "tail", "--json"});
  std::string waiting;
  for (int i = 0; i < 200 && waiting.find("waiting for one") == std::string::npos; ++i) {
    pollfd p{tail.err_fd, POLLIN, 0};
    char buf[256];
    if (::poll(&p, 1, 50) > 0) {
      const ssize_t n = ::read(tail.err_fd, buf, sizeof buf);
      if (n <= 0) break;
      waiting.append(buf, static_cast<std::size_t>(n));
    }
  }
  EXPECT_NE(waiting.find("no run is active; waiting for one"), std::string::npos) << waiting;
  r = run({kCoverctl, "--socket", s, "start", "--name", "by coverctl"});
  EXPECT_EQ(r.code, 0) << r.err;
  // The run's id alone, for a script's id=$(coverctl start).
  ASSERT_FALSE(r.out.empty());
  const std::string id = r.out.substr(0, r.out.size() - 1);
  EXPECT_EQ(r.out, id + "\n");
  EXPECT_EQ(id.find_first_of(" \t"), std::string::npos) << r.out;
  std::string tail_out;
  EXPECT_EQ(tail.finish(0, &tail_out), 0);  // the run ends by itself
  EXPECT_NE(tail_out.find("\"finished\""), std::string::npos) << tail_out;
  r = run({kCoverctl, "--socket", s, "runs"});
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("by coverctl"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(id), std::string::npos) << r.out;
  r = run({kCoverctl, "--help"});
  EXPECT_EQ(r.code, 0);
  // --version before a command or after it, as --help.
  const std::string version = run({kCoverctl, "--version"}).out;
  EXPECT_EQ(version.rfind("coverctl ", 0), 0u) << version;
  for (const char* command : {"status", "start", "stop", "tail", "map", "runs", "dashboard"}) {
    r = run({kCoverctl, "--socket", s, command, "--version"});
    EXPECT_EQ(r.code, 0) << command << ": " << r.err;
    EXPECT_EQ(r.out, version) << command;
  }
}

TEST(DaemonCli, ASimCameraWithoutTheBuiltInEmulatorLeavesCAbsent) {
  TempDir dir;
  DaemonSetup setup;
  setup.camera = "sim";                // rendered from the built-in emulator's truth...
  setup.device = dir / "no-such-tty";  // ...which a tty device does not have
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient c(daemon.socket);
  const json camera = c.call("status")["result"]["link"]["camera"];
  EXPECT_EQ(camera["state"], "down");
  EXPECT_NE(camera["message"].get<std::string>().find("emulator"), std::string::npos)
      << camera.dump();
  EXPECT_EQ(error_code(c.call("map")), -32004);
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

TEST(DaemonCli, CheckConfigExitsZeroOrTwo) {
  TempDir dir;
  auto r = run({kCoverd, "daemon", "--check-config", write_config(dir, DaemonSetup{})});
  EXPECT_EQ(r.code, 0) << r.err;
  std::ofstream(dir / "bad.json") << R"({"serial": {"baud": 1234}})";
  r = run({kCoverd, "daemon", "--check-config", dir / "bad.json"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("serial.baud"), std::string::npos) << r.err;
  std::ofstream(dir / "unknown.json") << R"({"serial": {"speed": 1}})";
  r = run({kCoverd, "daemon", "--check-config", dir / "unknown.json"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("serial.speed"), std::string::npos) << r.err;
  // A world file that cannot be read is named with the key that points at it.
  DaemonSetup missing_world;
  missing_world.world = dir / "no-such-world.json";
  r = run({kCoverd, "daemon", "--check-config", write_config(dir, missing_world)});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("coverd.json: world: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no-such-world.json"), std::string::npos) << r.err;
  std::ofstream(dir / "slow.json") << R"({"serial": {"backoff_max_ms": 3600000}})";
  r = run({kCoverd, "daemon", "--check-config", dir / "slow.json"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("serial.backoff_max_ms"), std::string::npos) << r.err;
  // A real tty with an emulator's clock, or the rendered camera: valid, with a warning each.
  DaemonSetup real;
  real.device = "/dev/null";  // no pty: a real robot, as far as the check can tell
  real.clock = "lockstep";
  real.camera = "sim";
  r = run({kCoverd, "daemon", "--check-config", write_config(dir, real)});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("warning: emulator.clock and emulator.speedup"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("C is not measured"), std::string::npos) << r.err;
  // A robot or a camera that is not there (yet, or a typing slip): valid, and said.
  DaemonSetup absent;
  absent.device = dir / "ttyUSB9";
  absent.camera = "file:" + (dir / "run.avi");
  absent.extra = {{"camera", {{"corners", {{0, 0}, {639, 0}, {639, 479}, {0, 479}}}}}};
  r = run({kCoverd, "daemon", "--check-config", write_config(dir, absent)});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("serial.device: there is no " + (dir / "ttyUSB9")), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("camera.source: there is no " + (dir / "run.avi")), std::string::npos)
      << r.err;
  // An HTTP token in a file every local user may read: valid, and said; not once it is not.
  DaemonSetup token;
  token.extra = {{"http", {{"listen", "127.0.0.1:0"}, {"token", "abcdefghijklmnopqrst"}}}};
  const std::string token_config = write_config(dir, token);
  fs::permissions(token_config, fs::perms(0644));
  r = run({kCoverd, "daemon", "--check-config", token_config});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("http.token: " + token_config + " is readable by every local user"),
            std::string::npos)
      << r.err;
  fs::permissions(token_config, fs::perms(0640));
  r = run({kCoverd, "daemon", "--check-config", token_config});
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("http.token"), std::string::npos) << r.err;
  r = run({kCoverd, "daemon"});
  EXPECT_EQ(r.code, 2);
}

// A tail whose daemon goes away (killed, or restarted by systemd) has lost it: exit 3, as for a
// daemon it cannot reach, not 1, which means the daemon answered an error.
TEST(DaemonCli, ATailWhoseDaemonGoesAwayExitsThree) {
  RunningDaemon d(paced_setup());  // a run of some seconds
  ASSERT_TRUE(d.ready);
  ASSERT_FALSE(start_run(d.client).empty());
  Child tail = spawn({kCoverctl, "--socket", d.daemon.socket, "tail"});
  ASSERT_FALSE(tail.first_line(std::chrono::seconds(10)).empty()) << "tail printed nothing";
  d.daemon.stop(SIGKILL);
  std::string err;
  EXPECT_EQ(tail.finish(0, nullptr, &err), 3) << err;
  EXPECT_NE(err.find("lost the connection to the daemon"), std::string::npos) << err;
}

// A datagram socket standing in for systemd's notify socket.
struct NotifySocket {
  int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  std::string path;
  explicit NotifySocket(std::string p) : path(std::move(p)) {
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
    ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  }
  ~NotifySocket() { ::close(fd); }
  // Messages until one contains `want` (or the timeout); all of them, in order.
  std::vector<std::string> until(const std::string& want, std::chrono::milliseconds timeout) {
    std::vector<std::string> got;
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) continue;
      got.emplace_back(buf, static_cast<std::size_t>(n));
      if (got.back().find(want) != std::string::npos) break;
    }
    return got;
  }
};

bool any_contains(const std::vector<std::string>& messages, const std::string& text) {
  for (const auto& m : messages)
    if (m.find(text) != std::string::npos) return true;
  return false;
}

TEST(DaemonSystemd, SocketActivationAndNotifications) {
  const std::string activate = "/usr/bin/systemd-socket-activate";
  if (::access(activate.c_str(), X_OK) != 0) GTEST_SKIP() << "systemd-socket-activate is absent";
  TempDir dir;
  NotifySocket notify(dir / "notify");
  const std::string config = write_config(dir, DaemonSetup{});
  const std::string sock = dir / "activated.sock";
  Child child = spawn({activate, "-l", sock, "-E", "NOTIFY_SOCKET", "-E", "WATCHDOG_USEC", kCoverd,
                       "daemon", "--config", config},
                      {{"NOTIFY_SOCKET", notify.path}, {"WATCHDOG_USEC", "200000"}});
  // The activator starts the daemon at the first connection, handing over its socket.
  ASSERT_TRUE(wait_for_socket(sock, std::chrono::seconds(10)));
  RpcClient c(sock);
  const auto hello = c.next_event("hello", std::chrono::seconds(10));
  ASSERT_TRUE(hello);
  EXPECT_FALSE(fs::exists(dir / "control.sock"));  // the configured path was not bound
  auto messages = notify.until("READY=1", std::chrono::seconds(5));
  EXPECT_TRUE(any_contains(messages, "READY=1"));
  auto more = notify.until("WATCHDOG=1", std::chrono::seconds(3));
  EXPECT_TRUE(any_contains(more, "WATCHDOG=1"));
  EXPECT_EQ(c.call("status")["result"]["state"], "idle");
  std::string err;
  ::kill(child.pid, SIGTERM);
  auto last = notify.until("STOPPING=1", std::chrono::seconds(5));
  EXPECT_TRUE(any_contains(last, "STOPPING=1"));
  EXPECT_EQ(child.finish(0, nullptr, &err), 0) << err;
  messages.insert(messages.end(), more.begin(), more.end());
  EXPECT_TRUE(any_contains(messages, "STATUS=idle"));
}

// A lost robot link waits out its reconnect backoff (here 4 s, longer than the watchdog's 0.2 s)
// with the control loop still turning: systemd's watchdog is fed all along, and does not end a
// daemon that is only waiting for its robot.
TEST(DaemonSystemd, TheWatchdogIsFedWhileTheLinkWaitsOutABackoff) {
  TempDir dir;
  NotifySocket notify(dir / "notify");
  DaemonSetup setup;
  setup.device = dir / "no-such-tty";
  setup.extra = {{"serial", {{"backoff_min_ms", 4000}, {"backoff_max_ms", 4000}}}};
  Daemon daemon(write_config(dir, setup), dir / "control.sock",
                {{"NOTIFY_SOCKET", notify.path}, {"WATCHDOG_USEC", "200000"}});
  ASSERT_TRUE(daemon.running);
  ASSERT_TRUE(any_contains(notify.until("READY=1", std::chrono::seconds(5)), "READY=1"));
  const auto messages = notify.until("no such message", std::chrono::seconds(2));
  const auto pings = std::count_if(messages.begin(), messages.end(), [](const std::string& m) {
    return m.find("WATCHDOG=1") != std::string::npos;
  });
  EXPECT_GE(pings, 4) << "the loop turns every 0.2 s: some ten pings expected over 2 s";
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

}  // namespace
}  // namespace coverd::testing
