// Camera faults against a real coverd daemon: a "file:" camera whose video ends mid-run, and
// then comes back (the file re-created). The run goes on from odometry, C is frozen and marked
// stale while the camera is down, and the source is retried every camera.retry_ms.

#include <gtest/gtest.h>

#include <cmath>
#include <optional>

#include "daemon/daemon_fixture.hpp"
#include "support/process.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

const std::string kRenderVideo = COVERD_BINARY_DIR "/render-test-video";

struct CameraEvent {
  double at_s = 0.0;
  std::string method;
  json params;
};

bool is_camera(const CameraEvent& e, const char* state) {
  return e.method == "link" && e.params["link"] == "camera" && e.params["state"] == state;
}

// A short recording: one strip of the paper tray, about 1.5 s at 25 frames a second. Its
// "video", "reference" and "config" (with the camera's corners); null when it failed.
json render_one_strip(const TempDir& dir) {
  const auto made = run({kRenderVideo, "--out", dir / "video", "--codec", "MJPG", "--view",
                         "corner", "--max-strips", "1", "--step-mm", "20"});
  EXPECT_EQ(made.code, 0) << made.err;
  return made.code == 0 ? json::parse(made.out) : json();
}

TEST(CameraFaults, AVideoThatEndsMarksCStaleTheRunGoesOnAndTheCameraComesBackWithTheFile) {
  TempDir dir;
  const json video = render_one_strip(dir);
  ASSERT_FALSE(video.is_null());
  const std::string path = video["video"];
  fs::copy_file(path, dir / "spare.avi");
  const json corners = read_json(video["config"])["camera"]["corners"];

  DaemonSetup setup;
  setup.clock = "realtime";
  setup.speedup = 4;  // the small tray's 31 s of robot time in about 8 s
  setup.camera = "file:" + path;
  setup.extra = {
      {"camera", {{"corners", corners}, {"reference", video["reference"]}, {"retry_ms", 200}}}};
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  ASSERT_EQ(error_code(client.call("subscribe", {{"topics", {"metrics", "run", "link"}}})), 0);
  wait_serial_up(client);
  const auto t0 = Clock::now();
  const std::string run_id = start_run(client);
  ASSERT_FALSE(run_id.empty());

  std::vector<CameraEvent> events;
  std::optional<double> down_at, recreated_at, up_at;
  std::optional<json> end;
  auto take = [&](json m) {
    if (!m.contains("method")) return;
    CameraEvent e{std::chrono::duration<double>(Clock::now() - t0).count(), m["method"],
                  m["params"]};
    if (e.method == "run" && e.params["state"] != "started") end = e.params;
    if (!down_at && is_camera(e, "down")) down_at = e.at_s;
    if (recreated_at && !up_at && is_camera(e, "up")) up_at = e.at_s;
    events.push_back(std::move(e));
  };
  for (auto& m : client.events) take(std::move(m));
  client.events.clear();
  while (!end && Clock::now() - t0 < std::chrono::seconds(60)) {
    auto m = client.next(std::chrono::seconds(10));
    if (!m) break;
    take(std::move(*m));
    // The camera has been down a while (C stale): the file comes back, as a new file.
    if (down_at && !recreated_at && events.back().at_s > *down_at + 1.5) {
      fs::copy_file(dir / "spare.avi", dir / "fresh.avi");
      fs::rename(dir / "fresh.avi", path);
      recreated_at = events.back().at_s;
    }
  }
  ASSERT_TRUE(end) << "the run did not end";
  EXPECT_EQ((*end)["state"], "finished") << end->dump();
  ASSERT_TRUE(down_at) << "no camera down event when the video ended";
  ASSERT_TRUE(recreated_at) << "the run ended before the test put the file back";
  ASSERT_TRUE(up_at) << "no camera up event after the file came back";

  // While down: C frozen at its last value and marked stale; the run went on (D_a grew).
  std::optional<double> frozen_c;
  double d_a_down = -1, t_first = -1, t_last = -1;
  int stale = 0, fresh_after = 0;
  for (const auto& e : events) {
    if (e.method != "metrics" || e.params["state"] != "running") continue;
    const json& p = e.params;
    if (e.at_s > *down_at + 0.1 && e.at_s < *recreated_at) {
      EXPECT_EQ(p["C_stale"], true) << p.dump();
      ASSERT_TRUE(p["C"].is_number()) << p.dump();
      if (!frozen_c) frozen_c = p["C"].get<double>();
      EXPECT_EQ(p["C"].get<double>(), *frozen_c);
      if (t_first < 0) {
        t_first = p["t_s"];
        d_a_down = p["D_a"];
      }
      t_last = p["t_s"];
      ++stale;
    }
    if (e.at_s < *down_at - 0.1) {
      EXPECT_EQ(p["C_stale"], false) << p.dump();
    }
    if (e.at_s > *up_at + 0.1 && p["C_stale"] == false) ++fresh_after;
  }
  EXPECT_GE(stale, 5) << "metrics while the camera was down";
  // The loop kept running while the camera was down, and the robot drove on after it went down.
  // (D_a within the stale window alone is not a measure: the robot may spend it turning in
  // place, which adds no distance, when a loaded machine shifts the video's end.)
  EXPECT_GT(t_last, t_first) << "run time stood still while the camera was down";
  EXPECT_GE(fresh_after, 1) << "C fresh again once the camera was back";
  const double retry_s = *up_at - *recreated_at;
  EXPECT_LT(retry_s, 2.0);  // camera.retry_ms is 200 ms; margin for a loaded machine
  const json summary = read_json(dir / ("runs/" + run_id + "/summary.json"));
  EXPECT_EQ(summary["state"], "finished");
  EXPECT_TRUE(summary["C"].is_number());
  EXPECT_GT(summary["D_a"].get<double>(), d_a_down + 0.01) << "the run went on from odometry";
  // The summary says how long, in run time, the camera was out (its copy of the video ends
  // too, so it may be out at the end again).
  ASSERT_TRUE(summary["camera_down_s"].is_number()) << summary.dump();
  EXPECT_GE(summary["camera_down_s"].get<double>(), t_last - t_first) << summary.dump();
  EXPECT_LT(summary["camera_down_s"].get<double>(), summary["t_s"].get<double>());
  std::printf(
      "camera: video ended (down) at %.2f s, C frozen at %.2f%% over %d stale metrics, file back "
      "at %.2f s, camera up %.0f ms later, final C %.2f%%\n",
      *down_at, frozen_c.value_or(-1), stale, *recreated_at, retry_s * 1000,
      summary["C"].get<double>());

  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

// The light goes off for a second mid-run (the recording's frames 30 to 54 at a tenth of the
// brightness): those frames would cover the whole floor. The camera is reported down, naming
// camera.max_change_percent, C stays the robot's (frozen and stale meanwhile), and the camera is
// up again with the light.
TEST(CameraFaults, TheLightGoingOffIsNoCoverageTheCameraIsDownMeanwhile) {
  TempDir dir;
  const auto made = run({kRenderVideo, "--out", dir / "video", "--codec", "MJPG", "--view",
                         "corner", "--max-strips", "2", "--step-mm", "20", "--dark", "30,25"});
  ASSERT_EQ(made.code, 0) << made.err;
  const json video = json::parse(made.out);
  DaemonSetup setup;
  setup.clock = "realtime";
  setup.speedup = 4;
  setup.camera = "file:" + video["video"].get<std::string>();
  setup.extra = {{"camera",
                  {{"corners", read_json(video["config"])["camera"]["corners"]},
                   {"reference", video["reference"]}}}};
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  ASSERT_EQ(error_code(client.call("subscribe", {{"topics", {"metrics", "run", "link"}}})), 0);
  wait_serial_up(client);
  const std::string id = start_run(client);
  ASSERT_FALSE(id.empty());
  std::optional<std::string> dark_message;
  bool up_after = false;
  double max_c = 0;
  std::optional<json> end;
  while (!end) {
    auto e = client.next(std::chrono::seconds(30));
    ASSERT_TRUE(e) << "the run did not end";
    if (!e->contains("method")) continue;
    const json& p = (*e)["params"];
    if ((*e)["method"] == "link" && p["link"] == "camera") {
      const std::string message = p.value("message", "");
      if (p["state"] == "down" && !dark_message &&
          message.find("camera.max_change_percent") != std::string::npos)
        dark_message = message;
      if (p["state"] == "up" && dark_message) up_after = true;
    }
    if ((*e)["method"] == "metrics" && p["run"] == id && p["C"].is_number()) {
      max_c = std::max(max_c, p["C"].get<double>());
      // While the light is off, C is marked stale. (How many metrics fall in that second
      // depends on the load: a camera thread that is behind catches up through the dark frames.)
      if (dark_message && !up_after) {
        EXPECT_EQ(p["C_stale"], true) << p.dump();
      }
    }
    if ((*e)["method"] == "run" && p["run"] == id && p["state"] != "started") end = p;
  }
  ASSERT_TRUE(dark_message) << "no camera down event naming camera.max_change_percent";
  EXPECT_NE(dark_message->find("a light switched on or off"), std::string::npos) << *dark_message;
  EXPECT_TRUE(up_after) << "the camera was not up again when the light came back";
  // Two strips of the tray, less the dark second: far from the whole floor the dark frames show.
  EXPECT_LT(max_c, video["C_true"].get<double>() + 1.0);
  const json summary = read_json(dir / ("runs/" + id + "/summary.json"));
  ASSERT_TRUE(summary["C"].is_number()) << summary.dump();
  EXPECT_LT(summary["C"].get<double>(), video["C_true"].get<double>() + 1.0) << summary.dump();
  std::printf("light off: C at most %.2f %% (the path's %.2f %%), camera down %.1f s\n", max_c,
              video["C_true"].get<double>(), summary["camera_down_s"].get<double>());
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

// A run whose camera cannot begin its map (no reference configured, and no frame to take one
// from) fails, and its record has no C: not the C the run before it ended with.
TEST(CameraFaults, ARunWhoseMapCannotBeginHasNoCNotTheLastRuns) {
  TempDir dir;
  const json video = render_one_strip(dir);
  ASSERT_FALSE(video.is_null());
  const std::string path = video["video"];
  DaemonSetup setup = paced_setup("file:" + path);
  setup.extra = {
      {"camera",
       {{"corners", read_json(video["config"])["camera"]["corners"]}, {"retry_ms", 200}}}};
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  ASSERT_EQ(error_code(client.call("subscribe", {{"topics", {"metrics", "run", "link"}}})), 0);
  const std::string first = start_run(client);
  ASSERT_FALSE(first.empty());
  std::optional<double> first_c;
  for (int i = 0; i < 200 && !first_c; ++i) {
    auto m = client.next_event("metrics", std::chrono::seconds(10));
    ASSERT_TRUE(m);
    if ((*m)["params"]["run"] == first && (*m)["params"]["C"].is_number())
      first_c = (*m)["params"]["C"].get<double>();
  }
  ASSERT_TRUE(first_c) << "the first run had no C";
  // The video ends, and the file goes: no frame for the next run's reference.
  bool down = false;
  for (int i = 0; i < 2000 && !down; ++i) {
    auto e = client.next_event("link", std::chrono::seconds(15));
    ASSERT_TRUE(e) << "the camera never went down";
    down = (*e)["params"]["link"] == "camera" && (*e)["params"]["state"] == "down";
  }
  fs::remove(path);
  ASSERT_EQ(error_code(client.call("stop")), 0);
  ASSERT_TRUE(read_json(dir / ("runs/" + first + "/summary.json"))["C"].is_number());

  const std::string second = start_run(client);
  ASSERT_FALSE(second.empty());
  std::optional<json> end;
  for (int i = 0; i < 400 && !end; ++i) {
    auto e = client.next_event("run", std::chrono::seconds(15));
    ASSERT_TRUE(e) << "the second run did not end";
    if ((*e)["params"]["run"] == second && (*e)["params"]["state"] != "started")
      end = (*e)["params"];
  }
  ASSERT_TRUE(end);
  EXPECT_EQ((*end)["state"], "failed") << end->dump();
  const json summary = read_json(dir / ("runs/" + second + "/summary.json"));
  EXPECT_TRUE(summary["C"].is_null()) << summary.dump();
  EXPECT_TRUE(summary["A_r"].is_null()) << summary.dump();
  EXPECT_FALSE(fs::exists(dir / ("runs/" + second + "/map.png"))) << "the first run's map";
  std::string log;
  EXPECT_EQ(daemon.stop(SIGTERM, &log), 0);
  // No camera.reference and none captured: the first run's reference had the robot in view.
  EXPECT_NE(log.find("reference is a frame taken at its start"), std::string::npos) << log;
}

// A camera that delivers no frame all run long measured nothing: the run's C, A_r and E are
// null, not 0 %, while A_t and A_o (from its reference) and D_m are known.
TEST(CameraFaults, ARunWithoutAFrameHasNoCNotZero) {
  TempDir dir;
  const json video = render_one_strip(dir);
  ASSERT_FALSE(video.is_null());
  DaemonSetup setup;                          // lockstep on the small tray
  setup.camera = "v4l2:" + (dir / "video9");  // never there
  setup.extra = {{"camera",
                  {{"corners", read_json(video["config"])["camera"]["corners"]},
                   {"reference", video["reference"]},
                   {"retry_ms", 100},
                   {"read_timeout_ms", 200}}}};
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  ASSERT_EQ(error_code(client.call("subscribe", {{"topics", {"metrics", "run"}}})), 0);
  const std::string id = start_run(client);
  ASSERT_FALSE(id.empty());
  int metrics = 0;
  std::optional<json> end;
  while (!end) {
    auto e = client.next(std::chrono::seconds(30));
    ASSERT_TRUE(e) << "the run did not end";
    if (!e->contains("method")) continue;
    const json& p = (*e)["params"];
    if ((*e)["method"] == "metrics" && p["run"] == id) {
      ++metrics;
      EXPECT_TRUE(p["C"].is_null() && p["A_r"].is_null() && p["E"].is_null()) << p.dump();
    }
    if ((*e)["method"] == "run" && p["run"] == id && p["state"] != "started") end = p;
  }
  EXPECT_GT(metrics, 0);
  const json summary = read_json(dir / ("runs/" + id + "/summary.json"));
  EXPECT_TRUE(summary["C"].is_null()) << summary.dump();
  EXPECT_TRUE(summary["A_r"].is_null()) << summary.dump();
  EXPECT_TRUE(summary["E"].is_null()) << summary.dump();
  EXPECT_TRUE(summary["A_t"].is_number() && summary["A_o"].is_number()) << summary.dump();
  EXPECT_GT(summary["A_o"].get<double>(), 0.0) << "the reference's blocks";
  EXPECT_TRUE(summary["D_m"].is_number()) << summary.dump();
  EXPECT_NEAR(summary["camera_down_s"].get<double>(), summary["t_s"].get<double>(), 1e-9)
      << "down all run long";
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

TEST(CameraFaults, AMissingCameraDeviceIsReportedDownAndTheRunGoesOnFromOdometry) {
  TempDir dir;
  DaemonSetup setup;
  setup.camera = "v4l2:" + (dir / "video9");  // never there
  setup.extra = {{"camera",
                  {{"corners", {{0, 0}, {639, 0}, {639, 479}, {0, 479}}},
                   {"retry_ms", 100},
                   {"read_timeout_ms", 200}}}};
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  wait_serial_up(client);
  json status;
  // Down from the start (no frame has come), and then with the reason once the capture thread's
  // first open has failed, within read_timeout_ms.
  for (int i = 0; i < 60; ++i) {
    status = client.call("status");
    const json& camera = status["result"]["link"]["camera"];
    if (camera["state"] == "down" && !camera["message"].get<std::string>().empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(status["result"]["link"]["camera"]["state"], "down") << status.dump();
  EXPECT_NE(status["result"]["link"]["camera"]["message"].get<std::string>().find("video9"),
            std::string::npos)
      << status.dump();
  std::string log;
  EXPECT_EQ(daemon.stop(SIGTERM, &log), 0);
  // Never up: a camera is up once it delivers a frame, not when its capture thread starts.
  EXPECT_EQ(log.find("camera up"), std::string::npos) << log;
}

}  // namespace
}  // namespace coverd::testing
