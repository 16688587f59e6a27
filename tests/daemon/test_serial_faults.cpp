// Serial faults against a real coverd daemon: khepera-emu on a pty with --fault, the daemon on
// its link, a client on the control socket. Each test injects one fault during a whole run
// (lockstep, the small tray: about 31 s of robot time) and checks what the daemon reports,
// what reached the robot (the emulator's command log) and that the odometry never jumps
// (against the emulator's true trace).

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <optional>

#include "daemon/daemon_fixture.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// A notification and when it arrived (seconds since the run was started).
struct Event {
  double at_s = 0.0;
  std::string method;
  json params;
};

struct RunResult {
  std::string run;
  std::optional<json> end;  // the run event that ended it
  std::vector<Event> events;
};

// Starts a run and collects every notification until it ends (or `limit` passes).
RunResult run_to_end(RpcClient& client, std::chrono::seconds limit = std::chrono::seconds(60),
                     const std::function<void(const Event&)>& on_event = nullptr) {
  RunResult r;
  const auto t0 = Clock::now();
  const json started = client.call("start");
  if (error_code(started) != 0) {
    ADD_FAILURE() << "start: " << started.dump();
    return r;
  }
  r.run = started["result"]["run"];
  auto take = [&](json m) {
    if (!m.contains("method")) return;
    const double at = std::chrono::duration<double>(Clock::now() - t0).count();
    Event e{at, m["method"], m["params"]};
    if (e.method == "run" && e.params["state"] != "started") r.end = e.params;
    if (on_event) on_event(e);
    r.events.push_back(std::move(e));
  };
  for (auto& m : client.events) take(std::move(m));
  client.events.clear();
  while (!r.end && Clock::now() - t0 < limit) {
    auto m = client.next(std::chrono::seconds(15));
    if (!m) break;
    take(std::move(*m));
  }
  return r;
}

const Event* find_event(const RunResult& r, const std::string& method,
                        const std::function<bool(const json&)>& match, std::size_t from = 0) {
  for (std::size_t i = from; i < r.events.size(); ++i)
    if (r.events[i].method == method && match(r.events[i].params)) return &r.events[i];
  return nullptr;
}

// The believed pose (odometry.jsonl) against the true one (the emulator's trace), record by
// record: each odometry record is matched with the next trace record that has the same
// encoder counts, i.e. the robot state the reading came from.
struct OdometryCheck {
  std::size_t records = 0;
  std::size_t unmatched = 0;      // counts no true state had: a reading believed though wrong
  double max_step_m = 0.0;        // between consecutive odometry records
  double max_excess_m = 0.0;      // step beyond what the wheels could do in the true time
  double max_gap_m = 0.0;         // believed vs true position
  double max_gap_change_m = 0.0;  // between consecutive records
};

OdometryCheck check_odometry(const std::string& odometry_path, const std::string& trace_path) {
  // The planner drives at 9 units (72 mm/s) at most; 0.1 m/s leaves a margin.
  constexpr double kMaxSpeed_m_s = 0.1;
  const auto odo = read_jsonl(odometry_path);
  const auto trace = read_jsonl(trace_path);
  OdometryCheck c;
  c.records = odo.size();
  std::size_t cursor = 0;
  // NaN: no previous record (or it had no true state).
  double last_t = std::nan(""), last_gap = std::nan(""), last_x = std::nan(""),
         last_y = std::nan("");
  for (const auto& o : odo) {
    const double x = o["x_m"], y = o["y_m"];
    std::size_t match = trace.size();
    for (std::size_t k = cursor; k < trace.size() && k < cursor + 400; ++k)
      if (trace[k]["left"] == o["left"] && trace[k]["right"] == o["right"]) {
        match = k;
        break;
      }
    if (!std::isnan(last_x)) {
      const double step = std::hypot(x - last_x, y - last_y);
      c.max_step_m = std::max(c.max_step_m, step);
      if (match < trace.size() && !std::isnan(last_t)) {
        const double dt = trace[match]["t_s"].get<double>() - last_t;
        c.max_excess_m = std::max(c.max_excess_m, step - kMaxSpeed_m_s * dt);
      }
    }
    last_x = x;
    last_y = y;
    if (match == trace.size()) {
      ++c.unmatched;
      last_t = std::nan("");
      continue;
    }
    cursor = match;
    const auto& t = trace[match];
    last_t = t["t_s"].get<double>();
    const double gap = std::hypot(x - t["x_m"].get<double>(), y - t["y_m"].get<double>());
    c.max_gap_m = std::max(c.max_gap_m, gap);
    if (!std::isnan(last_gap))
      c.max_gap_change_m = std::max(c.max_gap_change_m, std::abs(gap - last_gap));
    last_gap = gap;
  }
  return c;
}

