// Run records that cannot be written (issue 6, "Process"): a records folder that cannot be
// made, and writes that fail mid-run (a file size limit: EFBIG, as a full disk gives ENOSPC).
// Root ignores permissions, so the faults are a path through a regular file and RLIMIT_FSIZE.

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "camera/map_image.hpp"
#include "daemon/daemon_fixture.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// coverd daemon with RLIMIT_FSIZE set (prlimit(1)); the daemon ignores SIGXFSZ itself.
struct LimitedDaemon {
  Child child;
  std::string socket;
  bool running = false;

  LimitedDaemon(const std::string& config, std::string socket_path, long fsize_bytes)
      : child(spawn({"prlimit", "--fsize=" + std::to_string(fsize_bytes), "--", kCoverd, "daemon",
                     "--config", config})),
        socket(std::move(socket_path)) {
    running = wait_for_socket(socket, std::chrono::seconds(10));
  }
  ~LimitedDaemon() {
    if (running) stop(SIGKILL);
  }
  int stop(int sig = SIGTERM, std::string* err = nullptr) {
    running = false;
    return child.finish(sig, nullptr, err);
  }
};

bool has_prlimit() {
  return run({"prlimit", "--version"}).code == 0;
}

std::string with_records_dir(const TempDir& dir, const std::string& records) {
  const std::string path = write_config(dir, DaemonSetup{});
  json config = read_json(path);
  config["records"]["dir"] = records;
  std::ofstream(path) << config.dump(2);
  return path;
}

