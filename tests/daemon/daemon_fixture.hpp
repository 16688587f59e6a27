#pragma once
// Test helpers: temporary folders, configuration files, and coverd daemon / khepera-emu as
// child processes, each ready when its socket or its link is.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "daemon/rpc_client.hpp"
#include "support/process.hpp"

namespace coverd::testing {

namespace fs = std::filesystem;

inline const std::string kCoverd = COVERD_BINARY_DIR "/coverd";
inline const std::string kCoverctl = COVERD_BINARY_DIR "/coverctl";
inline const std::string kEmu = COVERD_BINARY_DIR "/khepera-emu";
inline const std::string kSmallWorld = COVERD_SOURCE_DIR "/tests/daemon/small-tray.json";

struct TempDir {
  // Short: a Unix socket path holds at most 107 bytes.
  fs::path path =
      fs::path("/tmp") / ("cvt-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  TempDir() {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
  static inline int counter = 0;
};

struct DaemonSetup {
  std::string device = "emulator";
  std::string clock = "lockstep";
  double speedup = 1.0;
  int dt_ms = 20;
  std::string world = kSmallWorld;
  std::string camera = "none";
  // Merged into the written configuration (RFC 7396 merge patch), e.g. {"serial": {...}}.
  nlohmann::json extra = nlohmann::json::object();
};

// Replay mode paced at 4 robot seconds per wall second: a run lasts long enough to act on
// while it goes.
inline DaemonSetup paced_setup(const std::string& camera = "none") {
  DaemonSetup s;
  s.clock = "realtime";
  s.speedup = 4.0;
  s.camera = camera;
  return s;
}

// Writes dir/coverd.json; the socket is dir/control.sock, the records dir/runs.
inline std::string write_config(const TempDir& dir, const DaemonSetup& s) {
  nlohmann::json config = {
      {"serial", {{"device", s.device}}},
      {"world", s.world},
      {"emulator", {{"clock", s.clock}, {"speedup", s.speedup}, {"dt_ms", s.dt_ms}}},
      {"camera", {{"source", s.camera}}},
      {"control", {{"socket", dir / "control.sock"}}},
      {"records", {{"dir", dir / "runs"}}}};
  config.merge_patch(s.extra);
  const std::string path = dir / "coverd.json";
  std::ofstream(path) << config.dump(2);
  return path;
}

// The daemon connects its robot link right after it starts: wait (up to `limit`) until it is
// up. Whether it came up.
inline bool wait_serial_up(RpcClient& client,
                           std::chrono::milliseconds limit = std::chrono::seconds(2)) {
  const auto end = std::chrono::steady_clock::now() + limit;
  for (;;) {
    if (client.call("status")["result"]["link"]["serial"]["state"] == "up") return true;
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// Starts a run; its id, or "" (a test failure naming the reply) when the start is refused.
inline std::string start_run(RpcClient& client, const nlohmann::json& params = nullptr) {
  const nlohmann::json started = client.call("start", params);
  const nlohmann::json run = started.is_object()
                                 ? started.value("/result/run"_json_pointer, nlohmann::json())
                                 : nlohmann::json();
  if (error_code(started) != 0 || !run.is_string()) {
    ADD_FAILURE() << "start refused: " << started.dump();
    return "";
  }
  return run.get<std::string>();
}

inline bool wait_for_socket(const std::string& path, std::chrono::milliseconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < end) {
    RpcClient probe;
    if (probe.connect(path)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

struct Daemon {
  Child child;
  std::string socket;
  bool running = false;

  // The daemon's temporary files (the built-in emulator's pty folder) go in the folder of its
  // configuration, unless `env` says otherwise: none is left in /tmp by a daemon a test killed.
  Daemon(const std::string& config, std::string socket_path,
         std::vector<std::pair<std::string, std::string>> env = {})
      : child(spawn({kCoverd, "daemon", "--config", config}, with_tmpdir(config, std::move(env)))),
        socket(std::move(socket_path)) {
    running = wait_for_socket(socket, std::chrono::seconds(10));
  }
  // Stopped as systemd stops it, so every test's daemon also goes through its shutdown (under
  // the sanitizers, the leak check with it).
  ~Daemon() {
    if (running) stop(SIGTERM);
  }
  static std::vector<std::pair<std::string, std::string>> with_tmpdir(
      const std::string& config, std::vector<std::pair<std::string, std::string>> env) {
    const bool set =
        std::any_of(env.begin(), env.end(), [](const auto& kv) { return kv.first == "TMPDIR"; });
    const fs::path folder = fs::path(config).parent_path();
    if (!set && !folder.empty()) env.emplace_back("TMPDIR", folder.string());
    return env;
  }
  int stop(int sig = SIGTERM, std::string* err = nullptr) {
    running = false;
    return child.finish(sig, nullptr, err);
  }
  // SIGTERM, as systemd stops the service: when it was sent, the exit code, the error output
  // and how long the exit took.
  struct Terminated {
    std::chrono::steady_clock::time_point at;
    int code = -1;
    std::string err;
    double exit_ms = 0.0;
  };
  Terminated terminate(int signal = SIGTERM) {
    Terminated t;
    t.at = std::chrono::steady_clock::now();
    t.code = stop(signal, &t.err);
    t.exit_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t.at).count();
    return t;
  }
};

// One daemon (replay mode, lockstep, the serial link up) shared by a suite's cases: a suite
// derives its fixture from this one and reaches the daemon through daemon_ and socket().
// How most daemon tests begin: a daemon of `setup` in a folder of its own, and a client once
// the robot link is up. A daemon that does not start is a test failure, and `ready` false for
// the test to stop at (ASSERT_TRUE(d.ready)).
struct RunningDaemon {
  TempDir dir;
  Daemon daemon;
  RpcClient client;
  bool ready = false;

  explicit RunningDaemon(const DaemonSetup& setup)
      : daemon(write_config(dir, setup), dir / "control.sock"),
        client(daemon.running ? RpcClient(daemon.socket) : RpcClient()) {
    if (!daemon.running) {
      ADD_FAILURE() << "the daemon did not start; its configuration is in " << dir.path;
      return;
    }
    wait_serial_up(client);
    ready = true;
  }
};

class SharedReplayDaemon : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { start_daemon(DaemonSetup{}); }
  // A suite that needs another set-up hides SetUpTestSuite with one that calls this.
  static void start_daemon(const DaemonSetup& setup) {
    dir_ = new TempDir;
    daemon_ = new Daemon(write_config(*dir_, setup), *dir_ / "control.sock");
    ASSERT_TRUE(daemon_->running);
    RpcClient c(daemon_->socket);
    wait_serial_up(c);
  }
  static void TearDownTestSuite() {
    delete daemon_;
    daemon_ = nullptr;
    delete dir_;
    dir_ = nullptr;
  }
  static std::string socket() { return daemon_->socket; }
  static inline TempDir* dir_ = nullptr;
  static inline Daemon* daemon_ = nullptr;
};

struct Emulator {
  Child child;
  std::string link;
  nlohmann::json ready;

  Emulator(const std::string& link_path, const std::vector<std::string>& args) : link(link_path) {
    std::vector<std::string> argv{kEmu, "--world", kSmallWorld, "--link", link};
    argv.insert(argv.end(), args.begin(), args.end());
    child = spawn(argv);
    const std::string line = child.first_line(std::chrono::seconds(10));
    if (!line.empty()) ready = nlohmann::json::parse(line);
  }
  ~Emulator() {
    if (child.pid > 0) child.finish(SIGTERM);
  }
};

// A khepera-emu on the realtime clock and a daemon on its line, the serial link up: how the
// tests that need the robot's own clock begin. `emu_args` are added to the emulator's, `extra`
// is merged into the daemon's configuration. Check emu.ready and daemon.running before use;
// emu_ready is when the emulator's clock started (its trace's t_s = 0, near enough).
struct RealtimeRobot {
  Emulator emu;
  std::chrono::steady_clock::time_point emu_ready;
  Daemon daemon;
  RpcClient client;

  RealtimeRobot(const TempDir& dir, std::vector<std::string> emu_args = {},
                const nlohmann::json& extra = nlohmann::json::object())
      : emu(dir / "khepera", with_realtime(std::move(emu_args))),
        emu_ready(std::chrono::steady_clock::now()),
        daemon(write_config(dir, setup(emu, extra)), dir / "control.sock"),
        client(daemon.socket) {
    if (daemon.running) wait_serial_up(client);
  }

 private:
  static std::vector<std::string> with_realtime(std::vector<std::string> args) {
    args.insert(args.begin(), {"--clock", "realtime"});
    return args;
  }
  static DaemonSetup setup(const Emulator& emu, const nlohmann::json& extra) {
    DaemonSetup s;
    s.device = emu.link;
    s.clock = "realtime";
    s.extra = extra;
    return s;
  }
};

// Every line of a JSON Lines file, parsed (throws on a line that does not parse).
inline std::vector<nlohmann::json> read_jsonl(const std::string& path) {
  std::vector<nlohmann::json> lines;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) lines.push_back(nlohmann::json::parse(line));
  return lines;
}

inline nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

}  // namespace coverd::testing
