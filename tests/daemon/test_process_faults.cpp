// The daemon's process ending under it (issue 6, "Process"): SIGTERM (and SIGHUP, SIGQUIT)
// during a run, and SIGKILL at random moments of many runs followed by a restart on the same
// records.

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <sstream>

#include "daemon/daemon_fixture.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The last time any wheel turned, from the encoder counts of a trace.
double last_motion_s(const std::vector<json>& trace) {
  double last = 0;
  for (std::size_t i = 1; i < trace.size(); ++i)
    if (trace[i]["left"] != trace[i - 1]["left"] || trace[i]["right"] != trace[i - 1]["right"])
      last = trace[i]["t_s"];
  return last;
}

TEST(ProcessFaults, SigtermMidRunStopsTheRobotWritesTheSummaryAndExitsZeroWithin2s) {
  TempDir dir;
  RealtimeRobot robot(dir, {"--trace", dir / "trace.jsonl"});
  auto& [emu, emu_start, daemon, client] = robot;
  ASSERT_TRUE(emu.ready.is_object()) << "khepera-emu did not start";
  ASSERT_TRUE(daemon.running);
  const json started = client.call("start", {{"name", "sigterm"}});
  ASSERT_EQ(error_code(started), 0) << started.dump();
  const std::string run = started["result"]["run"];
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // into the first strip

  const auto [t_term, code, err, exit_ms] = daemon.terminate();
  EXPECT_EQ(code, 0) << err;
  EXPECT_LT(exit_ms, 2000.0);

  const json summary = read_json(dir / "runs/" + run + "/summary.json");
  EXPECT_EQ(summary["state"], "stopped");
  EXPECT_NE(summary.value("reason", "").find("stopping"), std::string::npos) << summary.dump();
  EXPECT_EQ(summary["robot_stopped"], true);  // D,0,0 acknowledged by the robot
  EXPECT_GT(summary["D_a"].get<double>(), 0.0);
  EXPECT_FALSE(fs::exists(dir / "runs/" + run + "/summary.json.tmp"));
  const auto metrics = read_jsonl(dir / "runs/" + run + "/metrics.jsonl");
  ASSERT_FALSE(metrics.empty());
  EXPECT_EQ(metrics.back()["state"], "stopped");

  // The emulator's own trace: the wheels were turning before, and came to rest after.
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  emu.child.finish(SIGTERM);
  emu.child.pid = -1;
  const auto trace = read_jsonl(dir / "trace.jsonl");
  ASSERT_GT(trace.size(), 100u);
  const double term_s = std::chrono::duration<double>(t_term - emu_start).count();
  const double rest_s = last_motion_s(trace);
  EXPECT_GT(rest_s, term_s - 0.5) << "the robot should have been moving";
  // D,0,0 within the exit time, then braking at 0.2 m/s^2 from at most 72 mm/s: 0.36 s.
  EXPECT_LT(rest_s - term_s, exit_ms / 1000 + 0.36 + 0.1);
  EXPECT_LT(rest_s, trace.back()["t_s"].get<double>() - 0.2);  // at rest at the end
  std::printf("SIGTERM mid-run: exit code %d after %.0f ms; wheels at rest %.0f ms after it\n",
              code, exit_ms, (rest_s - term_s) * 1000);
}

// The terminal or the SSH session the daemon ran in goes away (SIGHUP), or a quit key
// (SIGQUIT): uncaught, either would kill it with the wheels turning.
TEST(ProcessFaults, SighupAndSigquitMidRunStopTheRobotLikeSigterm) {
  for (const int signal : {SIGHUP, SIGQUIT}) {
    TempDir dir;
    RealtimeRobot robot(dir);
    auto& [emu, emu_start, daemon, client] = robot;
    ASSERT_TRUE(emu.ready.is_object()) << "khepera-emu did not start";
    ASSERT_TRUE(daemon.running);
    const std::string run = start_run(client);
    ASSERT_FALSE(run.empty());
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    const auto [t_term, code, err, exit_ms] = daemon.terminate(signal);
    EXPECT_EQ(code, 0) << "signal " << signal << ": " << err;
    EXPECT_LT(exit_ms, 2000.0);
    const json summary = read_json(dir / "runs/" + run + "/summary.json");
    EXPECT_EQ(summary["state"], "stopped") << summary.dump();
    EXPECT_EQ(summary["robot_stopped"], true) << summary.dump();
  }
}