TEST(RecordsFaults, ARecordsFolderThatCannotBeMadeRefusesTheStartWithAnErrorEvent) {
  TempDir dir;
  std::ofstream(dir / "blocker") << "a regular file where a folder should be\n";
  const std::string records = dir / "blocker/runs";
  Daemon daemon(with_records_dir(dir, records), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  client.call("subscribe", {{"topics", {"run"}}});

  const json refused = client.call("start");
  EXPECT_EQ(error_code(refused), -32603) << refused.dump();
  EXPECT_EQ(refused["error"]["data"]["class"], "records") << refused.dump();
  const std::string message = refused["error"].value("message", "");
  EXPECT_NE(message.find(dir / "blocker"), std::string::npos) << message;
  const auto error = client.next_event("error", std::chrono::seconds(5));
  ASSERT_TRUE(error);
  const json& p = (*error)["params"];
  EXPECT_EQ(p["what"], "records");
  EXPECT_TRUE(p["run"].is_null());
  EXPECT_EQ(p["path"], records);
  EXPECT_NE(p.value("message", "").find("Not a directory"), std::string::npos) << p.dump();
  EXPECT_TRUE(p["seq"].is_number());

  // The daemon goes on serving, and the next start works once the folder can be made.
  EXPECT_EQ(client.call("status")["result"]["state"], "idle");
  fs::remove(dir / "blocker");
  const json started = client.call("start");
  ASSERT_EQ(error_code(started), 0) << started.dump();
  EXPECT_TRUE(fs::exists(records + "/" + started["result"]["run"].get<std::string>()));
  std::string err;
  EXPECT_EQ(daemon.stop(SIGTERM, &err), 0) << err;
  std::printf("records folder not creatable: start refused (%s)\n", message.c_str());
}

TEST(RecordsFaults, ARecordThatCannotBeWrittenAtTheStartIsRefusedAndLeavesNoFolder) {
  if (!has_prlimit()) GTEST_SKIP() << "prlimit(1) is absent";
  TempDir dir;
  LimitedDaemon daemon(write_config(dir, DaemonSetup{}), dir / "control.sock", 16);
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  const json refused = client.call("start");
  EXPECT_EQ(error_code(refused), -32603) << refused.dump();
  EXPECT_NE(refused["error"].value("message", "").find("File too large"), std::string::npos)
      << refused.dump();
  ASSERT_TRUE(fs::is_directory(dir / "runs"));
  EXPECT_TRUE(fs::is_empty(dir / "runs"));  // the half-made folder went again
  EXPECT_TRUE(client.call("runs")["result"]["runs"].empty());
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

TEST(RecordsFaults, WritesFailingMidRunAreReportedAndTheRunGoesOn) {
  if (!has_prlimit()) GTEST_SKIP() << "prlimit(1) is absent";
  TempDir dir;
  constexpr long kLimit = 64 * 1024;  // odometry.jsonl and trace.jsonl: some 9 s of robot time
  DaemonSetup setup;
  setup.clock = "realtime";  // paced, so that metrics keep coming for seconds after the failure
  setup.speedup = 8;
  LimitedDaemon daemon(write_config(dir, setup), dir / "control.sock", kLimit);
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  client.call("subscribe", {{"topics", {"metrics", "run"}}});
  const std::string run = start_run(client);
  ASSERT_FALSE(run.empty());
  const fs::path folder = dir.path / "runs" / run;
  // coverctl tail shows the error events too, and goes on to the run's end. Its output is
  // read as it comes, so that it never waits on a full pipe.
  Child tail = spawn({kCoverctl, "--socket", daemon.socket, "tail"});
  int tail_code = -1;
  std::string tail_out;
  std::thread tail_reader([&] { tail_code = tail.finish(0, &tail_out); });
  struct Reaper {  // on every way out: a tail still waiting is ended, its reader joined
    Child& child;
    std::thread& reader;
    ~Reaper() {
      if (!reader.joinable()) return;
      ::kill(child.pid, SIGTERM);
      reader.join();
    }
  } reaper{tail, tail_reader};

  std::vector<json> errors;
  std::optional<json> end;
  int metrics_after_error = 0;
  const auto t0 = Clock::now();
  while (!end && Clock::now() - t0 < std::chrono::seconds(60)) {
    auto m = client.next(std::chrono::seconds(10));
    ASSERT_TRUE(m) << "the event stream stalled";
    const std::string method = m->value("method", "");
    if (method == "error") errors.push_back((*m)["params"]);
    if (method == "metrics" && !errors.empty()) ++metrics_after_error;
    if (method == "run" && (*m)["params"]["state"] != "started") end = (*m)["params"];
  }
  ASSERT_TRUE(end) << "the run did not end";
  tail_reader.join();                                     // tail ends with the run
  EXPECT_EQ((*end)["state"], "finished") << end->dump();  // it went on to the end
  EXPECT_EQ(tail_code, 0) << tail_out;
  EXPECT_NE(tail_out.find("error records: "), std::string::npos) << tail_out;
  EXPECT_NE(tail_out.find("File too large"), std::string::npos) << tail_out;
  EXPECT_NE(tail_out.find(" finished"), std::string::npos) << tail_out;
  ASSERT_FALSE(errors.empty()) << "no error event";
  EXPECT_GT(metrics_after_error, 10);  // the socket kept streaming
  for (const auto& e : errors) {
    EXPECT_EQ(e["what"], "records");
    EXPECT_EQ(e["run"], run);
    EXPECT_NE(e.value("message", "").find("File too large"), std::string::npos) << e.dump();
  }

  // The summary is complete and says which files stopped where; each file is whole lines.
  const json summary = read_json((folder / "summary.json").string());
  EXPECT_EQ(summary["state"], "finished");
  ASSERT_TRUE(summary["records_error"].is_array()) << summary.dump();
  EXPECT_EQ(summary["records_error"].size(), errors.size());
  EXPECT_FALSE(fs::exists(folder / "summary.json.tmp"));
  for (const auto& failed : summary["records_error"]) {
    const std::string file = failed["file"];
    EXPECT_EQ(failed["path"], (folder / file).string());
    const auto lines = read_jsonl((folder / file).string());  // throws on a torn line
    ASSERT_FALSE(lines.empty()) << file;
    EXPECT_LE(fs::file_size(folder / file), static_cast<std::uintmax_t>(kLimit));
    EXPECT_LT(lines.back()["t_s"].get<double>(), summary["t_s"].get<double>()) << file;
  }
  for (const char* file : {"metrics.jsonl", "odometry.jsonl", "trace.jsonl"})
    EXPECT_NO_THROW(read_jsonl((folder / file).string())) << file;
  std::string err;
  EXPECT_EQ(daemon.stop(SIGTERM, &err), 0) << err;
  std::printf(
      "file size limit %ld B: %zu error events (%s), %d metrics events after the first; "
      "run %s at t=%.1f s\n",
      kLimit, errors.size(), errors.front().value("message", "").c_str(), metrics_after_error,
      summary.value("state", "?").c_str(), summary["t_s"].get<double>());
}

TEST(RecordsFaults, ASummaryThatCannotBeWrittenIsNeverLeftLookingComplete) {
  if (!has_prlimit()) GTEST_SKIP() << "prlimit(1) is absent";
  TempDir dir;
  const std::string config = write_config(dir, DaemonSetup{});
  std::string run;
  {
    // Room for the first summary ("running"), not for the final one.
    LimitedDaemon daemon(config, dir / "control.sock", 400);
    ASSERT_TRUE(daemon.running);
    RpcClient client(daemon.socket);
    wait_serial_up(client);
    client.call("subscribe", {{"topics", {"run"}}});
    run = start_run(client);
    ASSERT_FALSE(run.empty());
    std::optional<json> summary_error;
    const auto t0 = Clock::now();
    while (!summary_error && Clock::now() - t0 < std::chrono::seconds(60)) {
      auto e = client.next_event("error", std::chrono::seconds(30));
      ASSERT_TRUE(e) << "no error event for summary.json";
      if ((*e)["params"].value("path", "").ends_with("summary.json")) summary_error = e;
    }
    ASSERT_TRUE(summary_error);
    EXPECT_EQ((*summary_error)["params"]["run"], run);
    const fs::path folder = dir.path / "runs" / run;
    EXPECT_EQ(read_json((folder / "summary.json").string())["state"], "running");
    EXPECT_FALSE(fs::exists(folder / "summary.json.tmp"));
    EXPECT_EQ(daemon.stop(SIGTERM), 0);
  }
  // The next start (no limit) marks it interrupted rather than taking it for complete.
  Daemon again(config, dir / "control.sock");
  ASSERT_TRUE(again.running);
  RpcClient client(again.socket);
  const json runs = client.call("runs")["result"]["runs"];
  ASSERT_EQ(runs.size(), 1u);
  EXPECT_EQ(runs[0]["run"], run);
  EXPECT_EQ(runs[0]["state"], "interrupted");
  EXPECT_EQ(again.stop(SIGTERM), 0);
}

// The map is the record's last file, written by the camera thread once the run has ended: a
// map that cannot be written is an error event, as any record's file that cannot be.
TEST(RecordsFaults, AMapThatCannotBeWrittenIsAnErrorEvent) {
  const DaemonSetup setup = paced_setup("sim");
  RunningDaemon d(setup);
  ASSERT_TRUE(d.ready);
  d.client.call("subscribe", {{"topics", {"run"}}});
  const std::string run = start_run(d.client);
  ASSERT_FALSE(run.empty());
  const fs::path map = d.dir.path / "runs" / run / "map.png";
  fs::create_directories(map / "in-the-way");  // a folder where the map should go
  EXPECT_EQ(error_code(d.client.call("stop")), 0);
  std::optional<json> error;
  for (auto e = d.client.next_event("error", std::chrono::seconds(10)); e;
       e = d.client.next_event("error", std::chrono::seconds(10))) {
    if ((*e)["params"]["path"] == map.string()) {
      error = e;
      break;
    }
  }
  ASSERT_TRUE(error);
  EXPECT_EQ((*error)["params"]["what"], "records");
  EXPECT_EQ((*error)["params"]["run"], run);
  EXPECT_NE((*error)["params"]["message"].get<std::string>().find("no map.png: cannot write"),
            std::string::npos)
      << error->dump();
  // The summary, written after the map, lists it; the stop's answer came after both.
  const json summary = read_json(d.dir.path / "runs" / run / "summary.json");
  EXPECT_EQ(summary["state"], "stopped");
  ASSERT_TRUE(summary.contains("records_error")) << summary.dump();
  EXPECT_EQ(summary["records_error"][0]["file"], "map.png");
  EXPECT_EQ(d.daemon.stop(SIGTERM), 0);
}

// A record is complete when it says so: once the stop is answered, or the run event has come,
// the summary is final and map.png is there.
TEST(RecordsFaults, TheRunsEndIsAnnouncedOnceItsRecordIsComplete) {
  TempDir dir;
  const DaemonSetup setup = paced_setup("sim");
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient watcher(daemon.socket);
  watcher.call("subscribe", {{"topics", {"run"}}});
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  for (int i = 0; i < 3; ++i) {
    const std::string run = start_run(client);
    ASSERT_FALSE(run.empty());
    const fs::path folder = dir.path / "runs" / run;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    ASSERT_EQ(error_code(client.call("stop")), 0);
    EXPECT_EQ(read_json(folder / "summary.json")["state"], "stopped");
    EXPECT_TRUE(fs::is_regular_file(folder / "map.png"));
    // Every file of the record is the lab's own, the map the camera thread wrote too.
    for (const char* file : {"summary.json", "metrics.jsonl", "map.png"})
      EXPECT_EQ(fs::status(folder / file).permissions() &
                    (fs::perms::group_write | fs::perms::others_all),
                fs::perms::none)
          << file;
    for (;;) {
      auto e = watcher.next_event("run", std::chrono::seconds(10));
      ASSERT_TRUE(e);
      if ((*e)["params"]["run"] != run || (*e)["params"]["state"] == "started") continue;
      EXPECT_EQ(read_json(folder / "summary.json")["state"], "stopped");
      EXPECT_TRUE(fs::is_regular_file(folder / "map.png"));
      break;
    }
  }
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

// The summary's figures are those of the map.png written with it, also when the run ends by
// the daemon's exit (systemctl stop): A_r is the map's covered pixels, counted in the image.
TEST(RecordsFaults, ASummaryWrittenAtExitCountsTheMapItIsWrittenWith) {
  const DaemonSetup setup = paced_setup("sim");
  RunningDaemon d(setup);
  ASSERT_TRUE(d.ready);
  const std::string run = start_run(d.client);
  ASSERT_FALSE(run.empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const auto stopped = d.daemon.terminate();
  ASSERT_EQ(stopped.code, 0) << stopped.err;
  const json summary = read_json(d.dir / ("runs/" + run + "/summary.json"));
  ASSERT_TRUE(summary["A_r"].is_number()) << summary.dump();
  const cv::Mat image = cv::imread(d.dir / ("runs/" + run + "/map.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  const int map_rows = image.rows - camera::kCaptionPx;
  ASSERT_GT(map_rows, 0);
  double covered = 0;
  for (int y = 0; y < map_rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      if (image.at<cv::Vec3b>(y, x) == camera::kCoveredColour) ++covered;
  EXPECT_EQ(summary["A_r"].get<double>(), covered);
  EXPECT_GT(covered, 0.0);
}

}  // namespace
}  // namespace coverd::testing
