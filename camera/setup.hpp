#pragma once
// From the configuration and input files to a coverage map: the checks that turn bad input into
// config::InputError naming the file and key (for exit code 2), shared by coverd measure, coverd
// bench camera and the daemon's camera thread.

#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "camera/coverage_map.hpp"
#include "config/config.hpp"

namespace coverd::camera {

// The map settings of `config` (camera.corners, map_size, threshold, polarity,
// max_change_percent). Without camera.corners, `default_corners` (the rendered camera's view);
// without those either, throws config::InputError naming camera.corners.
MapSettings map_settings(const config::Config& config,
                         const std::optional<Corners>& default_corners = std::nullopt);

// Throws config::InputError naming the config file and the key at fault when `settings` cannot
// map frames of `frame` size (camera.corners, camera.map_size, camera.threshold); an empty
// `frame` is a size not known yet (settings_problem).
void check_map_settings(const MapSettings& settings, cv::Size frame, const config::Config& config);

// The frame size of the video file at `path` as its container says, or an empty size when there
// is no such file or it does not open as a video (the camera thread says why, when it reads it).
cv::Size video_frame_size(const std::string& path);

// What coverd measure and coverd bench camera read: the configuration (camera.corners required)
// and the reference image. Throws config::InputError. The settings are checked against the frame
// size later, once the video's first frame has been checked against the reference.
struct MeasureInputs {
  config::Config config;
  MapSettings settings;
  cv::Mat reference;
};
MeasureInputs load_measure_inputs(const std::string& config_path,
                                  const std::string& reference_path);

// Throws config::InputError naming the video when its first frame's size differs from the
// reference's, then as check_map_settings() for that size.
void check_first_frame(const cv::Mat& first_frame, const std::string& video,
                       const MeasureInputs& inputs, const std::string& reference_path);

// Reads a colour reference image. Throws config::InputError naming the file when it is missing or
// not an image.
cv::Mat load_reference(const std::string& path);

}  // namespace coverd::camera