void print(const char* what, const OdometryCheck& c) {
  std::printf(
      "%s: odometry %zu records (%zu unmatched), max step %.2f mm, max excess over 0.1 m/s "
      "%.2f mm, max gap to truth %.2f mm, max gap change %.2f mm\n",
      what, c.records, c.unmatched, c.max_step_m * 1000, c.max_excess_m * 1000, c.max_gap_m * 1000,
      c.max_gap_change_m * 1000);
}

void expect_no_jump(const OdometryCheck& c) {
  EXPECT_GT(c.records, 500u);
  // A record may span several H (retries, confirmation reads), each a step of true time: the
  // bound is on what the wheels could do in the true time between two records.
  EXPECT_LT(c.max_excess_m, 0.001) << "a step the wheels could not have made";
  EXPECT_LT(c.max_step_m, 0.012);
  EXPECT_LT(c.max_gap_m, 0.02);
  EXPECT_LT(c.max_gap_change_m, 0.002);
  // A garbled digit that still parses and moves the counts by less than the driver's
  // confirmation step (40 pulses, 3.2 mm) is believed for one reading: the next one undoes it
  // (odometry integrates count differences), so it shows here, not as a jump.
  EXPECT_LE(c.unmatched, c.records * 3 / 100);
}

// The commands the emulator received from the `index`-th event matching `event` on.
std::vector<json> commands_after(const std::vector<json>& log, const std::string& event_prefix) {
  std::vector<json> out;
  bool seen = false;
  for (const auto& line : log) {
    if (!seen) {
      seen = line.contains("event") && line["event"].get<std::string>().rfind(event_prefix, 0) == 0;
      continue;
    }
    out.push_back(line);
  }
  return out;
}

bool is_motion(const json& line) {
  if (!line.contains("command")) return false;
  const std::string c = line["command"];
  return c.rfind("D,", 0) == 0 && c != "D,0,0";
}

// One emulator, one daemon on its link, a subscribed client with the link up.
struct Rig {
  TempDir dir;
  std::unique_ptr<Emulator> emu;
  std::unique_ptr<Daemon> daemon;
  std::unique_ptr<RpcClient> client;

  void start(const std::vector<std::string>& faults, json serial = json::object()) {
    std::vector<std::string> args{"--clock",       "lockstep",
                                  "--dt-ms",       "20",
                                  "--trace",       dir / "trace.jsonl",
                                  "--command-log", dir / "commands.jsonl",
                                  "--seed",        "7"};
    for (const auto& f : faults) {
      args.push_back("--fault");
      args.push_back(f);
    }
    emu = std::make_unique<Emulator>(dir / "khepera", args);
    ASSERT_TRUE(emu->ready.is_object()) << "khepera-emu did not start";
    DaemonSetup setup;
    setup.device = emu->link;
    json s = {{"timeout_ms", 30}, {"backoff_min_ms", 50}, {"backoff_max_ms", 400}};
    s.merge_patch(serial);
    setup.extra = {{"serial", s}};
    daemon = std::make_unique<Daemon>(write_config(dir, setup), dir / "control.sock");
    ASSERT_TRUE(daemon->running);
    client = std::make_unique<RpcClient>(daemon->socket);
    ASSERT_EQ(error_code(client->call("subscribe", {{"topics", {"metrics", "run", "link"}}})), 0);
    wait_serial_up(*client);
  }
  // Stops the emulator so that its trace is complete on disk.
  void stop_emulator() {
    emu->child.finish(SIGTERM);
    emu->child.pid = -1;
  }
  json summary(const std::string& run) {
    return read_json(dir / ("runs/" + run + "/summary.json"));
  }
  OdometryCheck odometry(const std::string& run) {
    return check_odometry(dir / ("runs/" + run + "/odometry.jsonl"), dir / "trace.jsonl");
  }
};

