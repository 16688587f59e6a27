#include "camera/baseline.hpp"

#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "metrics/equations.hpp"

namespace coverd::camera {

BaselineMap::BaselineMap(const MapSettings& settings, const cv::Mat& reference)
    : settings_(settings) {
  if (reference.type() != CV_8UC3 || reference.empty())
    throw std::invalid_argument("the reference must be a colour (8-bit BGR) image");
  if (auto why = settings_problem(settings, reference.cols, reference.rows); !why.empty())
    throw std::invalid_argument(why);
  change_limit_px_ = change_limit_px(settings);
  const Eigen::Matrix3d m = map_to_frame(settings.corners, settings.map_w, settings.map_h);
  to_frame_ = cv::Mat(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) to_frame_.at<double>(r, c) = m(r, c);
  const cv::Size size(settings.map_w, settings.map_h);
  const int flags = cv::INTER_NEAREST | cv::WARP_INVERSE_MAP;
  cv::cvtColor(reference, ref_grey_, cv::COLOR_BGR2GRAY);
  cv::Mat deskewed;
  cv::warpPerspective(reference, deskewed, to_frame_, size, flags, cv::BORDER_CONSTANT);
  obstacles_ = cv::Mat::zeros(size, CV_8UC1);
  for (int r = 0; r < deskewed.rows; ++r) {
    const auto* p = deskewed.ptr<cv::Vec3b>(r);
    auto* o = obstacles_.ptr<std::uint8_t>(r);
    for (int c = 0; c < deskewed.cols; ++c)
      if (is_red(p[c][0], p[c][1], p[c][2])) o[c] = 255;
  }
  cv::bitwise_not(obstacles_, free_);
  covered_ = cv::Mat::zeros(size, CV_8UC1);
  areas_.total_px = static_cast<std::size_t>(size.area());
  areas_.obstacle_px = static_cast<std::size_t>(cv::countNonZero(obstacles_));
  areas_.coverage_percent = metrics::coverage_percent(static_cast<double>(areas_.total_px),
                                                      static_cast<double>(areas_.obstacle_px), 0);
}

bool BaselineMap::add_frame(const cv::Mat& frame) {
  if (frame.channels() == 3) {
    cv::cvtColor(frame, grey_, cv::COLOR_BGR2GRAY);
  } else {
    grey_ = frame;
  }
  switch (settings_.polarity) {
    case Polarity::absolute:
      cv::absdiff(grey_, ref_grey_, diff_);
      break;
    case Polarity::darker:
      cv::subtract(ref_grey_, grey_, diff_);
      break;
    case Polarity::lighter:
      cv::subtract(grey_, ref_grey_, diff_);
      break;
  }
  cv::threshold(diff_, binary_, settings_.threshold, 255, cv::THRESH_BINARY);
  cv::warpPerspective(binary_, warped_, to_frame_, covered_.size(),
                      cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT);
  if (static_cast<std::size_t>(cv::countNonZero(warped_)) > change_limit_px_) return false;
  cv::bitwise_or(covered_, warped_, covered_);
  cv::bitwise_and(covered_, free_, counted_);
  areas_.covered_px = static_cast<std::size_t>(cv::countNonZero(counted_));
  areas_.coverage_percent = metrics::coverage_percent(static_cast<double>(areas_.total_px),
                                                      static_cast<double>(areas_.obstacle_px),
                                                      static_cast<double>(areas_.covered_px));
  return true;
}

}  // namespace coverd::camera
