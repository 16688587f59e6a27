// coverd demo end to end on a small tray, and the daemon's rendered camera (camera.source
// "sim" in replay mode): C streams and rises, `map` hands out a PNG, the record gets map.png.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "daemon/daemon_fixture.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

bool is_png_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  return in && std::string(sig, 8) == std::string("\x89PNG\r\n\x1a\n", 8);
}

TEST(Demo, RunsToTheEndOnASmallWorldAndWritesItsRecord) {
  TempDir dir;
  const auto t0 = Clock::now();
  const Outcome r =
      run({kCoverd, "demo", "--world", kSmallWorld, "--out", dir / "out", "--speedup", "20"});
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("coverd demo:"), std::string::npos);  // it explains itself first
  EXPECT_NE(r.out.find("C="), std::string::npos);            // live lines
  EXPECT_NE(r.out.find("coverage map"), std::string::npos);
  std::vector<fs::path> runs;
  for (const auto& e : fs::directory_iterator(dir.path / "out"))
    if (e.is_directory()) runs.push_back(e.path());
  ASSERT_EQ(runs.size(), 1u);
  const json summary = read_json((runs[0] / "summary.json").string());
  EXPECT_EQ(summary["state"], "finished") << summary.dump();
  ASSERT_TRUE(summary["C"].is_number()) << summary.dump();
  // The lockstep run waits for the rendered camera, so C is the same under a sanitizer's
  // slowdown or a loaded machine (the camera dropped frames before: 78 % under TSan).
  EXPECT_GT(summary["C"].get<double>(), 85.0);
  EXPECT_LE(summary["C"].get<double>(), 100.0);
  ASSERT_TRUE(summary["E"].is_number());
  EXPECT_GT(summary["E"].get<double>(), 0.5);
  EXPECT_TRUE(is_png_file((runs[0] / "map.png").string()));
  EXPECT_NE(r.out.find((runs[0] / "map.png").string()), std::string::npos);
  EXPECT_GT(read_jsonl((runs[0] / "trace.jsonl").string()).size(), 100u);
  std::printf("demo on the small tray: C %.2f %%, E %.3f, %.2f s of wall time\n",
              summary["C"].get<double>(), summary["E"].get<double>(), wall_s);
}

// The number after the last `label` in the demo's output (its summary), or NaN.
double figure(const std::string& out, const std::string& label) {
  const auto at = out.rfind(label);  // the summary comes last
  if (at == std::string::npos) return std::nan("");
  return std::strtod(out.c_str() + at + label.size(), nullptr);
}

TEST(Demo, OnThePaperTrayTheCameraAgreesWithTheTruth) {
  TempDir dir;
  const auto t0 = Clock::now();
  const Outcome r = run({kCoverd, "demo", "--out", dir / "out"});  // the defaults
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const double c = figure(r.out, "coverage C"), c_true = figure(r.out, "true C");
  ASSERT_TRUE(std::isfinite(c) && std::isfinite(c_true)) << r.out;
  EXPECT_NEAR(c, c_true, 1.5) << r.out;
  EXPECT_GT(c, 90.0);
  EXPECT_LT(wall_s, 60.0);
  std::printf("demo on the paper tray: C %.2f %% (true %.2f %%) in %.1f s of wall time\n", c,
              c_true, wall_s);
}

TEST(Demo, BadUsageExitsTwo) {
  EXPECT_EQ(run({kCoverd, "demo", "--speedup", "-1"}).code, 2);
  EXPECT_EQ(run({kCoverd, "demo", "--world", "/nonexistent/world.json"}).code, 2);
  const Outcome help = run({kCoverd, "demo", "--help"});
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--out"), std::string::npos);
}

