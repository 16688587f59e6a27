// The frame sources without hardware: V4L2's failures, video files (colour and luma), the
// renderer, none; and the renderer's picture.

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>

#include "camera/coverage_map.hpp"
#include "camera/frame_source.hpp"
#include "camera/map_image.hpp"
#include "camera/renderer.hpp"
#include "config/builtin_world.hpp"
#include "scenes.hpp"

namespace coverd::camera {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string temp_path(const std::string& name) {
  return (fs::temp_directory_path() / ("coverd-" + std::to_string(::getpid()) + "-" + name))
      .string();
}

TEST(V4l2Source, AMissingDeviceIsReportedQuicklyAndRetried) {
  V4l2Settings s;
  s.device = "/dev/video-coverd-none";
  s.read_timeout_ms = 3000;
  s.retry_ms = 20;
  V4l2Source source(s);
  EXPECT_EQ(source.describe(), "v4l2:/dev/video-coverd-none");
  cv::Mat frame;
  const auto t0 = Clock::now();
  const ReadResult r = source.read(frame);
  EXPECT_EQ(r.status, ReadStatus::unavailable);
  EXPECT_NE(r.message.find("there is no /dev/video-coverd-none (unplugged?)"), std::string::npos)
      << r.message;
  EXPECT_LT(Clock::now() - t0, std::chrono::milliseconds(2500));  // not the whole timeout
  // Still missing on the next attempts: reported again, never a frame.
  for (int i = 0; i < 3; ++i) EXPECT_EQ(source.read(frame).status, ReadStatus::unavailable);
  EXPECT_TRUE(frame.empty());
}

// The first read of a V4L2 source on `device`.
ReadResult first_read(const std::string& device) {
  V4l2Settings s;
  s.device = device;
  s.read_timeout_ms = 3000;
  V4l2Source source(s);
  cv::Mat frame;
  return source.read(frame);
}

TEST(V4l2Source, AFileThatIsNoCameraIsReported) {
  const ReadResult r = first_read("/dev/null");
  EXPECT_EQ(r.status, ReadStatus::unavailable);
  EXPECT_NE(r.message.find("/dev/null is no V4L2 device"), std::string::npos) << r.message;
}

TEST(V4l2Source, APathThatIsNoDeviceIsNamedAsSuch) {
  const ReadResult r = first_read(COVERD_SOURCE_DIR "/README.md");
  EXPECT_EQ(r.status, ReadStatus::unavailable);
  EXPECT_NE(r.message.find("README.md is not a device"), std::string::npos) << r.message;
}

TEST(OpenSource, FromTheConfiguration) {
  config::CameraConfig c;
  c.source = "none";
  auto none = open_source(c);
  cv::Mat frame;
  EXPECT_EQ(none->read(frame).status, ReadStatus::end);
  EXPECT_EQ(none->describe(), "none");
  c.source = "file:/nonexistent/run.avi";
  try {
    open_source(c);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/run.avi"), std::string::npos);
  }
  c.source = "sim";
  EXPECT_THROW(open_source(c), std::runtime_error);
  c.source = "v4l2:/dev/video-coverd-none";
  c.read_timeout_ms = 2000;
  auto v4l2 = open_source(c);
  EXPECT_EQ(v4l2->describe(), "v4l2:/dev/video-coverd-none");
  EXPECT_EQ(v4l2->read(frame).status, ReadStatus::unavailable);
}

// A stalled camera holds one read for camera.read_timeout_ms, rounded up to OpenCV's seconds,
// not for OpenCV's 10 s; a value the environment gives is kept.
TEST(V4l2Source, TheDeviceWaitIsBoundedByTheReadTimeout) {
  const char* name = "OPENCV_VIDEOIO_V4L_SELECT_TIMEOUT";
  const char* before = std::getenv(name);
  const std::optional<std::string> saved =
      before ? std::optional<std::string>(before) : std::nullopt;
  ::unsetenv(name);
  bound_v4l2_frame_wait(2000);
  EXPECT_STREQ(std::getenv(name), "2");
  ::unsetenv(name);
  bound_v4l2_frame_wait(2001);
  EXPECT_STREQ(std::getenv(name), "3");
  ::unsetenv(name);
  bound_v4l2_frame_wait(10);
  EXPECT_STREQ(std::getenv(name), "1");
  ::unsetenv(name);
  bound_v4l2_frame_wait(60000);
  EXPECT_STREQ(std::getenv(name), "10") << "never longer than OpenCV's own wait";
  ::setenv(name, "5", 1);
  bound_v4l2_frame_wait(2000);
  EXPECT_STREQ(std::getenv(name), "5");
  if (saved) {
    ::setenv(name, saved->c_str(), 1);
  } else {
    ::unsetenv(name);
  }
}

TEST(FileSource, ColourOrLumaFromAMotionJpegFile) {
  RenderSettings rs;
  rs.corners = default_corners();
  Renderer renderer(config::paper_tray(), rs);
  const std::string video = temp_path("luma.avi");
  {
    cv::VideoWriter w(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                      {640, 480});
    for (int i = 0; i < 5; ++i) w.write(renderer.frame(0.1 + 0.01 * i, 0.1));
  }
  FileSource colour(video);
  FileSource luma(video, true);
  EXPECT_EQ(colour.describe(), "file:" + video);
  cv::Mat c, l, grey;
  int frames = 0;
  while (colour.read(c).status == ReadStatus::frame) {
    ASSERT_EQ(luma.read(l).status, ReadStatus::frame);
    ASSERT_EQ(c.type(), CV_8UC3);
    ASSERT_EQ(l.type(), CV_8UC1);
    ASSERT_EQ(l.size(), c.size());
    cv::cvtColor(c, grey, cv::COLOR_BGR2GRAY);
    // JPEG's Y is eq. (1): the two differ by rounding only.
    EXPECT_LT(cv::norm(l, grey, cv::NORM_L1) / static_cast<double>(l.total()), 1.5);
    ++frames;
  }
  EXPECT_EQ(frames, 5);
  EXPECT_EQ(luma.read(l).status, ReadStatus::end);
  fs::remove(video);
}

TEST(FileSource, LumaFallsBackToColourForOtherFormats) {
  const std::string video = temp_path("ffv1.mkv");
  {
    cv::VideoWriter w(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 25,
                      {64, 48});
    for (int i = 0; i < 3; ++i) w.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(10, 20, 30 * i)));
  }
  FileSource source(video, true);
  cv::Mat f;
  int frames = 0;
  while (source.read(f).status == ReadStatus::frame) {
    EXPECT_EQ(f.type(), CV_8UC3);
    ++frames;
  }
  EXPECT_EQ(frames, 3);
  fs::remove(video);
}

