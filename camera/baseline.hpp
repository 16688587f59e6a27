#pragma once
// The straightforward coverage pipeline, whole frames through OpenCV: cvtColor, absdiff (or a
// saturating subtract for one polarity), threshold, warpPerspective (nearest neighbour, the
// same matrix as CoverageMap's table), bitwise_or, countNonZero. The yardstick CoverageMap is
// measured and checked against (coverd bench camera, tests): for the same frames both give the
// same map. Not thread-safe: one owner.

#include <opencv2/core.hpp>

#include "camera/coverage_map.hpp"

namespace coverd::camera {

class BaselineMap {
 public:
  // Same contract as CoverageMap's constructor.
  BaselineMap(const MapSettings& settings, const cv::Mat& reference);

  // CV_8UC3 BGR or CV_8UC1 luma. False when left out, as CoverageMap leaves it out: the frame
  // differs over more than change_limit_px() map pixels (here counted over the whole map).
  bool add_frame(const cv::Mat& frame);
  MapAreas areas() const { return areas_; }
  const cv::Mat& covered() const { return covered_; }
  const cv::Mat& obstacles() const { return obstacles_; }

 private:
  MapSettings settings_;
  cv::Mat to_frame_;  // 3x3 CV_64F, map pixel -> frame pixel
  cv::Mat ref_grey_;
  cv::Mat obstacles_;
  cv::Mat free_;  // 255 where not obstacle
  cv::Mat covered_;
  MapAreas areas_;
  std::size_t change_limit_px_ = 0;
  // Scratch images, kept between frames.
  cv::Mat grey_, diff_, binary_, warped_, counted_;
};

}  // namespace coverd::camera