TEST(ProcessFaults, SigtermWithTheRobotUnpluggedStillExitsZeroWithin2s) {
  TempDir dir;
  RealtimeRobot robot(dir);
  auto& [emu, emu_start, daemon, client] = robot;
  ASSERT_TRUE(emu.ready.is_object());
  ASSERT_TRUE(daemon.running);
  const std::string run = start_run(client);
  ASSERT_FALSE(run.empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  emu.child.finish(SIGKILL);  // the cable is pulled: the daemon retries the link
  emu.child.pid = -1;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  const auto [t_term, code, err, exit_ms] = daemon.terminate();
  EXPECT_EQ(code, 0) << err;
  EXPECT_LT(exit_ms, 2000.0);
  const json summary = read_json(dir / "runs/" + run + "/summary.json");
  EXPECT_NE(summary["state"], "running") << summary.dump();
  EXPECT_TRUE(summary.contains("reason"));
  std::printf("SIGTERM with the link down: exit code %d after %.0f ms, run %s\n", code, exit_ms,
              summary.value("state", "?").c_str());
}

// What a killed daemon left on disk, per record folder.
struct Snapshot {
  std::string summary;  // "" when there is none
  std::string state;    // "" when there is no readable summary
  bool tmp = false;     // summary.json.tmp: killed while writing a summary
  bool torn = false;    // a JSON Lines file ends in a partial line
};

std::map<std::string, Snapshot> snapshot(const fs::path& runs) {
  std::map<std::string, Snapshot> out;
  if (!fs::is_directory(runs)) return out;
  for (const auto& entry : fs::directory_iterator(runs)) {
    Snapshot s;
    s.summary = slurp(entry.path() / "summary.json");
    try {
      s.state = json::parse(s.summary).value("state", "");
    } catch (const json::exception&) {
    }
    s.tmp = fs::exists(entry.path() / "summary.json.tmp");
    for (const char* file : {"metrics.jsonl", "odometry.jsonl", "trace.jsonl"}) {
      const std::string text = slurp(entry.path() / file);
      if (!text.empty() && text.back() != '\n') s.torn = true;
    }
    out[entry.path().filename().string()] = s;
  }
  return out;
}

TEST(ProcessFaults, TwentyRunsKilledAtRandomMomentsLeaveEveryRecordReadable) {
  TempDir dir;
  DaemonSetup setup;  // built-in emulator, lockstep, the small tray, no camera
  setup.dt_ms = 40;   // the same run in half the cycles: about 800
  const std::string config = write_config(dir, setup);
  const fs::path runs_dir = dir.path / "runs";
  const auto t_test = Clock::now();

  double run_ms = 0;  // how long a whole run takes here, so that kills spread over its phases
  double run_s = 0;   // ... in robot time
  std::mt19937 random(20261215);
  std::map<std::string, std::string> finished;  // run -> summary.json, never to change again
  int interrupted = 0, killed_finished = 0, hit_tmp = 0, hit_torn = 0, no_summary = 0;
  constexpr int kKills = 20;
  for (int i = 0; i <= kKills; ++i) {
    // What the last kill left, then a start on the same records.
    const auto before = snapshot(runs_dir);
    for (const auto& [id, s] : before) {
      hit_tmp += s.tmp;
      hit_torn += s.torn;
      no_summary += s.state.empty();
    }
    Daemon daemon(config, dir / "control.sock");
    ASSERT_TRUE(daemon.running) << "restart " << i;
    RpcClient client(daemon.socket);
    const json listed = client.call("runs")["result"]["runs"];
    ASSERT_EQ(listed.size(), before.size()) << "restart " << i;
    for (const auto& r : listed) {
      const std::string id = r["run"];
      ASSERT_TRUE(before.count(id)) << id;
      const Snapshot& was = before.at(id);
      const fs::path folder = runs_dir / id;
      EXPECT_FALSE(fs::exists(folder / "summary.json.tmp")) << id;
      for (const char* file : {"metrics.jsonl", "odometry.jsonl", "trace.jsonl"})
        EXPECT_NO_THROW(read_jsonl((folder / file).string())) << id << "/" << file;
      const json summary = read_json((folder / "summary.json").string());
      if (was.state == "running" || was.state.empty()) {
        EXPECT_EQ(summary["state"], "interrupted") << id;
        EXPECT_EQ(r["state"], "interrupted") << id;
        ++interrupted;
        finished[id] = slurp(folder / "summary.json");
      } else if (!finished.count(id)) {
        EXPECT_NE(summary["state"], "interrupted") << id;
        ++killed_finished;
        finished[id] = was.summary;
      }
      EXPECT_EQ(slurp(folder / "summary.json"), finished[id]) << id << " changed";
    }
    if (i == kKills) break;

    wait_serial_up(client);
    if (i == 0) {  // a whole run first, to time it; it must stay untouched by all that follows
      client.call("subscribe", {{"topics", {"run"}}});
      const auto t0 = Clock::now();
      ASSERT_EQ(error_code(client.call("start")), 0);
      std::optional<json> end;
      while (!end) {
        auto e = client.next_event("run", std::chrono::seconds(30));
        ASSERT_TRUE(e) << "the first run did not end";
        if ((*e)["params"]["state"] != "started") end = e;
      }
      run_ms = ms_since(t0);
      ASSERT_EQ((*end)["params"]["state"], "finished");
      run_s = client.call("runs")["result"]["runs"][0]["t_s"].get<double>();
    }

    // A run, killed at a moment drawn from one of its phases in turn.
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const double u = unit(random);
    double delay_ms = 0;
    switch (i % 4) {
      case 0:  // right after the start: the folder, the first summary, the first lines
        delay_ms = u * 20;
        break;
      case 1:  // mid-run: 20 to 80 % of the run's robot time (below)
        break;
      case 2:  // near the end
        delay_ms = run_ms * (0.85 + 0.15 * u);
        break;
      default:  // around the end: the last metrics line, summary.json, or just after
        delay_ms = run_ms * (0.97 + 0.06 * u);
        break;
    }
    const json started = client.call("start", {{"name", "kill " + std::to_string(i)}});
    ASSERT_EQ(error_code(started), 0) << started.dump();
    if (i % 4 == 1) {
      // Mid-run by the run's own clock: wall time on a loaded machine runs faster or slower
      // than the calibration run did, and a kill timed by it may come after the end.
      const double at_s = run_s * (0.2 + 0.6 * u);
      for (int poll = 0; poll < 20000; ++poll) {
        const json r = client.call("status")["result"];
        if (!r["run"].is_string() || (r["t_s"].is_number() && r["t_s"].get<double>() >= at_s))
          break;
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    } else {
      std::this_thread::sleep_for(std::chrono::microseconds(static_cast<long>(delay_ms * 1000)));
    }
    daemon.stop(SIGKILL);
  }
  const double total_s = std::chrono::duration<double>(Clock::now() - t_test).count();
  std::printf(
      "SIGKILL x%d: %zu records, all readable; %d marked interrupted, %d had finished and were "
      "left untouched (+1 calibration run); kills left %d summary temporaries, %d torn lines, "
      "%d folders without a summary; a run takes %.0f ms; %.1f s in all\n",
      kKills, finished.size(), interrupted, killed_finished - 1, hit_tmp, hit_torn, no_summary,
      run_ms, total_s);
  EXPECT_EQ(finished.size(), static_cast<std::size_t>(kKills + 1));
  EXPECT_GE(interrupted, kKills / 2);  // those right after the start and mid-run at least
}

}  // namespace
}  // namespace coverd::testing
