// The fast map against the whole-frame OpenCV pipeline: the same sampling, the same map.

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "camera/baseline.hpp"
#include "camera/coverage_map.hpp"
#include "camera/renderer.hpp"
#include "config/builtin_world.hpp"
#include "scenes.hpp"

namespace coverd::camera {
namespace {

// The sample table agrees with cv::warpPerspective's nearest neighbour, pixel for pixel: warp an
// image whose every pixel holds its own index.
void expect_table_matches_warp(const MapSettings& s, int fw, int fh) {
  cv::Mat index(fh, fw, CV_32FC1);  // integers up to 2^24 are exact in float
  for (int y = 0; y < fh; ++y)
    for (int x = 0; x < fw; ++x) index.at<float>(y, x) = static_cast<float>(y * fw + x);
  const Eigen::Matrix3d m = map_to_frame(s.corners, s.map_w, s.map_h);
  cv::Mat mm(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) mm.at<double>(r, c) = m(r, c);
  cv::Mat warped;
  cv::warpPerspective(index, warped, mm, {s.map_w, s.map_h},
                      cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, -1);
  const auto table = sample_table(s, fw, fh);
  std::size_t differ = 0;
  for (int r = 0; r < s.map_h; ++r)
    for (int c = 0; c < s.map_w; ++c)
      differ += static_cast<int>(warped.at<float>(r, c)) != table[r * s.map_w + c];
  EXPECT_EQ(differ, 0u) << s.map_w << " x " << s.map_h;
}

TEST(CoverageMap, SampleTableIsWarpPerspectivesNearestNeighbour) {
  for (const char* v : {"oblique", "above", "corner"}) {
    MapSettings s;
    s.corners = testing::view(v);
    expect_table_matches_warp(s, 640, 480);
    s.map_w = 300;
    s.map_h = 123;
    expect_table_matches_warp(s, 640, 480);
    s.map_w = 1024;
    s.map_h = 1024;
    expect_table_matches_warp(s, 640, 480);
    s.map_w = 7;
    s.map_h = 1;
    expect_table_matches_warp(s, 640, 480);
  }
  // Integer corners spanning exactly the map's size: the case where rounding meets ties.
  MapSettings s;
  s.corners = {Eigen::Vector2d(0, 511), Eigen::Vector2d(511, 511), Eigen::Vector2d(511, 0),
               Eigen::Vector2d(0, 0)};
  expect_table_matches_warp(s, 512, 512);
  s.corners = {Eigen::Vector2d(0, 255), Eigen::Vector2d(255, 255), Eigen::Vector2d(255, 0),
               Eigen::Vector2d(0, 0)};
  expect_table_matches_warp(s, 640, 480);
}

TEST(CoverageMap, LumaIsCvtColorsGrey) {
  cv::Mat bgr(64, 64 * 64, CV_8UC3);
  cv::randu(bgr, 0, 256);
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const auto p = bgr.at<cv::Vec3b>(y, x);
      ASSERT_EQ(luma(p[0], p[1], p[2]), grey.at<std::uint8_t>(y, x));
    }
  // Eq. (1)'s weights.
  EXPECT_EQ(luma(0, 0, 255), 76);   // 0.2989 x 255
  EXPECT_EQ(luma(0, 255, 0), 150);  // 0.5870 x 255
  EXPECT_EQ(luma(255, 0, 0), 29);   // 0.1140 x 255
}

void expect_same_maps(const MapSettings& s, const std::vector<testing::PathStep>& path,
                      bool grey_frames) {
  const config::World world = config::paper_tray();
  RenderSettings rs;
  rs.corners = s.corners;
  rs.seed = 5;
  Renderer renderer(world, rs);
  const cv::Mat reference = renderer.reference();
  CoverageMap fast(s, reference);
  BaselineMap slow(s, reference);
  ASSERT_EQ(cv::countNonZero(fast.obstacles() != slow.obstacles()), 0);
  ASSERT_EQ(fast.areas().obstacle_px, slow.areas().obstacle_px);
  std::size_t examined = 0;
  cv::Mat frame, grey;
  for (const auto& step : path) {
    renderer.frame(step.position_m.x(), step.position_m.y(), frame);
    if (grey_frames) cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    fast.add_frame(grey_frames ? grey : frame);
    slow.add_frame(grey_frames ? grey : frame);
    examined += fast.examined_px();
    ASSERT_EQ(fast.areas().covered_px, slow.areas().covered_px) << "frame " << fast.frames();
  }
  EXPECT_EQ(cv::countNonZero(fast.covered() != slow.covered()), 0);
  EXPECT_DOUBLE_EQ(fast.areas().coverage_percent, slow.areas().coverage_percent);
  EXPECT_GT(fast.areas().covered_px, 1000u);
  // What the cost follows: a window around the robot, not the map.
  const double per_frame = static_cast<double>(examined) / static_cast<double>(path.size());
  EXPECT_LT(per_frame, 0.1 * s.map_w * s.map_h) << per_frame;
}

TEST(CoverageMap, SameMapAsTheWholeFramePipeline) {
  const config::World world = config::paper_tray();
  testing::PathPlan plan;
  plan.step_m = 0.006;
  plan.max_strips = 2;
  const auto path = testing::strip_path(world, 0.0265, plan);
  for (const char* v : {"oblique", "corner"}) {
    MapSettings s;
    s.corners = testing::view(v);
    expect_same_maps(s, path, false);
  }
}

TEST(CoverageMap, SameMapForLumaFramesAndEachPolarity) {
  const config::World world = config::paper_tray();
  testing::PathPlan plan;
  plan.step_m = 0.008;
  plan.max_strips = 2;
  const auto path = testing::strip_path(world, 0.0265, plan);
  for (const auto polarity : {Polarity::absolute, Polarity::darker}) {
    MapSettings s;
    s.corners = testing::view("above");
    s.map_w = 400;
    s.map_h = 300;
    s.polarity = polarity;
    expect_same_maps(s, path, polarity == Polarity::darker);
  }
}

// The paper's tray rendered in the oblique view, and map settings for that view.
struct ObliqueTray {
  ObliqueTray()
      : renderer(config::paper_tray(), render_settings()), reference(renderer.reference()) {
    settings.corners = testing::view("oblique");
  }
  static RenderSettings render_settings() {
    RenderSettings rs;
    rs.corners = testing::view("oblique");
    return rs;
  }
  Renderer renderer;
  cv::Mat reference;
  MapSettings settings;
};

TEST(CoverageMap, LighterPolaritySeesNothingOfADarkRobot) {
  ObliqueTray tray;
  Renderer& renderer = tray.renderer;
  MapSettings s = tray.settings;
  s.polarity = Polarity::lighter;
  CoverageMap map(s, renderer.reference());
  for (int i = 0; i < 20; ++i) map.add_frame(renderer.frame(0.1 + 0.01 * i, 0.1));
  EXPECT_EQ(map.areas().covered_px, 0u);
  s.polarity = Polarity::darker;
  CoverageMap dark(s, renderer.reference());
  for (int i = 0; i < 20; ++i) dark.add_frame(renderer.frame(0.1 + 0.01 * i, 0.1));
  EXPECT_GT(dark.areas().covered_px, 1000u);
}

// The robot carried across the tray, and a second dark thing appearing far from it: the window
// loses nothing that stays in view.
TEST(CoverageMap, FindsTheRobotAfterAJumpAndASecondThingWithinAStripeCycle) {
  ObliqueTray tray;
  Renderer& renderer = tray.renderer;
  CoverageMap fast(tray.settings, tray.reference);
  BaselineMap slow(tray.settings, tray.reference);
  std::vector<Eigen::Vector2d> at = {{0.1, 0.1}, {0.11, 0.1}, {0.6, 0.42}, {0.61, 0.42}};
  for (const auto& p : at) {
    const cv::Mat f = renderer.frame(p.x(), p.y());
    fast.add_frame(f);
    slow.add_frame(f);
  }
  EXPECT_EQ(cv::countNonZero(fast.covered() != slow.covered()), 0);
  // A dark patch far from the robot, held still for one stripe cycle (128 frames).
  cv::Mat frame;
  for (int i = 0; i < 130; ++i) {
    renderer.frame(0.62, 0.42, frame);
    cv::circle(frame, {150, 400}, 6, cv::Scalar(20, 20, 20), cv::FILLED);
    fast.add_frame(frame);
    slow.add_frame(frame);
  }
  EXPECT_EQ(cv::countNonZero(fast.covered() != slow.covered()), 0);
}

// A light switched off mid-run: the whole floor differs from the reference. ORed in, the frame
// would cover the tray for good; it is left out whole, cheaply, by both pipelines, and the robot
// is mapped again once the light is back.
TEST(CoverageMap, AFrameThatDiffersAlmostEverywhereIsLeftOutWhole) {
  ObliqueTray tray;
  Renderer& renderer = tray.renderer;
  const cv::Mat& reference = tray.reference;
  const MapSettings& s = tray.settings;
  CoverageMap fast(s, reference);
  BaselineMap slow(s, reference);
  for (int i = 0; i < 10; ++i) {
    const cv::Mat f = renderer.frame(0.1 + 0.01 * i, 0.1);
    ASSERT_TRUE(fast.add_frame(f));
    ASSERT_TRUE(slow.add_frame(f));
  }
  const std::size_t covered = fast.areas().covered_px;
  const cv::Mat before = fast.covered().clone();
  ASSERT_GT(covered, 1000u);

  const cv::Mat dark(reference.size(), CV_8UC3, cv::Scalar(5, 5, 5));
  const std::size_t map_px = static_cast<std::size_t>(s.map_w) * s.map_h;
  EXPECT_FALSE(fast.add_frame(dark));
  EXPECT_FALSE(slow.add_frame(dark));
  EXPECT_EQ(fast.areas().covered_px, covered);
  EXPECT_EQ(cv::countNonZero(fast.covered() != before), 0);
  EXPECT_EQ(cv::countNonZero(fast.covered() != slow.covered()), 0);
  EXPECT_EQ(fast.frames(), 10u);
  EXPECT_EQ(fast.rejected_frames(), 1u);
  // The window grew in doubling steps and stopped past the limit (10 %): 28 % of the map.
  EXPECT_LT(fast.examined_px(), map_px / 2) << fast.examined_px();
  EXPECT_FALSE(fast.add_frame(dark));  // from the same window again
  EXPECT_EQ(fast.rejected_frames(), 2u);

  for (int i = 10; i < 20; ++i) {
    const cv::Mat f = renderer.frame(0.1 + 0.01 * i, 0.1);
    EXPECT_TRUE(fast.add_frame(f));
    EXPECT_TRUE(slow.add_frame(f));
  }
  EXPECT_GT(fast.areas().covered_px, covered);
  EXPECT_EQ(cv::countNonZero(fast.covered() != slow.covered()), 0);
  EXPECT_EQ(fast.areas().covered_px, slow.areas().covered_px);

  // A first frame that differs everywhere is left out too (the map scans it whole).
  CoverageMap fresh(s, reference);
  EXPECT_FALSE(fresh.add_frame(dark));
  EXPECT_EQ(fresh.areas().covered_px, 0u);
  EXPECT_EQ(fresh.frames(), 0u);

  // At 100 % nothing is left out: the dark frame covers the whole floor.
  MapSettings all = s;
  all.max_change_percent = 100;
  CoverageMap lax(all, reference);
  EXPECT_TRUE(lax.add_frame(renderer.frame(0.1, 0.1)));
  EXPECT_TRUE(lax.add_frame(dark));
  EXPECT_GT(lax.areas().coverage_percent, 95.0);
}

// Just under the limit a change is taken, just over it left out: the limit is the setting's.
TEST(CoverageMap, TheLimitIsMaxChangePercentOfTheMap) {
  cv::Mat reference(480, 640, CV_8UC3, cv::Scalar(200, 200, 200));
  MapSettings s;
  s.corners = {Eigen::Vector2d{0, 0}, {639, 0}, {639, 479}, {0, 479}};
  s.map_w = 640;
  s.map_h = 480;
  s.max_change_percent = 25;
  EXPECT_EQ(change_limit_px(s), 640u * 480u / 4);
  cv::Mat under = reference.clone();
  under(cv::Rect(0, 0, 640, 119)).setTo(cv::Scalar(0, 0, 0));  // 24.8 % of the map
  cv::Mat over = reference.clone();
  over(cv::Rect(0, 0, 640, 130)).setTo(cv::Scalar(0, 0, 0));  // 27.1 %
  CoverageMap a(s, reference);
  EXPECT_TRUE(a.add_frame(under));
  EXPECT_EQ(a.areas().covered_px, 640u * 119u);
  EXPECT_TRUE(a.add_frame(under));  // from the window now, and the stripe beside it: counted once
  EXPECT_TRUE(a.add_frame(under));
  CoverageMap b(s, reference);
  EXPECT_FALSE(b.add_frame(over));
  EXPECT_EQ(b.areas().covered_px, 0u);
  BaselineMap c(s, reference);
  EXPECT_TRUE(c.add_frame(under));
  EXPECT_FALSE(c.add_frame(over));
  // At 100 % every frame is taken, one that differs everywhere too, on a map of one pixel too.
  s.max_change_percent = 100;
  const cv::Mat black(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  CoverageMap lax(s, reference);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(lax.add_frame(black)) << i;
  EXPECT_EQ(lax.areas().covered_px, 640u * 480u);
  s.map_w = s.map_h = 1;
  CoverageMap one(s, reference);
  for (int i = 0; i < 130; ++i) EXPECT_TRUE(one.add_frame(black)) << i;
}

// A large change far from the robot (a person leaning over the far side of the tray): whether
// the window or the stripe meets it, none of it is ever ORed in.
TEST(CoverageMap, ALargeChangeFarFromTheRobotIsNeverMapped) {
  ObliqueTray tray;
  CoverageMap map(tray.settings, tray.reference);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(map.add_frame(tray.renderer.frame(0.1 + 0.01 * i, 0.1)));
  // The map's top third (the tray's far side in this view) lit white, for a whole stripe cycle.
  const int h = tray.settings.map_h;
  const auto table = sample_table(tray.settings, tray.reference.cols, tray.reference.rows);
  cv::Mat frame;
  std::size_t taken = 0;
  for (int i = 0; i < 130; ++i) {
    tray.renderer.frame(0.15, 0.1, frame);
    // In frame space: everything the map's top third samples.
    for (int r = 0; r < h / 3; ++r)
      for (int c = 0; c < tray.settings.map_w; ++c) {
        const auto at = table[static_cast<std::size_t>(r) * tray.settings.map_w + c];
        frame.at<cv::Vec3b>(at / frame.cols, at % frame.cols) = cv::Vec3b(255, 255, 255);
      }
    taken += map.add_frame(frame);
  }
  EXPECT_GT(map.rejected_frames(), 0u);
  EXPECT_GT(taken, 0u) << "the frames whose window and stripe do not meet the change";
  EXPECT_EQ(cv::countNonZero(map.covered()(cv::Rect(0, 0, tray.settings.map_w, h / 3))), 0);
}

TEST(CoverageMap, ClearForgetsCoverageButNotObstacles) {
  ObliqueTray tray;
  Renderer& renderer = tray.renderer;
  CoverageMap map(tray.settings, tray.reference);
  map.add_frame(renderer.frame(0.1, 0.1));
  EXPECT_GT(map.areas().covered_px, 0u);
  const auto obstacles = map.areas().obstacle_px;
  map.clear();
  EXPECT_EQ(map.areas().covered_px, 0u);
  EXPECT_EQ(map.frames(), 0u);
  EXPECT_EQ(map.areas().obstacle_px, obstacles);
}

TEST(CoverageMap, RejectsBadSettingsAndFrames) {
  cv::Mat reference(480, 640, CV_8UC3, cv::Scalar(200, 200, 200));
  MapSettings s;
  s.corners = testing::view("oblique");
  EXPECT_NO_THROW(CoverageMap(s, reference));
  MapSettings zero = s;
  zero.map_w = 0;
  EXPECT_THROW(CoverageMap(zero, reference), std::invalid_argument);
  EXPECT_NE(settings_problem(zero, 640, 480).find("map size"), std::string::npos);
  for (const double pct : {0.0, -1.0, 100.5}) {
    MapSettings change = s;
    change.max_change_percent = pct;
    EXPECT_NE(settings_problem(change, 640, 480).find("largest change"), std::string::npos);
  }
  MapSettings outside = s;
  outside.corners[2] = {700, 20};
  EXPECT_NE(settings_problem(outside, 640, 480).find("outside the 640 x 480 frame"),
            std::string::npos);
  MapSettings crossed = s;
  std::swap(crossed.corners[1], crossed.corners[2]);
  EXPECT_THROW(CoverageMap(crossed, reference), std::invalid_argument);
  EXPECT_THROW(CoverageMap(s, cv::Mat(480, 640, CV_8UC1)), std::invalid_argument);
  CoverageMap map(s, reference);
  EXPECT_THROW(map.add_frame(cv::Mat(240, 320, CV_8UC3)), std::invalid_argument);
  EXPECT_THROW(map.add_frame(cv::Mat(480, 640, CV_16UC1)), std::invalid_argument);
  // An all-obstacle map has no floor: C is undefined.
  cv::Mat red(480, 640, CV_8UC3, cv::Scalar(30, 30, 200));
  EXPECT_TRUE(std::isnan(CoverageMap(s, red).areas().coverage_percent));
}

}  // namespace
}  // namespace coverd::camera
