// render-test-video: a rendered camera video of a strip path with its true coverage, for the
// measure tests and the benchmarks (test videos are made at test time, never committed).
//
//   render-test-video --out DIR [--world FILE] [--view oblique|above|corner] [--seed N]
//                     [--step-mm S] [--spacing-mm G] [--skip I,J] [--max-strips N]
//                     [--codec FFV1|MJPG]
//
// Writes DIR/run.mkv (FFV1, lossless) or DIR/run.avi (MJPG), DIR/reference.png and
// DIR/coverd.json (camera.corners of the view), and prints {"frames", "C_true",
// "obstacle_share", "video", "reference", "config"} on stdout.

#include <boost/program_options.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "camera/renderer.hpp"
#include "config/builtin_world.hpp"
#include "config/error.hpp"
#include "scenes.hpp"

int main(int argc, char** argv) {
  namespace po = boost::program_options;
  using namespace coverd;
  std::string out_dir, world_file, view_name = "oblique", skip, codec = "FFV1", dark;
  std::uint64_t seed = 1;
  double step_mm = 4, spacing_mm = 50;
  int max_strips = 1000;
  po::options_description desc("Options");
  desc.add_options()("help", "print this help and exit")(
      "out", po::value(&out_dir)->required(), "directory to write into (made if missing)")(
      "world", po::value(&world_file), "world file (default: the paper's tray)")(
      "view", po::value(&view_name)->default_value(view_name),
      "camera view: oblique, above or corner")("seed", po::value(&seed)->default_value(seed),
                                               "seed of the rendered noise and flicker")(
      "step-mm", po::value(&step_mm)->default_value(step_mm), "robot travel between frames")(
      "spacing-mm", po::value(&spacing_mm)->default_value(spacing_mm), "strip spacing")(
      "skip", po::value(&skip), "strips to leave out (0-based), comma separated")(
      "max-strips", po::value(&max_strips)->default_value(max_strips),
      "the path ends after this many strips")(
      "dark", po::value(&dark)->value_name("FIRST,COUNT"),
      "COUNT frames from frame FIRST (0-based) with the light off: a tenth of the brightness")(
      "codec", po::value(&codec)->default_value(codec), "FFV1 (lossless .mkv) or MJPG (.avi)");
  po::variables_map vm;
  try {
    po::store(po::parse_command_line(argc, argv, desc), vm);
    if (vm.count("help")) {
      std::cout
          << "Usage: render-test-video --out DIR [options]\n\n"
             "A test helper: renders the camera's video of a robot sweeping strips along x\n"
             "over a world, and its true coverage. Writes DIR/run.mkv (FFV1) or DIR/run.avi\n"
             "(MJPG), DIR/reference.png (the empty tray) and DIR/coverd.json (the view's\n"
             "camera.corners), and prints {frames, C_true, obstacle_share, video, reference,\n"
             "config} as JSON on stdout. C_true is the whole path's, dark frames or not.\n\n"
          << desc << '\n';
      return 0;
    }
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << "render-test-video: " << e.what() << '\n';
    return 2;
  }
  // A misspelt choice would otherwise fall back to the default without a word.
  if (codec != "FFV1" && codec != "MJPG") {
    std::cerr << "render-test-video: --codec must be FFV1 or MJPG, not '" << codec << "'\n";
    return 2;
  }
  if (view_name != "oblique" && view_name != "above" && view_name != "corner") {
    std::cerr << "render-test-video: --view must be oblique, above or corner, not '" << view_name
              << "'\n";
    return 2;
  }
  try {
    const config::World world =
        world_file.empty() ? config::paper_tray() : config::load_world(world_file);
    camera::RenderSettings rs;
    rs.corners = testing::view(view_name);
    rs.seed = seed;
    testing::PathPlan plan;
    plan.step_m = step_mm / 1000;
    plan.strip_spacing_m = spacing_mm / 1000;
    plan.max_strips = max_strips;
    std::stringstream list(skip);
    for (std::string item; std::getline(list, item, ',');) {
      if (item.empty()) continue;
      if (item.find_first_not_of("0123456789") != std::string::npos || item.size() > 6) {
        std::cerr << "render-test-video: --skip takes strip numbers, comma separated, not '" << item
                  << "'\n";
        return 2;
      }
      plan.skip.push_back(std::stoi(item));
    }
    std::size_t dark_first = 0, dark_count = 0;
    if (!dark.empty()) {
      char* end = nullptr;
      dark_first = std::strtoul(dark.c_str(), &end, 10);
      if (*end == ',') dark_count = std::strtoul(end + 1, &end, 10);
      if (*end != '\0' || dark_count == 0) {
        std::cerr << "render-test-video: --dark takes FIRST,COUNT (two counts of frames), not '"
                  << dark << "'\n";
        return 2;
      }
    }
    const double radius = rs.robot_diameter_m / 2;
    const auto path = testing::strip_path(world, radius, plan);
    const testing::Truth truth = testing::true_coverage(world, radius, path, 512);

    std::filesystem::create_directories(out_dir);
    const bool mjpg = codec == "MJPG";
    const std::string video = out_dir + (mjpg ? "/run.avi" : "/run.mkv");
    const std::string reference = out_dir + "/reference.png";
    const std::string config = out_dir + "/coverd.json";
    camera::Renderer renderer(world, rs);
    if (!cv::imwrite(reference, renderer.reference()))
      throw std::runtime_error("writing " + reference);
    const int fourcc = mjpg ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                            : cv::VideoWriter::fourcc('F', 'F', 'V', '1');
    cv::VideoWriter writer(video, cv::CAP_FFMPEG, fourcc, 25.0, {rs.frame_w, rs.frame_h});
    if (!writer.isOpened()) throw std::runtime_error("cannot write " + video);
    cv::Mat frame;
    for (std::size_t i = 0; i < path.size(); ++i) {
      renderer.frame(path[i].position_m.x(), path[i].position_m.y(), frame);
      if (i >= dark_first && i - dark_first < dark_count) frame *= 0.1;
      writer.write(frame);
    }
    writer.release();
    nlohmann::json corners = nlohmann::json::array();
    for (const auto& c : rs.corners) corners.push_back({c.x(), c.y()});
    std::ofstream(config) << nlohmann::json{{"camera", {{"corners", corners}}}}.dump(2) << '\n';
    std::cout << nlohmann::json{{"frames", path.size()},
                                {"C_true", truth.coverage_percent},
                                {"obstacle_share", truth.obstacle_share_percent},
                                {"video", video},
                                {"reference", reference},
                                {"config", config}}
                     .dump()
              << '\n';
  } catch (const std::exception& e) {
    std::cerr << "render-test-video: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
