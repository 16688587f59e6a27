// coverd bench camera: the live coverage-map update (a frame in, the map and C out) on frames
// already decoded into memory, next to the straightforward whole-frame OpenCV pipeline on the same
// frames in the same process, on one core, with a check that both make the same map.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <type_traits>
#include <vector>

#include "camera/baseline.hpp"
#include "camera/coverage_map.hpp"
#include "camera/frame_source.hpp"
#include "camera/setup.hpp"
#include "config/error.hpp"
#include "daemon/cli.hpp"
#include "daemon/tools.hpp"

namespace coverd::daemon {
namespace {

namespace po = boost::program_options;
using Clock = std::chrono::steady_clock;

constexpr const char* kCameraBenchUsage =
    "Usage: coverd bench camera --video FILE --reference FILE --config FILE [--max-frames N]\n"
    "                           [--repeat R]\n"
    "\n"
    "Decodes up to N frames of the video into memory, then times the live coverage-map update\n"
    "(one frame in: grey, difference, threshold, deskew, OR, and A_r and C out) on one core, R\n"
    "times over, and the straightforward pipeline on the same frames (cvtColor, absdiff,\n"
    "threshold, warpPerspective, bitwise_or, countNonZero per frame). Prints one JSON object:\n"
    "per_frame_us, frames and C of the live update, baseline_per_frame_us and baseline_C,\n"
    "speedup, and maps_identical (exit status 1 when the two maps differ). Times are the best\n"
    "of the R runs.";

struct Run {
  double per_frame_us = 0;  // the best run's mean
  double max_frame_us = 0;  // its slowest frame
  double c = 0;
  std::size_t examined_px = 0;  // map pixels looked at, over the best run
};

// `repeat` runs over all frames, each on a fresh map; the best run's figures and its map.
template <class Map>
Run time_runs(int repeat, const std::vector<cv::Mat>& frames, const camera::MeasureInputs& in,
              std::unique_ptr<Map>& best_map) {
  Run best;
  for (int k = 0; k < repeat; ++k) {
    auto map = std::make_unique<Map>(in.settings, in.reference);
    Run run;
    double total_us = 0;
    for (const cv::Mat& f : frames) {
      const auto t0 = Clock::now();
      map->add_frame(f);
      run.c = map->areas().coverage_percent;
      const double us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
      total_us += us;
      run.max_frame_us = std::max(run.max_frame_us, us);
      if constexpr (std::is_same_v<Map, camera::CoverageMap>) run.examined_px += map->examined_px();
    }
    run.per_frame_us = total_us / static_cast<double>(frames.size());
    if (k == 0 || run.per_frame_us < best.per_frame_us) {
      best = run;
      best_map = std::move(map);
    }
  }
  return best;
}

}  // namespace

int run_camera_bench(int argc, char** argv) {
  std::string video, reference, config_path;
  int max_frames = 300, repeat = 5;
  po::options_description desc("Options", 100, 50);
  desc.add_options()("video", po::value(&video)->required()->value_name("FILE"),
                     "a recorded run (any format FFmpeg decodes)")(
      "reference", po::value(&reference)->required()->value_name("FILE"),
      "the reference image, same size as the frames")(
      "config", po::value(&config_path)->required()->value_name("FILE"),
      "coverd configuration (camera.corners, camera.map_size, ...)")(
      "max-frames", po::value(&max_frames)->default_value(300)->value_name("N"),
      "frames to decode into memory (about 0.9 MB each at 640 x 480)")(
      "repeat", po::value(&repeat)->default_value(5)->value_name("R"), "timed runs of each");
  po::variables_map vm;
  if (auto code = cli::parse_options("bench camera", kCameraBenchUsage, desc, argc, argv, vm))
    return *code;
  if (max_frames < 1 || max_frames > 100000)
    return cli::usage_error("bench camera", "--max-frames must be in 1..100000");
  if (repeat < 1 || repeat > 1000)
    return cli::usage_error("bench camera", "--repeat must be in 1..1000");

  camera::MeasureInputs in;
  std::vector<cv::Mat> frames;
  try {
    in = camera::load_measure_inputs(config_path, reference);
    camera::FileSource source(video);
    cv::Mat frame;
    camera::ReadResult last;
    while (static_cast<int>(frames.size()) < max_frames &&
           (last = source.read(frame)).status == camera::ReadStatus::frame) {
      if (frames.empty()) camera::check_first_frame(frame, video, in, reference);
      // As measure refuses them: the timed runs would throw on it, outside any message.
      if (!frames.empty() &&
          (frame.size() != frames.front().size() || frame.type() != frames.front().type()))
        throw config::InputError(video, "",
                                 "frame " + std::to_string(frames.size() + 1) +
                                     " differs in size or type from the first");
      frames.push_back(frame.clone());
    }
    // A frame that does not decode, or a file that ends before the frames its container
    // announces, is a damaged recording, as measure says (one frame of slack, as there).
    if (!last.message.empty()) throw std::runtime_error(last.message);
    if (static_cast<int>(frames.size()) < max_frames &&
        source.frames_read() + 1 < source.frame_count())
      throw config::InputError(video, "",
                               "the video ends after " + std::to_string(source.frames_read()) +
                                   " of the " + std::to_string(source.frame_count()) +
                                   " frames its container announces (cut short?)");
    if (frames.empty()) throw config::InputError(video, "", "the video has no frames");
  } catch (const std::runtime_error& e) {  // config::InputError included
    std::fprintf(stderr, "coverd bench camera: %s\n", e.what());
    return cli::kBadInput;
  }

  const int threads_before = cv::getNumThreads();
  cv::setNumThreads(1);  // one core for both, as the live update has
  std::unique_ptr<camera::CoverageMap> live;
  std::unique_ptr<camera::BaselineMap> base;
  const Run fast = time_runs(repeat, frames, in, live);
  const Run slow = time_runs(repeat, frames, in, base);
  cv::setNumThreads(threads_before);

  const bool identical = cv::countNonZero(live->covered() != base->covered()) == 0 &&
                         cv::countNonZero(live->obstacles() != base->obstacles()) == 0 &&
                         live->areas().covered_px == base->areas().covered_px;
  nlohmann::json j{{"per_frame_us", fast.per_frame_us},
                   {"frames", frames.size()},
                   {"C", fast.c},
                   {"max_frame_us", fast.max_frame_us},
                   {"examined_px_per_frame",
                    static_cast<double>(fast.examined_px) / static_cast<double>(frames.size())},
                   {"baseline_per_frame_us", slow.per_frame_us},
                   {"baseline_C", slow.c},
                   {"speedup", slow.per_frame_us / fast.per_frame_us},
                   {"maps_identical", identical},
                   {"frame_size", {frames.front().cols, frames.front().rows}},
                   {"map_size", {in.settings.map_w, in.settings.map_h}},
                   {"threads", 1},
                   {"repeat", repeat}};
  std::cout << j.dump() << '\n';
  if (!identical) {
    std::fprintf(stderr, "coverd bench camera: the live map differs from the baseline's\n");
    return cli::kRuntimeFailure;
  }
  return cli::kOk;
}

}  // namespace coverd::daemon