TEST(SerialFaults, GarbledAndDroppedRepliesForAWholeRunNeitherStopItNorMoveTheOdometry) {
  Rig rig;
  ASSERT_NO_FATAL_FAILURE(rig.start({"garble=0.01", "drop=0.01"}));
  const RunResult r = run_to_end(*rig.client);
  ASSERT_TRUE(r.end) << "the run did not end";
  EXPECT_EQ((*r.end)["state"], "finished") << r.end->dump();
  const json s = rig.summary(r.run);
  EXPECT_EQ(s["state"], "finished");
  EXPECT_EQ(s["robot_stopped"], true);
  const json& link = s["link"];
  std::printf("garble+drop: %s\n", link.dump().c_str());
  // Every lost or garbled reply was retried (or, after all retries, reported as a failure).
  EXPECT_GT(link["retries"].get<int>(), 20);
  EXPECT_GT(link["timeouts"].get<int>(), 10);
  EXPECT_GT(link["bad_replies"].get<int>(), 0);
  EXPECT_GE(link["retries"].get<int>() + link["failures"].get<int>(),
            link["bad_replies"].get<int>());
  EXPECT_EQ(link["link_downs"], 0);
  // The same figures are in status for a live look.
  const json status = rig.client->call("status");
  EXPECT_TRUE(status["result"]["link"]["serial"]["stats"].contains("retries"));

  rig.stop_emulator();
  const auto odo = rig.odometry(r.run);
  print("garble+drop", odo);
  expect_no_jump(odo);
}

TEST(SerialFaults, ALineUnpluggedForFiveSecondsPausesTheRunWhichThenResumesAndFinishes) {
  Rig rig;
  ASSERT_NO_FATAL_FAILURE(rig.start({"disconnect@6:5"}, {{"link_loss_timeout_s", 30}}));
  std::string status_paused;  // what coverctl status says while the run waits
  const RunResult r = run_to_end(*rig.client, std::chrono::seconds(90), [&](const Event& e) {
    if (status_paused.empty() && e.method == "metrics" && e.params["state"] == "paused")
      status_paused = run({kCoverctl, "--socket", rig.daemon->socket, "status"}).out;
  });
  EXPECT_NE(status_paused.find(": running (paused: "), std::string::npos) << status_paused;
  ASSERT_TRUE(r.end) << "the run did not end";
  EXPECT_EQ((*r.end)["state"], "finished") << r.end->dump();

  const Event* down = find_event(
      r, "link", [](const json& p) { return p["link"] == "serial" && p["state"] == "down"; });
  ASSERT_TRUE(down) << "no serial down event";
  const auto down_i = static_cast<std::size_t>(down - r.events.data());
  const Event* paused = find_event(
      r, "metrics", [](const json& p) { return p["state"] == "paused"; }, down_i);
  ASSERT_TRUE(paused) << "no paused metrics after the link went down";
  const Event* up = find_event(
      r, "link", [](const json& p) { return p["link"] == "serial" && p["state"] == "up"; }, down_i);
  ASSERT_TRUE(up) << "no serial up event after the down";
  const double gap_s = up->at_s - down->at_s;
  EXPECT_GT(gap_s, 4.5);
  EXPECT_LT(gap_s, 12.0);
  // No metrics while paused but the paused one: the run held.
  for (const auto& e : r.events)
    if (e.method == "metrics" && e.at_s > paused->at_s + 0.05 && e.at_s < up->at_s - 0.05)
      ADD_FAILURE() << "metrics while paused: " << e.params.dump();

  const json s = rig.summary(r.run);
  EXPECT_EQ(s["pauses"], 1);
  EXPECT_GT(s["paused_s"].get<double>(), 4.5);
  EXPECT_LT(s["paused_s"].get<double>(), 12.0);
  EXPECT_EQ(s["link"]["link_downs"], 1);

  rig.stop_emulator();
  const auto log = read_jsonl(rig.dir / "commands.jsonl");
  const auto after = commands_after(log, "disconnect: back on");
  ASSERT_FALSE(after.empty()) << "nothing reached the robot after the reconnect";
  EXPECT_EQ(after.front()["command"], "D,0,0") << "the first command after the reconnect";
  const auto back_it = std::find_if(log.begin(), log.end(), [](const json& l) {
    return l.contains("event") && l["event"].get<std::string>().rfind("disconnect: back", 0) == 0;
  });
  const double to_stop_ms =
      (after.front()["wall_s"].get<double>() - (*back_it)["wall_s"].get<double>()) * 1000;
  EXPECT_TRUE(std::any_of(after.begin(), after.end(), is_motion)) << "the run never resumed";
  const auto odo = rig.odometry(r.run);
  std::printf("unplugged 5 s: link down to up %.2f s, paused %.2f s, pty back to D,0,0 %.0f ms\n",
              gap_s, s["paused_s"].get<double>(), to_stop_ms);
  print("unplugged 5 s", odo);
  expect_no_jump(odo);
}