TEST(RenderedSource, FramesUntilThePositionsEnd) {
  RenderSettings rs;
  rs.corners = default_corners();
  int left = 3;
  RenderedSource source(config::paper_tray(), rs, [&]() -> std::optional<Eigen::Vector2d> {
    if (left-- == 0) return std::nullopt;
    return Eigen::Vector2d(0.2, 0.1);
  });
  cv::Mat f;
  for (int i = 0; i < 3; ++i) {
    ASSERT_EQ(source.read(f).status, ReadStatus::frame);
    EXPECT_EQ(f.size(), cv::Size(640, 480));
    EXPECT_EQ(f.type(), CV_8UC3);
  }
  EXPECT_EQ(source.read(f).status, ReadStatus::end);
}

// The robot is a 53 mm disc where it stands, dark against the floor; the reference has none.
TEST(Renderer, TheRobotIsADiscOfItsDiameterWhereItStands) {
  RenderSettings rs;
  rs.corners = testing::view("above");
  Renderer renderer(config::paper_tray(), rs);
  MapSettings s;
  s.corners = rs.corners;
  CoverageMap map(s, renderer.reference());
  map.add_frame(renderer.reference());
  EXPECT_EQ(map.areas().covered_px, 0u);  // noise and flicker alone cover nothing
  map.add_frame(renderer.frame(0.40, 0.10));
  const double px_m = 0.75 / 512;
  const double disc_px = 3.14159265 * 0.0265 * 0.0265 / (px_m * px_m);
  EXPECT_NEAR(static_cast<double>(map.areas().covered_px), disc_px, 0.05 * disc_px);
  // Its centre: map column x / px_m, row (0.75 - y) / px_m.
  EXPECT_EQ(map.covered().at<std::uint8_t>(static_cast<int>((0.75 - 0.10) / px_m),
                                           static_cast<int>(0.40 / px_m)),
            255);
  EXPECT_EQ(map.covered().at<std::uint8_t>(static_cast<int>((0.75 - 0.30) / px_m),
                                           static_cast<int>(0.40 / px_m)),
            0);
}

TEST(Renderer, RejectsCornersOutsideTheFrame) {
  RenderSettings rs;
  rs.corners = default_corners();
  rs.corners[1] = {900, 400};
  EXPECT_THROW(Renderer(config::paper_tray(), rs), std::invalid_argument);
}

