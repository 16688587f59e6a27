// The camera thread (CameraFeed) on its own: a rendered camera driven by a scripted true pose,
// its events posted to the io_context, the map it draws, map.png at the run's end, and what a
// real camera without corners is told.

#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <thread>
#include <vector>

#include "camera/renderer.hpp"
#include "camera/setup.hpp"
#include "config/builtin_world.hpp"
#include "config/error.hpp"
#include "config/world.hpp"
#include "daemon/service/camera_feed.hpp"

namespace coverd::daemon {
namespace {

namespace fs = std::filesystem;

// Serves the io_context until `pred` holds or 5 s passed.
template <class Pred>
bool run_until(asio::io_context& io, Pred pred) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!pred() && std::chrono::steady_clock::now() < end) {
    io.restart();
    io.poll();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return pred();
}

TEST(CameraFeed, RendersTheTruePoseIntoTheMapAndWritesItsPng) {
  const fs::path dir = fs::temp_directory_path() / ("coverd-feed-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  asio::io_context io(1);
  CameraFeedOptions o;
  o.config.camera.source = "sim";
  o.world = config::load_world(COVERD_SOURCE_DIR "/tests/daemon/small-tray.json");
  CameraFeed feed(io.get_executor(), o);

  std::mutex m;
  TruePosition pose{0.0, 0.035, 0.035};
  feed.set_true_position([&]() -> std::optional<TruePosition> {
    std::lock_guard lock(m);
    return pose;
  });
  std::vector<CoverageAreas> areas;
  std::vector<bool> links;
  feed.start({[&](const CoverageAreas& a) { areas.push_back(a); },
              [&](bool up, const std::string&) { links.push_back(up); }});
  ASSERT_TRUE(run_until(io, [&] { return !links.empty(); }));
  EXPECT_TRUE(links.front());
  EXPECT_EQ(feed.link_state(), "up");

  bool begun = false;
  feed.begin_run([&](std::error_code ec, const std::string& why) {
    EXPECT_FALSE(ec) << why;
    begun = true;
  });
  ASSERT_TRUE(run_until(io, [&] { return begun; }));
  // Drive along y = 0.035 from x = 0.035 to 0.165 over 2 s of simulated time, one pose a
  // frame. Each waits for the map to come within two frames of it (behind(), as a lockstep run
  // does), so a loaded machine skips no stretch of the path; the first for its first frame.
  const auto set_pose = [&](const TruePosition& p) {
    std::lock_guard lock(m);
    pose = p;
  };
  set_pose({0.0, 0.035, 0.035});
  ASSERT_TRUE(run_until(io, [&] { return !areas.empty() && areas.back().covered_px > 0.0; }));
  for (int i = 1; i <= 40; ++i) {
    set_pose({0.05 * i, 0.035 + 0.13 * i / 40.0, 0.035});
    ASSERT_TRUE(run_until(io, [&] { return !feed.behind(); })) << "pose " << i;
  }
  // Held at the end for a few frames more: the last pose is in the map, not two frames short.
  set_pose({2.2, 0.165, 0.035});
  ASSERT_TRUE(run_until(io, [&] { return !feed.behind(); }));
  set_pose({2.4, 0.165, 0.035});
  ASSERT_TRUE(run_until(io, [&] { return !feed.behind(); }));
  const std::string png = (dir / "map.png").string();
  bool ended = false;
  std::optional<CoverageAreas> final_areas;
  feed.end_run(png,
               [&](std::error_code ec, const std::string& why, std::optional<CoverageAreas> final) {
                 EXPECT_FALSE(ec) << why;
                 final_areas = final;
                 ended = true;
               });
  ASSERT_TRUE(run_until(io, [&] { return ended; }));
  ASSERT_FALSE(areas.empty());
  const CoverageAreas& last = areas.back();
  // The end's areas are the map's as written, the last posted ones.
  ASSERT_TRUE(final_areas);
  EXPECT_EQ(final_areas->covered_px, last.covered_px);
  EXPECT_EQ(final_areas->total_px, last.total_px);
  EXPECT_EQ(last.total_px, 512.0 * 512.0);
  EXPECT_EQ(last.obstacle_px, 0.0);
  // A strip 0.183 m long (the path plus the disc) and 0.053 m wide of a 0.2 m square: 24 %.
  const double c = 100.0 * last.covered_px / last.total_px;
  EXPECT_NEAR(c, 100.0 * (0.13 * 0.053 + 3.14159 * 0.0265 * 0.0265) / 0.04, 2.0);
  std::ifstream in(png, std::ios::binary);
  char sig[4] = {};
  in.read(sig, 4);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");

  std::vector<unsigned char> bytes;
  bool got = false;
  feed.map_png(1 << 20, [&](std::error_code ec, const std::string& why,
                            std::vector<unsigned char> b, int shrink) {
    EXPECT_FALSE(ec) << why;
    EXPECT_EQ(shrink, 1);
    bytes = std::move(b);
    got = true;
  });
  ASSERT_TRUE(run_until(io, [&] { return got; }));
  ASSERT_GT(bytes.size(), 8u);
  EXPECT_EQ(bytes[1], 'P');
  feed.stop();
  fs::remove_all(dir);
}

TEST(CameraFeed, ARealCameraNeedsCorners) {
  asio::io_context io(1);
  CameraFeedOptions o;
  o.config.camera.source = "v4l2:/dev/video99";
  EXPECT_THROW(CameraFeed(io.get_executor(), o), config::InputError);
}

// A real camera's corners are checked against its frame when the daemon starts, naming the key,
// not at the first run ("cannot map the camera's frames").
TEST(CameraFeed, ARealCamerasCornersLieInsideItsFrame) {
  asio::io_context io(1);
  CameraFeedOptions o;
  o.config.source = "c.json";
  o.config.camera.source = "v4l2:/dev/video99";
  o.config.camera.corners =
      std::array<std::array<double, 2>, 4>{{{10, 470}, {700, 470}, {630, 10}, {10, 10}}};
  try {
    CameraFeed feed(io.get_executor(), o);
    ADD_FAILURE() << "a corner at x 700 of a 640 x 480 camera was taken";
  } catch (const config::InputError& e) {
    EXPECT_EQ(e.key(), "camera.corners");
    EXPECT_NE(std::string(e.what()).find("outside the 640 x 480 frame"), std::string::npos)
        << e.what();
  }
}

// A video file's corners are checked at start too, without a reference: against the video's
// own frame when the file is there, and for their shape when it is not yet. (They were only
// checked against a reference, and every run then failed at its start.)
TEST(CameraFeed, AVideoFilesCornersAreCheckedAtStartWithoutAReference) {
  const fs::path dir = fs::temp_directory_path() / ("coverd-vid-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string video = (dir / "run.avi").string();
  {
    cv::VideoWriter w(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                      {320, 240});
    for (int i = 0; i < 5; ++i) w.write(cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(128)));
  }
  ASSERT_EQ(camera::video_frame_size(video), cv::Size(320, 240));
  EXPECT_TRUE(camera::video_frame_size((dir / "none.avi").string()).empty());
  asio::io_context io(1);
  const auto expect_refused = [&](const std::string& source, const std::array<double, 8>& c,
                                  const std::string& words) {
    CameraFeedOptions o;
    o.config.source = "c.json";
    o.config.camera.source = source;
    o.config.camera.corners = std::array<std::array<double, 2>, 4>{
        {{c[0], c[1]}, {c[2], c[3]}, {c[4], c[5]}, {c[6], c[7]}}};
    try {
      CameraFeed feed(io.get_executor(), o);
      ADD_FAILURE() << source << ": corners taken";
    } catch (const config::InputError& e) {
      EXPECT_EQ(e.key(), "camera.corners") << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  // x 600 lies outside the video's 320 x 240 (inside the default camera.width 640).
  expect_refused("file:" + video, {10, 230, 600, 230, 310, 10, 10, 10}, "outside the 320 x 240");
  // Crossed, for a video still to come.
  expect_refused("file:" + (dir / "later.avi").string(), {10, 230, 310, 10, 310, 230, 10, 10},
                 "convex");
  CameraFeedOptions fine;
  fine.config.camera.source = "file:" + video;
  fine.config.camera.corners =
      std::array<std::array<double, 2>, 4>{{{10, 230}, {310, 230}, {310, 10}, {10, 10}}};
  EXPECT_NO_THROW(CameraFeed(io.get_executor(), fine));
  fs::remove_all(dir);
}

// A camera delivers camera.width x camera.height, and so does the rendered one: a reference of
// another size would map none of its frames (the link went up and down at the frame rate, C
// stayed 0), so it is a bad config.
TEST(CameraFeed, ACamerasReferenceHasTheCamerasFrameSize) {
  const fs::path dir = fs::temp_directory_path() / ("coverd-ref-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string small = (dir / "small.png").string();
  cv::imwrite(small, cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(128)));
  asio::io_context io(1);
  for (const char* source : {"v4l2:/dev/video99", "sim"}) {
    CameraFeedOptions o;
    o.config.source = "c.json";
    o.config.camera.source = source;
    o.config.camera.reference = small;
    o.config.camera.corners =
        std::array<std::array<double, 2>, 4>{{{10, 230}, {310, 230}, {310, 10}, {10, 10}}};
    try {
      CameraFeed feed(io.get_executor(), o);
      ADD_FAILURE() << source << ": a 320 x 240 reference for a 640 x 480 camera was taken";
    } catch (const config::InputError& e) {
      EXPECT_EQ(e.key(), "camera.reference") << source;
      const std::string what = e.what();
      EXPECT_NE(what.find("small.png is 320 x 240"), std::string::npos) << what;
      EXPECT_NE(what.find("640 x 480"), std::string::npos) << what;
    }
  }
  fs::remove_all(dir);
}

// The `reference` request takes a frame as the new reference: it is the one the next run maps
// with, even where camera.reference names a file (it used to be taken, answered "captured", and
// left unused). Here the file is all black, so only the captured frame shows the red blocks.
TEST(CameraFeed, AReferenceCapturedOnRequestWinsOverTheConfiguredFile) {
  const fs::path dir = fs::temp_directory_path() / ("coverd-cap-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  camera::RenderSettings rs;
  rs.corners = camera::default_corners();
  camera::Renderer renderer(config::paper_tray(), rs);
  const std::string video = (dir / "run.avi").string();
  {
    cv::VideoWriter w(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                      {rs.frame_w, rs.frame_h});
    for (int i = 0; i < 50; ++i) w.write(renderer.frame(0.05 + 0.002 * i, 0.05));
  }
  const std::string black = (dir / "black.png").string();
  cv::imwrite(black, cv::Mat(rs.frame_h, rs.frame_w, CV_8UC3, cv::Scalar::all(0)));

  asio::io_context io(1);
  CameraFeedOptions o;
  o.config.camera.source = "file:" + video;
  o.config.camera.reference = black;
  std::array<std::array<double, 2>, 4> corners{};
  for (int k = 0; k < 4; ++k) corners[k] = {rs.corners[k].x(), rs.corners[k].y()};
  o.config.camera.corners = corners;
  o.world = config::paper_tray();
  CameraFeed feed(io.get_executor(), o);
  std::vector<CoverageAreas> areas;
  feed.start({[&](const CoverageAreas& a) { areas.push_back(a); }, nullptr});
  std::optional<std::error_code> captured, begun;
  feed.capture_reference([&](std::error_code ec, const std::string&) { captured = ec; });
  ASSERT_TRUE(run_until(io, [&] { return captured.has_value(); }));
  EXPECT_FALSE(*captured);
  feed.begin_run([&](std::error_code ec, const std::string&) { begun = ec; });
  ASSERT_TRUE(run_until(io, [&] { return begun.has_value() && !areas.empty(); }));
  EXPECT_FALSE(*begun);
  EXPECT_GT(areas.back().obstacle_px, 0.0) << "the run mapped with the black file";
  feed.stop();
  fs::remove_all(dir);
}

TEST(CameraFeed, SimWithoutAnEmulatorSaysSoAndFailsTheRun) {
  asio::io_context io(1);
  CameraFeedOptions o;
  o.config.camera.source = "sim";
  o.world = config::load_world(COVERD_SOURCE_DIR "/tests/daemon/small-tray.json");
  CameraFeed feed(io.get_executor(), o);
  std::string message;
  feed.start({nullptr, [&](bool up, const std::string& m) {
                EXPECT_FALSE(up);
                message = m;
              }});
  ASSERT_TRUE(run_until(io, [&] { return !message.empty(); }));
  EXPECT_NE(message.find("emulator"), std::string::npos) << message;
  std::optional<std::error_code> result;
  feed.begin_run([&](std::error_code ec, const std::string&) { result = ec; });
  ASSERT_TRUE(run_until(io, [&] { return result.has_value(); }));
  EXPECT_TRUE(*result);
}

}  // namespace
}  // namespace coverd::daemon
