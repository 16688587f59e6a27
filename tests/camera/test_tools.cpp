// coverd measure and coverd bench camera as a user meets them: help, results on a rendered video
// with known truth, the false-colour map, and bad input named with exit code 2.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <vector>

#include "camera/map_image.hpp"
#include "camera/renderer.hpp"
#include "config/builtin_world.hpp"
#include "scenes.hpp"
#include "support/process.hpp"

namespace coverd {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kCoverd = COVERD_BINARY_DIR "/coverd";
const std::string kRender = COVERD_BINARY_DIR "/render-test-video";

class TempDir {
 public:
  TempDir() {
    std::string t = (fs::temp_directory_path() / "coverd-camera-XXXXXX").string();
    if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
    path_ = t;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

void write_text(const std::string& file, const std::string& text) {
  std::ofstream(file) << text;
}

std::string corners_json(const camera::Corners& c) {
  json a = json::array();
  for (const auto& p : c) a.push_back({p.x(), p.y()});
  return a.dump();
}

// A short rendered video (the robot along a line), its reference and a config for it.
struct SmallRun {
  std::string video, reference, config;
};
SmallRun small_run(const TempDir& dir, int frames = 12) {
  camera::RenderSettings rs;
  rs.corners = camera::default_corners();
  camera::Renderer renderer(config::paper_tray(), rs);
  SmallRun r{dir / "run.avi", dir / "reference.png", dir / "coverd.json"};
  cv::imwrite(r.reference, renderer.reference());
  cv::VideoWriter w(r.video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25,
                    {rs.frame_w, rs.frame_h});
  for (int i = 0; i < frames; ++i) w.write(renderer.frame(0.05 + 0.005 * i, 0.05));
  w.release();
  write_text(r.config, R"({"camera": {"corners": )" + corners_json(rs.corners) + "}}");
  return r;
}

TEST(MeasureTool, HelpNamesTheOptionsAndTheEquations) {
  auto r = testing::run({kCoverd, "measure", "--help"});
  EXPECT_EQ(r.code, 0);
  for (const char* word :
       {"--video", "--reference", "--config", "--map-out", "--json", "equation 8"})
    EXPECT_NE(r.out.find(word), std::string::npos) << word;
  auto b = testing::run({kCoverd, "bench", "camera", "--help"});
  EXPECT_EQ(b.code, 0);
  EXPECT_NE(b.out.find("per_frame_us"), std::string::npos);
  auto top = testing::run({kCoverd, "--help"});
  EXPECT_NE(top.out.find("measure"), std::string::npos);
  EXPECT_NE(top.out.find("bench camera"), std::string::npos);
  EXPECT_EQ(testing::run({kCoverd, "measure"}).code, 2);  // the required options
}

// End to end on a rendered run with known truth (MJPG, so lossy): C, the obstacle share, the
// map PNG and the benchmark's figures.
TEST(MeasureTool, MeasuresARenderedRunAndBenchesIt) {
  TempDir dir;
  auto made = testing::run({kRender, "--out", dir / "run", "--codec", "MJPG", "--view", "corner",
                            "--seed", "9", "--step-mm", "8", "--max-strips", "4", "--skip", "2"});
  ASSERT_EQ(made.code, 0) << made.err;
  const json truth = json::parse(made.out);
  const std::string video = truth["video"], reference = truth["reference"],
                    config = truth["config"];
  auto r = testing::run({kCoverd, "measure", "--video", video, "--reference", reference, "--config",
                         config, "--map-out", dir / "map.png", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["frames"].get<int>(), truth["frames"].get<int>());
  EXPECT_EQ(j["A_t"].get<int>(), 512 * 512);
  EXPECT_NEAR(j["C"].get<double>(), truth["C_true"].get<double>(), 0.5);
  EXPECT_NEAR(100.0 * j["A_o"].get<double>() / j["A_t"].get<double>(),
              truth["obstacle_share"].get<double>(), 0.3);

  const cv::Mat map = cv::imread(dir / "map.png");
  ASSERT_FALSE(map.empty());
  EXPECT_EQ(map.cols, 512);
  EXPECT_EQ(map.rows, 512 + camera::kCaptionPx);
  int covered = 0, obstacle = 0, missed = 0;
  for (int y = 0; y < 512; ++y)
    for (int x = 0; x < 512; ++x) {
      const auto p = map.at<cv::Vec3b>(y, x);
      covered += p == camera::kCoveredColour;
      obstacle += p == camera::kObstacleColour;
      missed += p == camera::kMissedColour;
    }
  EXPECT_EQ(covered + obstacle + missed, 512 * 512);
  EXPECT_EQ(obstacle, j["A_o"].get<int>());
  EXPECT_EQ(covered, j["A_r"].get<int>());  // no robot pixel on an obstacle here

  auto human = testing::run(
      {kCoverd, "measure", "--video", video, "--reference", reference, "--config", config});
  ASSERT_EQ(human.code, 0) << human.err;
  EXPECT_NE(human.out.find("C   = "), std::string::npos);

  auto b = testing::run({kCoverd, "bench", "camera", "--video", video, "--reference", reference,
                         "--config", config, "--max-frames", "100", "--repeat", "1"});
  ASSERT_EQ(b.code, 0) << b.err;
  const json f = json::parse(b.out);
  EXPECT_EQ(f["frames"].get<int>(), std::min(100, truth["frames"].get<int>()));
  EXPECT_GT(f["per_frame_us"].get<double>(), 0.0);
  EXPECT_GT(f["baseline_per_frame_us"].get<double>(), 0.0);
  EXPECT_TRUE(f["maps_identical"].get<bool>());
  EXPECT_DOUBLE_EQ(f["C"].get<double>(), f["baseline_C"].get<double>());
}

// A recording in which the light goes off for a while: those frames differ from the reference
// everywhere. They are left out and counted, so C is the robot's path's without them; with the
// guard off (camera.max_change_percent 100) they would cover the whole floor.
TEST(MeasureTool, FramesWithTheLightOffAreLeftOutAndCounted) {
  TempDir dir;
  auto made = testing::run({kRender, "--out", dir / "run", "--codec", "MJPG", "--view", "corner",
                            "--step-mm", "12", "--max-strips", "3", "--dark", "40,15"});
  ASSERT_EQ(made.code, 0) << made.err;
  const json truth = json::parse(made.out);
  const std::string video = truth["video"], reference = truth["reference"];
  auto measure_with = [&](const std::string& name, double max_change) {
    json config = json::parse(std::ifstream(truth["config"].get<std::string>()));
    config["camera"]["max_change_percent"] = max_change;
    write_text(dir / name, config.dump());
    auto r = testing::run({kCoverd, "measure", "--video", video, "--reference", reference,
                           "--config", dir / name, "--json"});
    EXPECT_EQ(r.code, 0) << r.err;
    return r.code == 0 ? json::parse(r.out) : json();
  };
  const json guarded = measure_with("guarded.json", 10);
  ASSERT_FALSE(guarded.is_null());
  EXPECT_EQ(guarded["frames"].get<int>(), truth["frames"].get<int>());
  EXPECT_EQ(guarded["rejected_frames"].get<int>(), 15);
  // The path's coverage less what the robot swept in the dark (15 of its frames, 18 cm).
  EXPECT_LT(guarded["C"].get<double>(), truth["C_true"].get<double>());
  EXPECT_GT(guarded["C"].get<double>(), truth["C_true"].get<double>() - 5.0);
  const json lax = measure_with("lax.json", 100);
  ASSERT_FALSE(lax.is_null());
  EXPECT_EQ(lax["rejected_frames"].get<int>(), 0);
  EXPECT_GT(lax["C"].get<double>(), 95.0);

  auto human = testing::run({kCoverd, "measure", "--video", video, "--reference", reference,
                             "--config", dir / "guarded.json"});
  EXPECT_NE(human.out.find("left out 15 frames"), std::string::npos) << human.out;
}

struct BadInput {
  std::string what;
  int code;
  std::string err;
};

BadInput measure(const std::string& video, const std::string& reference,
                 const std::string& config) {
  auto r = testing::run(
      {kCoverd, "measure", "--video", video, "--reference", reference, "--config", config});
  return {video, r.code, r.err};
}

TEST(MeasureTool, BadInputIsNamedWithExitCodeTwo) {
  TempDir dir;
  const SmallRun run = small_run(dir);
  ASSERT_EQ(measure(run.video, run.reference, run.config).code, 0);

  auto expect_bad = [](const BadInput& r, const std::vector<std::string>& words) {
    EXPECT_EQ(r.code, 2) << r.err;
    for (const auto& w : words) EXPECT_NE(r.err.find(w), std::string::npos) << w << ": " << r.err;
  };
  // The video: missing, not a video.
  expect_bad(measure(dir / "none.avi", run.reference, run.config), {"none.avi", "no such file"});
  write_text(dir / "text.avi", "not a video\n");
  expect_bad(measure(dir / "text.avi", run.reference, run.config), {"text.avi"});
  // The reference: not an image, another size.
  write_text(dir / "text.png", "not an image\n");
  expect_bad(measure(run.video, dir / "text.png", run.config), {"text.png", "not an image"});
  cv::imwrite(dir / "small.png", cv::Mat(240, 320, CV_8UC3, cv::Scalar::all(128)));
  expect_bad(measure(run.video, dir / "small.png", run.config),
             {"small.png", "320 x 240", "640 x 480", "run.avi"});
  // The config: missing, corners absent, crossed, outside the frame, a zero map size, a key
  // misspelt (the other bad values: test_camera_config.cpp).
  expect_bad(measure(run.video, run.reference, dir / "none.json"), {"none.json"});
  auto config = [&](const std::string& name, const std::string& text) {
    write_text(dir / name, text);
    return dir / name;
  };
  expect_bad(measure(run.video, run.reference, config("a.json", R"({"camera": {}})")),
             {"a.json", "camera.corners", "required"});
  expect_bad(measure(run.video, run.reference,
                     config("b.json", R"({"camera": {"corners": [[100, 400], [500, 400],
                                          [100, 100], [500, 100]]}})")),
             {"b.json", "camera.corners", "convex"});
  expect_bad(measure(run.video, run.reference,
                     config("c.json", R"({"camera": {"corners": [[100, 400], [700, 400],
                                          [500, 100], [100, 100]]}})")),
             {"c.json", "camera.corners", "outside the 640 x 480 frame"});
  expect_bad(measure(run.video, run.reference,
                     config("d.json", R"({"camera": {"corners": [[100, 400], [500, 400],
                                          [500, 100], [100, 100]], "map_size": [0, 512]}})")),
             {"d.json", "camera.map_size[0]"});
  expect_bad(measure(run.video, run.reference,
                     config("f.json", R"({"camera": {"corners": [[100, 400], [500, 400],
                                          [500, 100], [100, 100]], "treshold": 100}})")),
             {"f.json", "treshold"});
  // bench camera shares the checks.
  auto b = testing::run({kCoverd, "bench", "camera", "--video", dir / "none.avi", "--reference",
                         run.reference, "--config", run.config});
  EXPECT_EQ(b.code, 2);
  EXPECT_NE(b.err.find("none.avi"), std::string::npos);
}

