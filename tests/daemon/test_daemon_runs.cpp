// coverd daemon as a lab meets it: a separate khepera-emu on a pty, the daemon on its link, a
// client on the control socket. Whole runs, stops, a killed daemon and its records.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <set>
#include <vector>

#include "daemon/daemon_fixture.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

TEST(DaemonRun, AWholeRunFromStartToFinishedStreamsMetrics) {
  TempDir dir;
  Emulator emu(dir / "khepera",
               {"--clock", "lockstep", "--dt-ms", "20", "--trace", dir / "trace.jsonl"});
  ASSERT_TRUE(emu.ready.is_object()) << "khepera-emu did not start";
  DaemonSetup setup;
  setup.device = emu.link;
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);

  RpcClient client(daemon.socket);
  ASSERT_TRUE(client.next_event("hello", std::chrono::seconds(5)));
  ASSERT_EQ(error_code(client.call("subscribe", {{"topics", {"metrics", "run"}}})), 0);
  // The link comes up right after the daemon starts; wait for it.
  wait_serial_up(client);
  const auto t0 = Clock::now();
  const json started = client.call("start", {{"name", "whole run"}});
  ASSERT_EQ(error_code(started), 0) << started.dump();
  const std::string run = started["result"]["run"];

  std::vector<json> metrics;
  std::optional<json> end;
  std::uint64_t last_seq = 0;
  while (!end && Clock::now() - t0 < std::chrono::seconds(60)) {
    auto m = client.next(std::chrono::seconds(10));
    ASSERT_TRUE(m) << "the event stream stalled";
    if (!m->contains("method")) continue;
    const json& p = (*m)["params"];
    ASSERT_TRUE(p.contains("seq"));
    EXPECT_GT(p["seq"].get<std::uint64_t>(), last_seq);
    last_seq = p["seq"];
    if ((*m)["method"] == "metrics") metrics.push_back(p);
    if ((*m)["method"] == "run" && p["state"] != "started") end = p;
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_TRUE(end) << "the run did not end within 60 s";
  EXPECT_EQ((*end)["state"], "finished") << end->dump();
  EXPECT_EQ((*end)["run"], run);
  ASSERT_GE(metrics.size(), 2u);
  for (const char* key :
       {"seq", "run", "t_s", "C", "D_a", "D_m", "E", "A_t", "A_o", "A_r", "pose", "state"})
    EXPECT_TRUE(metrics.front().contains(key)) << key;
  EXPECT_TRUE(metrics.front()["C"].is_null());  // no camera
  EXPECT_TRUE(metrics.front()["E"].is_null());
  EXPECT_EQ(metrics.back()["state"], "finished");
  const double d_a = metrics.back()["D_a"];
  EXPECT_GT(d_a, 0.4);
  EXPECT_NEAR(metrics.back()["D_m"].get<double>(), 0.04 / 0.053, 0.01);
  std::printf("whole run: %.1f s of robot time in %.2f s of wall time, D_a %.3f m, %zu metrics\n",
              metrics.back()["t_s"].get<double>(), wall_s, d_a, metrics.size());

  const json summary = read_json(dir / "runs/" + run + "/summary.json");
  EXPECT_EQ(summary["state"], "finished");
  EXPECT_EQ(summary["name"], "whole run");
  EXPECT_TRUE(summary["C"].is_null());
  EXPECT_NEAR(summary["D_a"].get<double>(), d_a, 1e-9);
  EXPECT_EQ(summary["robot_stopped"], true);
  EXPECT_GE(read_jsonl(dir / "runs/" + run + "/metrics.jsonl").size(), metrics.size() - 1);
  EXPECT_GT(read_jsonl(dir / "runs/" + run + "/odometry.jsonl").size(), 500u);
  EXPECT_FALSE(fs::exists(dir / "runs/" + run + "/trace.jsonl"));  // not replay mode

  const json runs = client.call("runs");
  ASSERT_EQ(runs["result"]["runs"].size(), 1u);
  EXPECT_EQ(runs["result"]["runs"][0]["run"], run);
  std::string err;
  EXPECT_EQ(daemon.stop(SIGTERM, &err), 0) << err;
}