// A YUYV camera's frames and a reference read from it in colour are on one luma scale: the raw Y
// plane (video range) was up to 20 levels off the reference's, more where the colour clips, so
// a still floor differed from itself by more than a low camera.threshold.
TEST(Yuyv, TheLumaOfAFrameMatchesTheLumaOfTheSameFrameInColour) {
  cv::Mat yuyv(6, 256, CV_8UC2);
  for (int r = 0; r < yuyv.rows; ++r)
    for (int c = 0; c < yuyv.cols; ++c) {
      // Row 0 grey; the others with chroma, up to vivid colours that clip (U on even pixels,
      // V on odd ones, as YUYV pairs them).
      const int chroma = r == 0 ? 128 : (c % 2 == 0 ? 20 + 40 * r : 250 - 45 * r);
      yuyv.at<cv::Vec2b>(r, c) = {static_cast<std::uint8_t>(c), static_cast<std::uint8_t>(chroma)};
    }
  cv::Mat luma_plane, bgr;
  yuyv_luma(yuyv, luma_plane);
  cv::cvtColor(yuyv, bgr, cv::COLOR_YUV2BGR_YUYV);
  ASSERT_EQ(luma_plane.type(), CV_8UC1);
  int worst = 0;
  for (int r = 0; r < yuyv.rows; ++r)
    for (int c = 0; c < yuyv.cols; ++c) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(r, c);
      worst = std::max(worst, std::abs(luma_plane.at<std::uint8_t>(r, c) - luma(p[0], p[1], p[2])));
    }
  EXPECT_EQ(worst, 0);
  EXPECT_EQ(luma_plane.at<std::uint8_t>(0, 16), 0);     // video black
  EXPECT_EQ(luma_plane.at<std::uint8_t>(0, 235), 255);  // video white
}

// The paper's tray under the default camera, and a map of it `w` x `h` pixels.
struct TrayMap {
  TrayMap(int w, int h)
      : renderer(config::paper_tray(), render_settings()),
        map(map_settings(w, h), renderer.reference()) {}
  static RenderSettings render_settings() {
    RenderSettings rs;
    rs.corners = default_corners();
    return rs;
  }
  static MapSettings map_settings(int w, int h) {
    MapSettings s;
    s.corners = default_corners();
    s.map_w = w;
    s.map_h = h;
    return s;
  }
  Renderer renderer;
  CoverageMap map;
};

TEST(MapImage, ThreeColoursAndACaption) {
  TrayMap tray(256, 200);
  CoverageMap& map = tray.map;
  map.add_frame(tray.renderer.frame(0.1, 0.1));
  const cv::Mat image = map_image(map);
  EXPECT_EQ(image.rows, 200 + kCaptionPx);
  EXPECT_GE(image.cols, 256);
  EXPECT_EQ(image.at<cv::Vec3b>(200 - static_cast<int>(0.1 / 0.75 * 200),
                                static_cast<int>(0.1 / 0.75 * 256)),
            kCoveredColour);
  EXPECT_EQ(image.at<cv::Vec3b>(5, 5), kObstacleColour);  // the separator, far side
  EXPECT_EQ(image.at<cv::Vec3b>(199, 255), kMissedColour);
  const auto png = map_png(map);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png[1], 'P');
  EXPECT_THROW(write_map_png(map, "/nonexistent/dir/map.png"), std::runtime_error);
}

// A map's PNG bounded for a reply line: shrunk until it fits, still in the three colours, with
// the whole map's figures in the caption.
TEST(MapImage, APngOverItsBudgetComesShrunkInTheSameColours) {
  TrayMap tray(1024, 1024);
  CoverageMap& map = tray.map;
  for (int k = 0; k < 60; ++k)  // a scatter of visits: many colour runs a row
    map.add_frame(tray.renderer.frame(0.05 + 0.011 * k, 0.05 + 0.4 * ((k * 7) % 11) / 11.0));
  const auto whole = map_png(map);
  int shrink = 1;
  const auto fits = map_png_within(map, whole.size() + 1, shrink);
  EXPECT_EQ(shrink, 1);
  EXPECT_EQ(fits, whole);
  // The caption (its anti-aliased text) is some 14 kB of any size: a budget of two thirds.
  const std::size_t budget = whole.size() * 2 / 3;
  shrink = 1;
  const auto small = map_png_within(map, budget, shrink);
  EXPECT_GT(shrink, 1);
  EXPECT_LE(small.size(), budget);
  const cv::Mat image = cv::imdecode(small, cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty());
  EXPECT_EQ(image.rows, 1024 / shrink + kCaptionPx);
  for (int r = 0; r < 1024 / shrink; ++r)
    for (int c = 0; c < 1024 / shrink; ++c) {
      const auto px = image.at<cv::Vec3b>(r, c);
      ASSERT_TRUE(px == kCoveredColour || px == kObstacleColour || px == kMissedColour)
          << "pixel " << r << ", " << c;
    }
  EXPECT_EQ(map_image(map, shrink).rows, image.rows);
  int from = 16;  // begun from a later shrink, it stays there
  EXPECT_LE(map_png_within(map, budget, from).size(), budget);
  EXPECT_EQ(from, 16);
  // Tried down to 64 pixels a side, however far the first guess would jump.
  shrink = 1;
  try {
    map_png_within(map, 100, shrink);
    ADD_FAILURE() << "no map is that small";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("64 pixels a side"), std::string::npos) << e.what();
  }
  EXPECT_EQ(shrink, 1024 / kMinShrunkSidePx);
}

}  // namespace
}  // namespace coverd::camera