TEST(DaemonCamera, ReplayModeSimStreamsRisingCoverageAndServesTheMap) {
  TempDir dir;
  DaemonSetup setup;
  setup.camera = "sim";
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient client(daemon.socket);
  ASSERT_TRUE(client.next_event("hello", std::chrono::seconds(5)));
  // No run yet: no map.
  EXPECT_EQ(error_code(client.call("map")), -32004);
  ASSERT_EQ(error_code(client.call("subscribe", {{"topics", {"metrics", "run"}}})), 0);
  for (int i = 0; i < 100; ++i) {
    const json s = client.call("status")["result"];
    if (s["link"]["serial"]["state"] == "up" && s["link"]["camera"]["state"] == "up") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(client.call("status")["result"]["link"]["camera"]["state"], "up");
  const json started = client.call("start", {{"name", "camera"}});
  ASSERT_EQ(error_code(started), 0) << started.dump();
  const std::string run = started["result"]["run"];

  std::vector<json> metrics;
  std::optional<json> end;
  bool mid_run_map = false;
  const auto t0 = Clock::now();
  while (!end && Clock::now() - t0 < std::chrono::seconds(30)) {
    std::optional<json> m;
    if (!client.events.empty()) {  // what came in while call() waited for its answer
      m = std::move(client.events.front());
      client.events.erase(client.events.begin());
    } else {
      m = client.next(std::chrono::seconds(10));
    }
    ASSERT_TRUE(m) << "the event stream stalled";
    if (!m->contains("method")) continue;
    const json p = (*m)["params"];
    if ((*m)["method"] == "metrics") metrics.push_back(p);
    if ((*m)["method"] == "run" && p["state"] != "started") end = p;
    if (!end && !mid_run_map && metrics.size() == 3) {
      // A map while the run goes on (events that arrive meanwhile are skipped by call()).
      const json map = client.call("map");
      ASSERT_EQ(error_code(map), 0) << map.dump();
      EXPECT_EQ(map["result"]["png_base64"].get<std::string>().rfind("iVBORw0KGgo", 0), 0u);
      mid_run_map = true;
    }
  }
  ASSERT_TRUE(end) << "the run did not end within 30 s";
  EXPECT_EQ((*end)["state"], "finished") << end->dump();
  ASSERT_GE(metrics.size(), 3u);
  std::vector<double> c;
  for (const auto& m : metrics) {
    ASSERT_TRUE(m["A_t"].is_number() && m["A_o"].is_number()) << m.dump();
    // Before the run's map has its first frame nothing is measured: C, A_r and E are null (not
    // 0 %), and only then.
    if (c.empty() && m["C"].is_null()) {
      EXPECT_TRUE(m["A_r"].is_null() && m["E"].is_null()) << m.dump();
      continue;
    }
    ASSERT_TRUE(m["C"].is_number()) << m.dump();
    if (m["C"].get<double>() > 0) {  // C = 0 leaves E null
      ASSERT_TRUE(m["E"].is_number()) << m.dump();
    }
    ASSERT_TRUE(m["A_r"].is_number()) << m.dump();
    c.push_back(m["C"]);
  }
  ASSERT_GE(c.size(), 3u);
  for (std::size_t i = 1; i < c.size(); ++i) EXPECT_GE(c[i], c[i - 1]) << "at " << i;
  EXPECT_GT(c.back(), c.front() + 20.0);
  // The run waits for the renderer and the coverage map, however slow they are (a sanitizer's
  // 5-15 times): no frame is dropped, so C is what the normal build measures (it ended at
  // 84.9 % against 94.9 % under ASan on a loaded machine while frames were dropped).
  EXPECT_GT(c.back(), 85.0);
  const double c_end = metrics.back()["C"], d_a = metrics.back()["D_a"],
               d_m = metrics.back()["D_m"];
  EXPECT_NEAR(metrics.back()["E"].get<double>(), d_a / (d_m * c_end / 100.0), 1e-9);

  const json map = client.call("map");
  ASSERT_EQ(error_code(map), 0) << map.dump();
  const std::string png = map["result"]["png_base64"];
  EXPECT_EQ(png.rfind("iVBORw0KGgo", 0), 0u);
  EXPECT_GT(png.size(), 1000u);
  const std::string record = dir / ("runs/" + run);
  for (int i = 0; i < 100 && !fs::exists(record + "/map.png"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(is_png_file(record + "/map.png"));
  const json summary = read_json(record + "/summary.json");
  EXPECT_TRUE(summary["C"].is_number());
  std::printf("replay mode with the rendered camera: C %.2f %% in %zu metrics events\n", c_end,
              metrics.size());
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

}  // namespace
}  // namespace coverd::testing