// A real robot (here an emulator on its own pty) with neither a camera nor a world file for its
// tray: no figure tells the floor's area, so D_m and E are null, not the built-in paper tray's.
TEST(DaemonRun, WithoutACameraOrAWorldARealRobotsRunHasNoDm) {
  TempDir dir;
  Emulator emu(dir / "khepera", {"--clock", "lockstep", "--dt-ms", "20"});
  ASSERT_TRUE(emu.ready.is_object()) << "khepera-emu did not start";
  DaemonSetup setup;
  setup.device = emu.link;
  setup.world = "";
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  ASSERT_EQ(error_code(client.call("subscribe", {{"topics", {"metrics", "run"}}})), 0);
  const std::string run = start_run(client);
  ASSERT_FALSE(run.empty());
  // Five metrics events, or as many as the run has: on an idle machine the lockstep run over
  // the small tray may end first.
  int seen = 0;
  bool ended = false;
  while (seen < 5 && !ended) {
    auto m = client.next(std::chrono::seconds(10));
    ASSERT_TRUE(m) << "no event";
    if (!m->contains("method")) continue;
    const json& p = (*m)["params"];
    if (p["run"] != run) continue;
    if ((*m)["method"] == "run") {
      ended = p["state"] != "started";
      continue;
    }
    EXPECT_TRUE(p["D_m"].is_null()) << p.dump();
    EXPECT_TRUE(p["E"].is_null()) << p.dump();
    EXPECT_GE(p["D_a"].get<double>(), 0.0);
    ++seen;
  }
  EXPECT_GT(seen, 0);
  // The run may end between its fifth metrics event and the stop: "no run", then its end event.
  if (!ended) {
    const int code = error_code(client.call("stop"));
    ASSERT_TRUE(code == 0 || code == -32002) << code;
    while (code != 0 && !ended) {
      auto e = client.next_event("run", std::chrono::seconds(10));
      ASSERT_TRUE(e) << "the run neither stopped nor ended";
      ended = (*e)["params"]["run"] == run && (*e)["params"]["state"] != "started";
    }
  }
  EXPECT_TRUE(read_json(dir / "runs/" + run + "/summary.json")["D_m"].is_null());
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

// A client started with the daemon (a script, a unit ordered after it) starts a run at once:
// the start waits for the link's first connection attempt instead of failing while it goes.
TEST(DaemonRun, AStartRightAfterTheDaemonStartsWaitsForTheFirstConnection) {
  TempDir dir;
  Daemon daemon(write_config(dir, paced_setup()), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  const json started = client.call("start");  // no wait_serial_up
  EXPECT_EQ(error_code(started), 0) << started.dump();
  EXPECT_EQ(error_code(client.call("stop")), 0);
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

// One whose first attempt fails is told why at once, not to try again later.
TEST(DaemonRun, AStartWhileTheFirstConnectionFailsSaysWhy) {
  TempDir dir;
  DaemonSetup setup;
  setup.device = dir / "no-such-tty";
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  const json started = client.call("start");
  ASSERT_NE(error_code(started), 0) << started.dump();
  const std::string message = started["error"]["message"];
  EXPECT_NE(message.find("no-such-tty"), std::string::npos) << message;
  EXPECT_EQ(message.find("still connecting"), std::string::npos) << message;
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

TEST(DaemonRun, StopMidRunCommandsTheRobotToRestAtOnce) {
  TempDir dir;
  RealtimeRobot robot(dir, {"--trace", dir / "trace.jsonl"});
  auto& [emu, emu_start, daemon, client] = robot;
  ASSERT_TRUE(emu.ready.is_object());
  ASSERT_TRUE(daemon.running);
  const json started = client.call("start");
  ASSERT_EQ(error_code(started), 0) << started.dump();
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // turned, into the first strip

  const auto t_stop = Clock::now();
  const json stopped = client.call("stop");
  const double answer_ms = std::chrono::duration<double, std::milli>(Clock::now() - t_stop).count();
  ASSERT_EQ(error_code(stopped), 0) << stopped.dump();
  EXPECT_EQ(stopped["result"]["state"], "stopped");
  // The answer comes once D,0,0 was acknowledged: an upper bound on the command's latency.
  EXPECT_LT(answer_ms, 200.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));  // the wheels decelerate
  emu.child.finish(SIGTERM);
  emu.child.pid = -1;

  const auto trace = read_jsonl(dir / "trace.jsonl");
  ASSERT_GT(trace.size(), 100u);
  const double stop_s = std::chrono::duration<double>(t_stop - emu_start).count();
  // The last time a wheel turned, from the encoder counts.
  double last_motion_s = 0;
  double pulses_before = 0;
  for (std::size_t i = 1; i < trace.size(); ++i) {
    const double d =
        std::abs(trace[i]["left"].get<double>() - trace[i - 1]["left"].get<double>()) +
        std::abs(trace[i]["right"].get<double>() - trace[i - 1]["right"].get<double>());
    if (d > 0) last_motion_s = trace[i]["t_s"];
    if (trace[i]["t_s"].get<double>() < stop_s) pulses_before += d;
  }
  EXPECT_GT(pulses_before, 500) << "the robot should have been moving";
  // The command within 200 ms, then braking at 0.2 m/s^2 from at most 72 mm/s: 0.36 s.
  const double rest_after_s = last_motion_s - stop_s;
  EXPECT_LT(rest_after_s, 0.2 + 0.36 + 0.05);
  EXPECT_LT(last_motion_s, trace.back()["t_s"].get<double>() - 0.1);  // at rest at the end
  std::printf(
      "stop: answered (D,0,0 acknowledged) after %.1f ms; wheels at rest %.0f ms after "
      "the request\n",
      answer_ms, rest_after_s * 1000);
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

TEST(DaemonRun, SigtermMidRunStopsTheRobotAndWritesTheSummary) {
  DaemonSetup setup;
  setup.clock = "realtime";
  RunningDaemon d(setup);
  ASSERT_TRUE(d.ready);
  const std::string run = start_run(d.client);
  ASSERT_FALSE(run.empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const auto stopped = d.daemon.terminate();
  EXPECT_EQ(stopped.code, 0) << stopped.err;
  const double exit_ms = stopped.exit_ms;
  EXPECT_LT(exit_ms, 2000.0);
  const json summary = read_json(d.dir / "runs/" + run + "/summary.json");
  EXPECT_EQ(summary["state"], "stopped");
  EXPECT_EQ(summary["robot_stopped"], true);
  // Replay mode: the true pose is recorded too, and the last ones are at rest.
  const auto trace = read_jsonl(d.dir / "runs/" + run + "/trace.jsonl");
  ASSERT_GT(trace.size(), 5u);
  std::printf("SIGTERM: exit after %.0f ms\n", exit_ms);
}

// Replay mode puts the emulated robot back at the world's start for every run, as a hand puts the
// real one back: left where the last run stopped, it started the next run there while the
// odometry started at the world's start pose, and every figure of that run was off.
TEST(DaemonRun, EveryReplayRunStartsWhereTheWorldPutsTheRobot) {
  const DaemonSetup setup = paced_setup();
  RunningDaemon d(setup);
  ASSERT_TRUE(d.ready);
  ASSERT_EQ(error_code(d.client.call("subscribe", {{"topics", {"run"}}})), 0);
  std::vector<std::vector<json>> traces;
  std::vector<std::string> ids;
  for (int k = 0; k < 2; ++k) {
    const std::string run = start_run(d.client);
    ids.push_back(run);
    ASSERT_FALSE(run.empty());
    std::this_thread::sleep_for(std::chrono::milliseconds(3000));  // into the first strip
    ASSERT_EQ(error_code(d.client.call("stop")), 0);
    auto end = d.client.next_event("run", std::chrono::seconds(5));
    while (end && (*end)["params"]["state"] == "started")
      end = d.client.next_event("run", std::chrono::seconds(5));
    ASSERT_TRUE(end) << "run " << k + 1 << " did not end";
    traces.push_back(read_jsonl(d.dir / "runs/" + run + "/trace.jsonl"));
    ASSERT_GT(traces.back().size(), 5u);
  }
  const auto at = [](const json& p) {
    return std::array{p["x_m"].get<double>(), p["y_m"].get<double>()};
  };
  const auto [x0, y0] = at(traces[0].front());
  const auto [x1, y1] = at(traces[0].back());
  EXPECT_GT(std::hypot(x1 - x0, y1 - y0), 0.05) << "the first run should have moved the robot";
  const auto [x2, y2] = at(traces[1].front());
  EXPECT_NEAR(x2, x0, 0.002);
  EXPECT_NEAR(y2, y0, 0.002);
  // Each trace counts the run's time, as odometry.jsonl does; the emulator's clock runs on.
  EXPECT_LT(traces[1].front()["t_s"].get<double>(), 1.0);
  EXPECT_GT(traces[1].front()["emulator_s"].get<double>(),
            traces[0].back()["emulator_s"].get<double>());
  // Each summary counts its own run's link traffic, not the daemon's since it started: the two
  // fit in the daemon's total, and the connection made before either is in neither.
  const json total = d.client.call("status")["result"]["link"]["serial"]["stats"];
  std::uint64_t commands = 0;
  for (const auto& id : ids) {
    const json link = read_json(d.dir / ("runs/" + id + "/summary.json"))["link"];
    EXPECT_GT(link["commands"].get<std::uint64_t>(), 10u) << link.dump();
    EXPECT_EQ(link["connects"], 0) << link.dump();
    commands += link["commands"].get<std::uint64_t>();
  }
  EXPECT_LE(commands, total["commands"].get<std::uint64_t>()) << total.dump();
  EXPECT_GE(total["connects"].get<std::uint64_t>(), 1u) << total.dump();
  EXPECT_EQ(d.daemon.stop(SIGTERM), 0);
}

// The built-in emulator's body is the configured robot's: with other wheels (here 0.1 mm a
// pulse, not the Khepera's 0.08) the odometry and the true pose agree as on the real robot.
// The emulator used the default body whatever the configuration said: 25 % off here.
TEST(DaemonRun, TheBuiltInEmulatorIsTheConfiguredRobot) {
  DaemonSetup setup = paced_setup();
  setup.extra = {{"robot", {{"mm_per_pulse", 0.1}}}};
  RunningDaemon d(setup);
  ASSERT_TRUE(d.ready);
  const std::string run = start_run(d.client);
  ASSERT_FALSE(run.empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));  // into the first strip
  ASSERT_EQ(error_code(d.client.call("stop")), 0);
  const auto odometry = read_jsonl(d.dir / "runs/" + run + "/odometry.jsonl");
  const auto trace = read_jsonl(d.dir / "runs/" + run + "/trace.jsonl");
  ASSERT_GT(odometry.size(), 20u);
  ASSERT_EQ(odometry.size(), trace.size());  // line by line, one a cycle
  const json& o = odometry.back();
  const json& t = trace.back();
  const double moved = std::hypot(t["x_m"].get<double>() - trace.front()["x_m"].get<double>(),
                                  t["y_m"].get<double>() - trace.front()["y_m"].get<double>());
  EXPECT_GT(moved, 0.03) << "the robot should have moved";
  EXPECT_LT(std::hypot(o["x_m"].get<double>() - t["x_m"].get<double>(),
                       o["y_m"].get<double>() - t["y_m"].get<double>()),
            0.1 * moved)
      << "odometry " << o.dump() << " against the truth " << t.dump();
  EXPECT_EQ(d.daemon.stop(SIGTERM), 0);
}

TEST(DaemonRun, ALostLinkFailsTheRunWithAReason) {
  TempDir dir;
  // The default policy pauses the run and waits for the line (test_serial_faults.cpp).
  RealtimeRobot robot(dir, {}, {{"serial", {{"on_link_loss", "fail"}}}});
  auto& [emu, emu_start, daemon, client] = robot;
  ASSERT_TRUE(emu.ready.is_object());
  ASSERT_TRUE(daemon.running);
  client.call("subscribe", {{"topics", {"run", "link"}}});
  const std::string run = start_run(client);
  ASSERT_FALSE(run.empty());
  ASSERT_TRUE(client.next_event("run", std::chrono::seconds(5)));  // started
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  emu.child.finish(SIGKILL);  // the cable is pulled
  emu.child.pid = -1;
  auto link = client.next_event("link", std::chrono::seconds(5));
  while (link && (*link)["params"]["state"] == "up")  // the connection made at start-up
    link = client.next_event("link", std::chrono::seconds(5));
  ASSERT_TRUE(link);
  EXPECT_EQ((*link)["params"]["link"], "serial");
  EXPECT_EQ((*link)["params"]["state"], "down");
  const auto failed = client.next_event("run", std::chrono::seconds(5));
  ASSERT_TRUE(failed);
  EXPECT_EQ((*failed)["params"]["state"], "failed");
  EXPECT_NE((*failed)["params"]["reason"].get<std::string>().find("serial link down"),
            std::string::npos)
      << failed->dump();
  const json again = client.call("start");
  EXPECT_EQ(error_code(again), -32004) << again.dump();
  EXPECT_EQ(read_json(dir / "runs/" + run + "/summary.json")["state"], "failed");
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

TEST(DaemonRun, AKilledRunIsMarkedInterruptedAtTheNextStart) {
  TempDir dir;
  const DaemonSetup setup = paced_setup();
  const std::string config = write_config(dir, setup);
  std::string run;
  {
    Daemon daemon(config, dir / "control.sock");
    ASSERT_TRUE(daemon.running);
    RpcClient client(daemon.socket);
    wait_serial_up(client);
    run = start_run(client);
    ASSERT_FALSE(run.empty());
    client.call("subscribe", {{"topics", {"metrics"}}});
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(client.next_event("metrics", std::chrono::seconds(5)));
    daemon.stop(SIGKILL);
  }
  EXPECT_EQ(read_json(dir / "runs/" + run + "/summary.json")["state"], "running");
  Daemon again(config, dir / "control.sock");
  ASSERT_TRUE(again.running);
  RpcClient client(again.socket);
  const json runs = client.call("runs")["result"]["runs"];
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["state"], "interrupted");
  EXPECT_TRUE(runs[0]["t_s"].is_number());
  for (const char* file : {"metrics.jsonl", "odometry.jsonl", "trace.jsonl"})
    EXPECT_NO_THROW(read_jsonl(dir / "runs/" + run + "/" + file)) << file;
  EXPECT_EQ(again.stop(SIGTERM), 0);
}

// A second daemon started on the same records (by hand, while the service runs) must not take
// the live run for one a kill cut short: it refuses to start, naming the daemon that has them.
TEST(DaemonRun, ASecondDaemonOnTheSameRecordsRefusesToStartAndLeavesTheLiveRunAlone) {
  TempDir dir;
  const DaemonSetup setup = paced_setup();
  const std::string config = write_config(dir, setup);
  Daemon daemon(config, dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  const std::string run = start_run(client);
  ASSERT_FALSE(run.empty());
  // Another socket, the same records: only the records can stop it.
  const std::string other = dir / "other.json";
  {
    json c = read_json(config);
    c["control"]["socket"] = dir / "other.sock";
    std::ofstream(other) << c.dump(2);
  }
  for (const std::string& second_config : {config, other}) {
    Child second = spawn({kCoverd, "daemon", "--config", second_config});
    std::string err;
    EXPECT_EQ(second.finish(0, nullptr, &err), 1) << err;
    EXPECT_NE(err.find("is in use by another coverd daemon (pid " +
                       std::to_string(daemon.child.pid) + " (coverd))"),
              std::string::npos)
        << err;
    EXPECT_EQ(err.find("marked interrupted"), std::string::npos) << err;
    EXPECT_EQ(read_json(dir / "runs/" + run + "/summary.json")["state"], "running");
  }
  EXPECT_EQ(error_code(client.call("stop")), 0);
  EXPECT_EQ(read_json(dir / "runs/" + run + "/summary.json")["state"], "stopped");
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

// A lab's records outgrow one reply line (64 KiB, about 80 summaries): `runs` pages, newest
// first, and coverctl runs gathers every page.
TEST(DaemonRun, RunsComeInPagesThatFitALineAndCoverctlListsThemAll) {
  TempDir dir;
  const std::string config = write_config(dir, DaemonSetup{});
  Daemon daemon(config, dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  client.call("subscribe", {{"topics", {"run"}}});
  const std::string real = start_run(client, {{"name", "the real one"}});
  ASSERT_FALSE(real.empty());
  for (;;) {
    auto e = client.next_event("run", std::chrono::seconds(30));
    ASSERT_TRUE(e);
    if ((*e)["params"]["state"] != "started") break;
  }
  // 199 older records, copies of the real one.
  const fs::path runs_dir = dir / "runs";
  json summary = read_json(runs_dir / real / "summary.json");
  for (int i = 0; i < 199; ++i) {
    char id[32];
    std::snprintf(id, sizeof id, "20200101T00%04dZ", i);
    fs::create_directories(runs_dir / id);
    summary["run"] = id;
    std::ofstream(runs_dir / id / "summary.json") << summary.dump();
  }
  std::vector<std::string> ids;
  json params = json::object();
  for (int page = 0; page < 20; ++page) {
    const json r = client.call("runs", params);
    ASSERT_EQ(error_code(r), 0) << r.dump().substr(0, 300);
    EXPECT_LE(r.dump().size(), 65536u);
    const json& runs = r["result"]["runs"];
    ASSERT_FALSE(runs.empty());
    std::vector<std::string> these;
    for (const auto& run : runs) these.push_back(run["run"]);
    EXPECT_TRUE(std::is_sorted(these.begin(), these.end()));
    ids.insert(ids.begin(), these.begin(), these.end());
    if (!r["result"]["more"].get<bool>()) break;
    EXPECT_EQ(r["result"]["next_before"], these.front());
    params["before"] = r["result"]["next_before"];
  }
  ASSERT_EQ(ids.size(), 200u);
  EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
  EXPECT_EQ(ids.back(), real);
  auto listed = testing::run({kCoverctl, "--socket", daemon.socket, "runs", "--json"});
  ASSERT_EQ(listed.code, 0) << listed.err;
  const json all = json::parse(listed.out);
  ASSERT_EQ(all.size(), 200u);
  EXPECT_EQ(all.front()["run"], ids.front());
  EXPECT_EQ(all.back()["name"], "the real one");
  EXPECT_EQ(error_code(client.call("runs", {{"before", 7}})), -32602);
  // The id is echoed in the answer: a long one leaves the page less room, never the line.
  const std::string long_id(20000, 'i');
  client.send_raw(json{{"jsonrpc", "2.0"}, {"id", long_id}, {"method", "runs"}}.dump() + "\n");
  std::optional<json> answer;
  while ((answer = client.next()) && answer->value("id", json()) != long_id) {
  }
  ASSERT_TRUE(answer);
  EXPECT_LE(answer->dump().size(), 65536u);
  EXPECT_TRUE((*answer)["result"]["more"].get<bool>());
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

// A summary that names its run otherwise than its folder (copied by hand, say) pages by the
// folder, as "before" compares.
TEST(DaemonRun, RunsPageByFolderNames) {
  TempDir dir;
  Daemon daemon(write_config(dir, DaemonSetup{}), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  const fs::path runs_dir = dir / "runs";
  const std::string padding(3000, 'x');  // some 25 summaries a page
  for (int i = 0; i < 60; ++i) {
    char id[32];
    std::snprintf(id, sizeof id, "20200101T00%04dZ", i);
    fs::create_directories(runs_dir / id);
    std::ofstream(runs_dir / id / "summary.json")
        << json{{"run", "copied"}, {"state", "finished"}, {"note", padding}}.dump();
  }
  std::set<std::string> dirs;
  json params = json::object();
  for (int page = 0; page < 10; ++page) {
    const json r = client.call("runs", params);
    ASSERT_EQ(error_code(r), 0) << r.dump().substr(0, 300);
    for (const auto& run : r["result"]["runs"]) dirs.insert(run["dir"].get<std::string>());
    if (!r["result"]["more"].get<bool>()) break;
    ASSERT_TRUE(r["result"]["next_before"].is_string()) << r["result"]["next_before"];
    params["before"] = r["result"]["next_before"];
  }
  EXPECT_EQ(dirs.size(), 60u);  // each once, none skipped
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

}  // namespace
}  // namespace coverd::testing