TEST(SerialFaults, WithOnLinkLossFailALostLineFailsTheRunAndTheRobotIsStoppedOnReconnect) {
  Rig rig;
  ASSERT_NO_FATAL_FAILURE(rig.start({"disconnect@4:2"}, {{"on_link_loss", "fail"}}));
  const RunResult r = run_to_end(*rig.client);
  ASSERT_TRUE(r.end) << "the run did not end";
  EXPECT_EQ((*r.end)["state"], "failed");
  EXPECT_NE((*r.end)["reason"].get<std::string>().find("on_link_loss"), std::string::npos)
      << r.end->dump();
  // The daemon reconnects after the run (its idle poll) and stops the robot first.
  EXPECT_TRUE(wait_serial_up(*rig.client, std::chrono::seconds(5))) << "the link did not come back";
  rig.stop_emulator();
  const auto after = commands_after(read_jsonl(rig.dir / "commands.jsonl"), "disconnect: back on");
  ASSERT_FALSE(after.empty());
  EXPECT_EQ(after.front()["command"], "D,0,0");
  EXPECT_FALSE(std::any_of(after.begin(), after.end(), is_motion)) << "a failed run moved on";
}

TEST(SerialFaults, TheLinkLossPolicyKeysAreChecked) {
  TempDir dir;
  DaemonSetup setup;
  for (const json& bad : {json{{"on_link_loss", "sometimes"}}, json{{"on_link_loss", 1}},
                          json{{"link_loss_timeout_s", 0}}, json{{"link_loss_timeout_s", "5"}}}) {
    setup.extra = {{"serial", bad}};
    const auto r = run({kCoverd, "daemon", "--check-config", write_config(dir, setup)});
    EXPECT_EQ(r.code, 2) << bad.dump();
    EXPECT_NE(r.err.find("serial." + bad.begin().key()), std::string::npos) << r.err;
  }
  setup.extra = {{"serial", {{"on_link_loss", "fail"}, {"link_loss_timeout_s", 2.5}}}};
  const auto ok = run({kCoverd, "daemon", "--check-config", write_config(dir, setup)});
  EXPECT_EQ(ok.code, 0) << ok.err;
}

TEST(SerialFaults, APauseLongerThanLinkLossTimeoutFailsTheRunWhileTheLineIsStillOut) {
  Rig rig;
  ASSERT_NO_FATAL_FAILURE(rig.start({"disconnect@4:4"}, {{"link_loss_timeout_s", 1.5}}));
  const RunResult r = run_to_end(*rig.client);
  ASSERT_TRUE(r.end) << "the run did not end";
  EXPECT_EQ((*r.end)["state"], "failed");
  EXPECT_NE((*r.end)["reason"].get<std::string>().find("link_loss_timeout_s"), std::string::npos)
      << r.end->dump();
  const Event* down = find_event(
      r, "link", [](const json& p) { return p["link"] == "serial" && p["state"] == "down"; });
  ASSERT_TRUE(down);
  const double failed_after_s = r.events.back().at_s - down->at_s;
  EXPECT_GT(failed_after_s, 1.4);
  EXPECT_LT(failed_after_s, 3.5);  // before the line is back (4 s)
  std::printf("pause timeout 1.5 s: the run failed %.2f s after the link went down\n",
              failed_after_s);
  // The line comes back (4 s after it went) and the daemon reconnects at its idle poll.
  EXPECT_TRUE(wait_serial_up(*rig.client, std::chrono::seconds(10)))
      << "the link did not come back";
  rig.stop_emulator();
  const auto after = commands_after(read_jsonl(rig.dir / "commands.jsonl"), "disconnect: back on");
  ASSERT_FALSE(after.empty()) << "the daemon did not reconnect";
  EXPECT_EQ(after.front()["command"], "D,0,0");
  EXPECT_FALSE(std::any_of(after.begin(), after.end(), is_motion));
}

