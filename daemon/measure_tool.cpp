// coverd measure: the paper's camera metric (section 3) offline, on a recorded video.

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "camera/coverage_map.hpp"
#include "camera/frame_source.hpp"
#include "camera/map_image.hpp"
#include "camera/setup.hpp"
#include "config/error.hpp"
#include "daemon/cli.hpp"
#include "daemon/tools.hpp"

namespace coverd::daemon {
namespace {

namespace po = boost::program_options;

constexpr const char* kMeasureUsage =
    "Usage: coverd measure --video FILE --reference FILE --config FILE [--map-out PNG] [--json]\n"
    "\n"
    "Measures coverage as the paper's section 3 does, on a recorded video of a run: each frame\n"
    "is turned grey (equation 1), differenced with the reference image (the arena without the\n"
    "robot) and thresholded (equations 2-3, camera.threshold, default 127), deskewed into a\n"
    "camera.map_size map (equations 4-7, from camera.corners) and ORed into the coverage map.\n"
    "Obstacles are the red pixels of the deskewed reference. Prints A_t, A_o, A_r (pixels) and\n"
    "C = 100 A_r / (A_t - A_o) (equation 8, percent). A frame that differs from the reference\n"
    "over more than camera.max_change_percent of the map (default 10: a light switched off, the\n"
    "exposure changing) is left out and counted. The configuration file is checked whole, as\n"
    "the daemon checks it; measure uses its camera section, where only camera.corners is\n"
    "required. The video may be any format OpenCV's FFmpeg back end reads; its frames must have\n"
    "the reference's size. Motion JPEG is read as its luma alone (JPEG's Y is equation 1's\n"
    "grey), which halves the decoding.";

}  // namespace

int run_measure(int argc, char** argv) {
  std::string video, reference, config_path, map_out;
  po::options_description desc("Options", 100, 50);
  desc.add_options()("video", po::value(&video)->required()->value_name("FILE"),
                     "the recorded run (any format FFmpeg decodes)")(
      "reference", po::value(&reference)->required()->value_name("FILE"),
      "the reference image: the arena without the robot, same size as the frames")(
      "config", po::value(&config_path)->required()->value_name("FILE"),
      "coverd configuration (camera.corners, camera.map_size, ...)")(
      "map-out", po::value(&map_out)->value_name("PNG"),
      "write the false-colour coverage map (covered, obstacle, missed) here")(
      "json",
      "print {\"A_t\", \"A_o\", \"A_r\", \"C\", \"frames\", \"rejected_frames\"} as one JSON "
      "object");
  po::variables_map vm;
  if (auto code = cli::parse_options("measure", kMeasureUsage, desc, argc, argv, vm)) return *code;

  // An output that cannot be written is found before the whole video is decoded.
  if (!map_out.empty()) {
    if (const std::string why = camera::why_unwritable(map_out); !why.empty()) {
      std::fprintf(stderr, "coverd measure: cannot write %s: %s\n", map_out.c_str(), why.c_str());
      return cli::kRuntimeFailure;
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::unique_ptr<camera::CoverageMap> map;
  try {
    const camera::MeasureInputs in = camera::load_measure_inputs(config_path, reference);
    camera::FileSource source(video, /*luma=*/true);
    cv::Mat frame;
    if (source.read(frame).status != camera::ReadStatus::frame)
      throw config::InputError(video, "", "the video has no frames");
    camera::check_first_frame(frame, video, in, reference);
    map = std::make_unique<camera::CoverageMap>(in.settings, in.reference);
    camera::ReadResult last;
    do {
      map->add_frame(frame);
    } while ((last = source.read(frame)).status == camera::ReadStatus::frame);
    // A frame that does not decode, or a file that ends before the frames its container
    // announces, is a damaged recording: its C would be low with nothing to say why. (Where the
    // container has no count, FFmpeg estimates it from the duration: one frame of slack.)
    if (!last.message.empty()) throw std::runtime_error(last.message);
    const std::int64_t announced = source.frame_count();
    if (source.frames_read() + 1 < announced)
      throw config::InputError(video, "",
                               "the video ends after " + std::to_string(source.frames_read()) +
                                   " of the " + std::to_string(announced) +
                                   " frames its container announces (cut short?)");
  } catch (const config::InputError& e) {
    std::fprintf(stderr, "coverd measure: %s\n", e.what());
    return cli::kBadInput;
  } catch (const std::runtime_error& e) {  // the video cannot be opened, or a frame decoded
    std::fprintf(stderr, "coverd measure: %s\n", e.what());
    return cli::kBadInput;
  } catch (const std::invalid_argument& e) {  // a frame of another size or type mid-stream
    std::fprintf(stderr, "coverd measure: %s: %s\n", video.c_str(), e.what());
    return cli::kBadInput;
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  if (!map_out.empty()) {
    try {
      camera::write_map_png(*map, map_out);
    } catch (const std::runtime_error& e) {
      std::fprintf(stderr, "coverd measure: %s\n", e.what());
      return cli::kRuntimeFailure;
    }
  }
  const camera::MapAreas a = map->areas();
  const std::size_t read = map->frames() + map->rejected_frames();
  if (vm.count("json")) {
    nlohmann::json j{{"A_t", a.total_px},   {"A_o", a.obstacle_px},
                     {"A_r", a.covered_px}, {"C", nullptr},
                     {"frames", read},      {"rejected_frames", map->rejected_frames()}};
    if (!std::isnan(a.coverage_percent)) j["C"] = a.coverage_percent;
    std::cout << j.dump() << '\n';
  } else {
    std::printf("frames %zu (%.2f s, %.0f frames/s)\n", read, wall_s,
                static_cast<double>(read) / wall_s);
    if (map->rejected_frames() > 0)
      std::printf(
          "left out %zu frames that differ from the reference over more than %g %% of the map "
          "(camera.max_change_percent)\n",
          map->rejected_frames(), map->settings().max_change_percent);
    std::printf("A_t = %zu px, A_o = %zu px, A_r = %zu px\n", a.total_px, a.obstacle_px,
                a.covered_px);
    if (std::isnan(a.coverage_percent))
      std::printf("C   = undefined (the map is all obstacle)\n");
    else
      std::printf("C   = %.2f %%  (equation 8)\n", a.coverage_percent);
  }
  return cli::kOk;
}

}  // namespace coverd::daemon
