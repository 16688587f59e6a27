#include "camera/setup.hpp"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "config/error.hpp"

namespace coverd::camera {

MapSettings map_settings(const config::Config& config,
                         const std::optional<Corners>& default_corners) {
  const auto& cam = config.camera;
  if (!cam.corners && !default_corners)
    throw config::InputError(config.source.string(), "camera.corners",
                             "required: the 4 pixel points [[x0, y0], [x1, y1], [x2, y2], "
                             "[x3, y3]] of the arena corners (0,0), (1,0), (1,1), (0,1)");
  MapSettings s;
  if (cam.corners) {
    for (std::size_t i = 0; i < 4; ++i) s.corners[i] = {(*cam.corners)[i][0], (*cam.corners)[i][1]};
  } else {
    s.corners = *default_corners;
  }
  s.map_w = cam.map_size[0];
  s.map_h = cam.map_size[1];
  s.threshold = cam.threshold;
  s.polarity = cam.polarity;
  s.max_change_percent = cam.max_change_percent;
  return s;
}

void check_map_settings(const MapSettings& s, cv::Size frame, const config::Config& config) {
  const std::string why = settings_problem(s, frame.width, frame.height);
  if (why.empty()) return;
  std::string key = "camera.corners";
  if (why.rfind("the map size", 0) == 0) key = "camera.map_size";
  if (why.rfind("the threshold", 0) == 0) key = "camera.threshold";
  if (why.rfind("the largest change", 0) == 0) key = "camera.max_change_percent";
  throw config::InputError(config.source.string(), key, why);
}

cv::Size video_frame_size(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return {};
  try {
    cv::VideoCapture video(path, cv::CAP_FFMPEG);
    if (!video.isOpened()) return {};
    const cv::Size size(static_cast<int>(video.get(cv::CAP_PROP_FRAME_WIDTH)),
                        static_cast<int>(video.get(cv::CAP_PROP_FRAME_HEIGHT)));
    return size.width > 0 && size.height > 0 ? size : cv::Size();
  } catch (const cv::Exception&) {
    return {};
  }
}

cv::Mat load_reference(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw config::InputError(path, "", "cannot read the reference image: no such file");
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    throw config::InputError(path, "", "cannot read the reference image: " + e.err);
  }
  if (image.empty())
    throw config::InputError(path, "", "cannot read the reference image: not an image file");
  return image;
}

MeasureInputs load_measure_inputs(const std::string& config_path,
                                  const std::string& reference_path) {
  MeasureInputs in;
  in.config = config::load_config(config_path);
  in.settings = map_settings(in.config);
  in.reference = load_reference(reference_path);
  return in;
}

void check_first_frame(const cv::Mat& first_frame, const std::string& video,
                       const MeasureInputs& inputs, const std::string& reference_path) {
  const cv::Mat& reference = inputs.reference;
  if (first_frame.size() == reference.size()) {
    check_map_settings(inputs.settings, reference.size(), inputs.config);
    return;
  }
  throw config::InputError(video, "",
                           "frames are " + std::to_string(first_frame.cols) + " x " +
                               std::to_string(first_frame.rows) + " but the reference " +
                               reference_path + " is " + std::to_string(reference.cols) + " x " +
                               std::to_string(reference.rows));
}

}  // namespace coverd::camera