// A robot that stops answering as the daemon is told to stop: the daemon does not wait past
// its bound for the stop's answer, and the summary it writes says how the run was ending (the
// stop asked for), with its pauses, and that the robot's stop went unacknowledged.
TEST(SerialFaults, AStopTheRobotNeverAnswersLeavesASummaryOfHowTheRunWasEnding) {
  Rig rig;
  // Each command waits up to 4 s (a second and three retries): the stop outlasts the daemon's
  // 6 s bound on it.
  ASSERT_NO_FATAL_FAILURE(rig.start({}, {{"timeout_ms", 1000}, {"retries", 3}}));
  const std::string id = start_run(*rig.client);
  ASSERT_FALSE(id.empty());
  // The robot goes silent at once: the run cannot end by itself.
  ASSERT_EQ(::kill(rig.emu->child.pid, SIGSTOP), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto t = rig.daemon->terminate();
  ::kill(rig.emu->child.pid, SIGCONT);
  EXPECT_EQ(t.code, 0) << t.err;
  EXPECT_LT(t.exit_ms, 9000.0) << "systemd's TimeoutStopSec is 10 s";
  // Silent from the run's first commands on (the start's D,0,0 or G,0,0), the run was failing
  // when the daemon gave its stop up; silent from its first cycles, it was being stopped. That
  // is its state and reason, not a plain "stopped".
  const json s = rig.summary(id);
  const std::string reason = s["reason"];
  EXPECT_TRUE(reason.ends_with("; the daemon stopped before the robot acknowledged its stop"))
      << reason;
  if (s["state"] == "failed") {
    EXPECT_TRUE(reason.starts_with("cannot stop the robot before the run: ") ||
                reason.starts_with("cannot reset the robot's counters: "))
        << reason;
  } else {
    EXPECT_EQ(s["state"], "stopped") << s.dump();
    EXPECT_TRUE(reason.starts_with("the daemon is stopping; ")) << reason;
  }
  EXPECT_EQ(s["robot_stopped"], false);
  EXPECT_EQ(s["pauses"], 0) << s.dump();
  rig.stop_emulator();
}

TEST(SerialFaults, ARobotResetMidRunIsReportedAndTheRunGoesOnWithoutAnOdometryJump) {
  Rig rig;
  ASSERT_NO_FATAL_FAILURE(rig.start({"reset@8"}));
  const RunResult r = run_to_end(*rig.client);
  ASSERT_TRUE(r.end) << "the run did not end";
  EXPECT_EQ((*r.end)["state"], "finished") << r.end->dump();
  const Event* reset = find_event(
      r, "link", [](const json& p) { return p["link"] == "serial" && p.value("reset", false); });
  ASSERT_TRUE(reset) << "no link event for the reset";
  EXPECT_NE(reset->params["message"].get<std::string>().find("reset"), std::string::npos);
  const json s = rig.summary(r.run);
  EXPECT_EQ(s["link"]["resets"], 1);
  EXPECT_EQ(s["link"]["link_downs"], 0);
  rig.stop_emulator();
  // The motors, off after the reboot, are commanded again.
  const auto after = commands_after(read_jsonl(rig.dir / "commands.jsonl"), "reset:");
  EXPECT_TRUE(std::any_of(after.begin(), after.end(), is_motion));
  const auto odo = rig.odometry(r.run);
  std::printf("reset at 8 s: %s\n", reset->params["message"].get<std::string>().c_str());
  print("reset", odo);
  expect_no_jump(odo);
}

TEST(SerialFaults, RepliesSlowerThanTheTimeoutAreRetriedAndNeverTakenForALaterAnswer) {
  Rig rig;
  // 40 ms timeout: 80 ms is caught by a retry; 250 ms outlasts all four tries of a command.
  ASSERT_NO_FATAL_FAILURE(rig.start({"delay@5:250", "delay@8:80", "delay@11:250", "delay@14:80"},
                                    {{"timeout_ms", 40}}));
  const RunResult r = run_to_end(*rig.client);
  ASSERT_TRUE(r.end) << "the run did not end";
  EXPECT_EQ((*r.end)["state"], "finished") << r.end->dump();
  const json s = rig.summary(r.run);
  const json& link = s["link"];
  std::printf("delays: %s\n", link.dump().c_str());
  EXPECT_GE(link["timeouts"].get<int>(), 4);
  EXPECT_GE(link["syncs"].get<int>(), 4);        // each timeout: back in step before the next try
  EXPECT_GE(link["failures"].get<int>(), 2);     // the 250 ms ones, reported
  EXPECT_GE(link["stale_lines"].get<int>(), 4);  // the late replies, skipped
  EXPECT_EQ(s["robot_stopped"], true);
  rig.stop_emulator();
  const auto odo = rig.odometry(r.run);
  print("delays", odo);
  expect_no_jump(odo);
}

}  // namespace
}  // namespace coverd::testing
