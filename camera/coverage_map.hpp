#pragma once
// The incremental coverage map of the paper's section 3: each frame is turned grey by eq. (1),
// compared with the reference frame and thresholded by eqs. (2)-(3), and ORed into the map, all in
// deskewed map space (section 3.2): every map pixel reads the frame pixel nearest to where the
// deskew puts it (a lookup table built once). Obstacles are the red pixels of the deskewed
// reference (section 3.3). A_t, A_o, A_r and C (eq. 8) are current after every frame.
//
// Cost: a frame touches only a window around what differed from the reference in the previous
// frame (the robot), grown while what it finds touches its edge, plus a stripe of 1/128 of the
// map that moves on each frame, so that anything appearing elsewhere is picked up within 128
// frames; a frame with nothing in the window is scanned whole. So the cost follows what changed,
// not the map's size, and the map equals what the whole-frame pipeline (camera/baseline.hpp) makes
// whenever the differing pixels stay within reach of the window, as a moving robot does.
//
// A frame that differs from the reference over more than max_change_percent of the map is not a
// robot moving (a light switched off or on, a camera's auto-exposure settling after a reopen, the
// camera knocked, a person leaning over the tray): ORed in, it would stay covered for good. Such
// a frame is left out of the map whole, and counted. What it differs over is counted in what the
// frame is scanned in: the window, which grows over a change that large, and the stripe, whose
// finds outside the window are taken into it; the scan stops as soon as the count passes the
// limit (at the default, a rejected frame examines about 28 % of the map, where a taken one
// examines a window around the robot). A change that neither reaches in a frame is not seen in
// it, nor mapped.
//
// Not thread-safe: one owner (the camera thread or a tool's loop).

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/homography.hpp"
#include "config/config.hpp"

namespace coverd::camera {

// Which difference of eq. (2) counts: |frame - reference| (the default: the robot may be darker
// or lighter than the floor), reference - frame (a dark robot) or frame - reference (a light one).
using Polarity = config::CameraPolarity;

struct MapSettings {
  Corners corners{};                       // camera.corners
  int map_w = 512;                         // camera.map_size[0]
  int map_h = 512;                         // camera.map_size[1]
  int threshold = 127;                     // camera.threshold: eq. (3), covered when diff > it
  Polarity polarity = Polarity::absolute;  // camera.polarity
  double max_change_percent = 10;          // camera.max_change_percent: a larger change is no robot
};

struct MapAreas {
  std::size_t total_px = 0;     // A_t = map_w x map_h
  std::size_t obstacle_px = 0;  // A_o: red in the deskewed reference
  std::size_t covered_px = 0;   // A_r: covered map pixels that are not obstacle
  double coverage_percent = 0;  // C, eq. (8); NaN when the map is all obstacle
};

// Eq. (1) in cv::cvtColor's fixed point (0.299, 0.587, 0.114 in 15 bits, rounded), so both
// pipelines agree; within 0.0002 of the paper's weights.
inline std::uint8_t luma(std::uint8_t b, std::uint8_t g, std::uint8_t r) {
  return static_cast<std::uint8_t>((b * 3735 + g * 19235 + r * 9798 + (1 << 14)) >> 15);
}

// The obstacle rule of section 3.3 on one deskewed reference pixel: clearly red.
inline bool is_red(std::uint8_t b, std::uint8_t g, std::uint8_t r) {
  const int other = b > g ? b : g;
  return r - other >= 50 && 5 * r >= 8 * other;
}

// Why `s` cannot make a map for frames of frame_w x frame_h (map size out of 1..8192, corners
// not a convex quadrilateral, a corner outside the frame, threshold out of 0..254,
// max_change_percent out of (0, 100]), or "". A frame size of 0 x 0 is one not known yet: all
// but the corners' place in the frame is checked.
std::string settings_problem(const MapSettings& s, int frame_w, int frame_h);

// The most map pixels a frame may differ over and still be mapped: max_change_percent of the map.
std::size_t change_limit_px(const MapSettings& s);

// The frame pixel (index y * frame_w + x) that map pixel i reads: nearest neighbour of the
// deskew, rounded exactly as cv::warpPerspective(INTER_NEAREST | WARP_INVERSE_MAP) rounds it, so
// the two pipelines agree pixel for pixel. -1 where the point falls outside the frame.
std::vector<std::int32_t> sample_table(const MapSettings& s, int frame_w, int frame_h);

class CoverageMap {
 public:
  // `reference`: the arena without the robot, CV_8UC3 BGR. Throws std::invalid_argument with
  // settings_problem() or a wrong reference type.
  CoverageMap(const MapSettings& settings, const cv::Mat& reference);

  // One frame of the reference's size: CV_8UC3 BGR, or CV_8UC1 already luma (a YUYV camera's,
  // yuyv_luma). Throws std::invalid_argument on another size or type. False when the frame was
  // left out: it differs from the reference over more than max_change_percent of the map.
  bool add_frame(const cv::Mat& frame);
  // Forgets the coverage (a new run); keeps the reference and the obstacles.
  void clear();

  MapAreas areas() const;
  std::size_t frames() const { return frames_; }             // frames taken into the map
  std::size_t rejected_frames() const { return rejected_; }  // frames left out, as too changed
  // Map pixels examined by the last add_frame (for the benchmark).
  std::size_t examined_px() const { return examined_px_; }
  // 255 where the robot was seen (on obstacle pixels too, which A_r leaves out), else 0.
  const cv::Mat& covered() const { return covered_; }
  const cv::Mat& obstacles() const { return obstacles_; }  // 255 = obstacle
  const MapSettings& settings() const { return settings_; }
  cv::Size frame_size() const { return {frame_w_, frame_h_}; }

 private:
  struct Box {
    int c0 = 0, r0 = 0, c1 = -1, r1 = -1;  // inclusive; empty when c1 < c0
    bool empty() const { return c1 < c0 || r1 < r0; }
    void add(int c, int r);
    void add(const Box& b);
  };

  Box scan(const Box& window, const cv::Mat& frame);
  template <int Channels, Polarity P>
  Box scan_rows(const Box& window, const std::uint8_t* frame);
  Box full() const { return {0, 0, settings_.map_w - 1, settings_.map_h - 1}; }

  MapSettings settings_;
  int frame_w_ = 0;
  int frame_h_ = 0;
  std::vector<std::int32_t> source_;    // frame pixel of each map pixel
  std::vector<std::uint8_t> ref_luma_;  // the reference's luma at that pixel
  cv::Mat covered_;
  cv::Mat obstacles_;
  std::size_t obstacle_px_ = 0;
  std::size_t covered_px_ = 0;
  std::size_t frames_ = 0;
  std::size_t rejected_ = 0;
  std::size_t examined_px_ = 0;
  std::size_t change_limit_px_ = 0;
  std::size_t differing_px_ = 0;          // this frame's: in the last window scan, and the stripe
  std::vector<std::uint32_t> newly_set_;  // map pixels this frame set, to undo if it is left out
  Box last_found_;                        // what differed in the previous frame
  int stripe_ = 0;                        // next background stripe
};

}  // namespace coverd::camera