// A recording damaged on the way (a copy cut short, a frame overwritten) would otherwise give a
// low C with nothing to say why.
TEST(MeasureTool, ADamagedRecordingIsBadInput) {
  TempDir dir;
  const SmallRun run = small_run(dir, 12);
  std::string bytes;
  {
    std::ifstream in(run.video, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  // Each frame of a Motion-JPEG AVI is one JPEG image, starting with the SOI marker FF D8 FF.
  std::vector<std::size_t> soi;
  for (std::size_t i = bytes.find("\xff\xd8\xff"); i != std::string::npos;
       i = bytes.find("\xff\xd8\xff", i + 1))
    soi.push_back(i);
  ASSERT_EQ(soi.size(), 12U);
  std::string broken = bytes;
  std::fill_n(broken.begin() + static_cast<std::ptrdiff_t>(soi[5]), 64, '\0');
  write_text(dir / "broken.avi", broken);
  const BadInput b = measure(dir / "broken.avi", run.reference, run.config);
  EXPECT_EQ(b.code, 2);
  EXPECT_NE(b.err.find("broken.avi: frame 6 does not decode"), std::string::npos) << b.err;

  write_text(dir / "cut.avi", bytes.substr(0, soi[7]));
  const BadInput c = measure(dir / "cut.avi", run.reference, run.config);
  EXPECT_EQ(c.code, 2);
  EXPECT_NE(c.err.find("cut.avi: the video ends after 7 of the 12 frames"), std::string::npos)
      << c.err;
  // The camera benchmark says so too, instead of timing the frames before the cut.
  auto bench = testing::run({kCoverd, "bench", "camera", "--video", dir / "cut.avi", "--reference",
                             run.reference, "--config", run.config});
  EXPECT_EQ(bench.code, 2);
  EXPECT_NE(bench.err.find("cut.avi: the video ends after 7 of the 12 frames"), std::string::npos)
      << bench.err;
}

// The test videos' maker: a misspelt codec or view is an error, not the default in silence.
TEST(RenderTestVideo, RefusesAnUnknownCodecOrView) {
  TempDir dir;
  auto codec = testing::run({kRender, "--out", dir / "a", "--codec", "XYZ"});
  EXPECT_EQ(codec.code, 2);
  EXPECT_NE(codec.err.find("--codec"), std::string::npos) << codec.err;
  auto view = testing::run({kRender, "--out", dir / "b", "--view", "sideways"});
  EXPECT_EQ(view.code, 2);
  EXPECT_NE(view.err.find("--view"), std::string::npos) << view.err;
  EXPECT_FALSE(fs::exists(dir / "a"));
}

TEST(MeasureTool, AnUnwritableMapIsARuntimeFailure) {
  TempDir dir;
  const SmallRun run = small_run(dir, 3);
  auto r = testing::run({kCoverd, "measure", "--video", run.video, "--reference", run.reference,
                         "--config", run.config, "--map-out", dir / "no/such/dir/map.png"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("map.png: No such file or directory"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace coverd
