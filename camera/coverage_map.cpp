#include "camera/coverage_map.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "metrics/equations.hpp"

namespace coverd::camera {

namespace {

// Rows of the background stripe: the map is swept once every kStripes frames.
constexpr int kStripes = 128;
// How far beyond the last frame's finding the window reaches, in map pixels, and its first step
// of growth when what it finds touches its edge.
constexpr int kMarginPx = 6;

std::string point_text(const Eigen::Vector2d& p) {
  char text[64];
  std::snprintf(text, sizeof text, "(%g, %g)", p.x(), p.y());
  return text;
}

}  // namespace

std::string settings_problem(const MapSettings& s, int frame_w, int frame_h) {
  if (s.map_w < 1 || s.map_h < 1 || s.map_w > 8192 || s.map_h > 8192)
    return "the map size must be 1..8192 pixels each way, not " + std::to_string(s.map_w) + " x " +
           std::to_string(s.map_h);
  if (s.threshold < 0 || s.threshold > 254)
    return "the threshold must be in 0..254, not " + std::to_string(s.threshold);
  if (!(s.max_change_percent > 0 && s.max_change_percent <= 100))
    return "the largest change must be more than 0 and at most 100 percent of the map, not " +
           std::to_string(s.max_change_percent);
  if (auto why = quad_problem(s.corners)) return *why;
  if (frame_w == 0 && frame_h == 0) return {};
  for (std::size_t i = 0; i < s.corners.size(); ++i) {
    const auto& p = s.corners[i];
    if (p.x() < 0 || p.y() < 0 || p.x() > frame_w - 1 || p.y() > frame_h - 1)
      return "corner " + std::to_string(i) + " " + point_text(p) + " lies outside the " +
             std::to_string(frame_w) + " x " + std::to_string(frame_h) + " frame";
  }
  return {};
}

std::size_t change_limit_px(const MapSettings& s) {
  const double total = static_cast<double>(s.map_w) * s.map_h;
  return static_cast<std::size_t>(std::floor(total * s.max_change_percent / 100.0));
}

std::vector<std::int32_t> sample_table(const MapSettings& s, int frame_w, int frame_h) {
  const Eigen::Matrix3d m = map_to_frame(s.corners, s.map_w, s.map_h);
  const double M[9] = {m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1),
                       m(1, 2), m(2, 0), m(2, 1), m(2, 2)};
  // cv::warpPerspective works in blocks and evaluates the matrix from each block's first column
  // (imgwarp.cpp, WarpPerspectiveInvoker); the same sums in the same order give the same bits.
  constexpr int kBlock = 32;
  const int bh0 = std::min(kBlock / 2, s.map_h);
  const int bw0 = std::min(kBlock * kBlock / bh0, s.map_w);
  std::vector<std::int32_t> table(static_cast<std::size_t>(s.map_w) * s.map_h);
  for (int y = 0; y < s.map_h; ++y) {
    for (int x = 0; x < s.map_w; x += bw0) {
      const double x0 = M[0] * x + M[1] * y + M[2];
      const double y0 = M[3] * x + M[4] * y + M[5];
      const double w0 = M[6] * x + M[7] * y + M[8];
      const int bw = std::min(bw0, s.map_w - x);
      for (int x1 = 0; x1 < bw; ++x1) {
        double w = w0 + M[6] * x1;
        w = w != 0.0 ? 1.0 / w : 0.0;
        const double fx =
            std::max(double(INT_MIN), std::min(double(INT_MAX), (x0 + M[0] * x1) * w));
        const double fy =
            std::max(double(INT_MIN), std::min(double(INT_MAX), (y0 + M[3] * x1) * w));
        const long sx = std::lrint(fx);
        const long sy = std::lrint(fy);
        const bool inside = sx >= 0 && sy >= 0 && sx < frame_w && sy < frame_h;
        table[static_cast<std::size_t>(y) * s.map_w + x + x1] =
            inside ? static_cast<std::int32_t>(sy * frame_w + sx) : -1;
      }
    }
  }
  return table;
}

void CoverageMap::Box::add(int c, int r) {
  if (empty()) {
    c0 = c1 = c;
    r0 = r1 = r;
    return;
  }
  c0 = std::min(c0, c);
  c1 = std::max(c1, c);
  r0 = std::min(r0, r);
  r1 = std::max(r1, r);
}

void CoverageMap::Box::add(const Box& b) {
  if (b.empty()) return;
  add(b.c0, b.r0);
  add(b.c1, b.r1);
}

CoverageMap::CoverageMap(const MapSettings& settings, const cv::Mat& reference)
    : settings_(settings), frame_w_(reference.cols), frame_h_(reference.rows) {
  if (reference.type() != CV_8UC3 || reference.empty())
    throw std::invalid_argument("the reference must be a colour (8-bit BGR) image");
  if (auto why = settings_problem(settings, frame_w_, frame_h_); !why.empty())
    throw std::invalid_argument(why);
  source_ = sample_table(settings, frame_w_, frame_h_);
  change_limit_px_ = change_limit_px(settings);
  ref_luma_.resize(source_.size());
  covered_ = cv::Mat::zeros(settings.map_h, settings.map_w, CV_8UC1);
  obstacles_ = cv::Mat::zeros(settings.map_h, settings.map_w, CV_8UC1);
  const cv::Mat ref = reference.isContinuous() ? reference : reference.clone();
  const std::uint8_t* px = ref.ptr<std::uint8_t>();
  std::uint8_t* obstacle = obstacles_.ptr<std::uint8_t>();
  for (std::size_t i = 0; i < source_.size(); ++i) {
    // Unreachable after settings_problem(): a convex quadrilateral inside the frame.
    if (source_[i] < 0) throw std::invalid_argument("the deskew samples outside the frame");
    const std::uint8_t* p = px + 3 * static_cast<std::size_t>(source_[i]);
    ref_luma_[i] = luma(p[0], p[1], p[2]);
    if (is_red(p[0], p[1], p[2])) {
      obstacle[i] = 255;
      ++obstacle_px_;
    }
  }
}

void CoverageMap::clear() {
  covered_.setTo(0);
  covered_px_ = 0;
  frames_ = 0;
  rejected_ = 0;
  differing_px_ = 0;
  last_found_ = {};
}

MapAreas CoverageMap::areas() const {
  MapAreas a;
  a.total_px = source_.size();
  a.obstacle_px = obstacle_px_;
  a.covered_px = covered_px_;
  a.coverage_percent =
      metrics::coverage_percent(static_cast<double>(a.total_px), static_cast<double>(a.obstacle_px),
                                static_cast<double>(a.covered_px));
  return a;
}

template <int Channels, Polarity P>
CoverageMap::Box CoverageMap::scan_rows(const Box& win, const std::uint8_t* frame) {
  Box found;
  const int w = settings_.map_w;
  const int threshold = settings_.threshold;
  std::uint8_t* covered = covered_.ptr<std::uint8_t>();
  const std::uint8_t* obstacle = obstacles_.ptr<std::uint8_t>();
  std::size_t newly = 0;
  std::size_t differing = 0;
  for (int r = win.r0; r <= win.r1; ++r) {
    const std::size_t row = static_cast<std::size_t>(r) * w;
    const std::int32_t* src = source_.data() + row;
    const std::uint8_t* ref = ref_luma_.data() + row;
    int first = -1, last = -1;
    for (int c = win.c0; c <= win.c1; ++c) {
      int g;
      if constexpr (Channels == 3) {
        const std::uint8_t* p = frame + 3 * static_cast<std::size_t>(src[c]);
        g = luma(p[0], p[1], p[2]);
      } else {
        g = frame[src[c]];
      }
      int d;
      if constexpr (P == Polarity::absolute) {
        d = std::abs(g - ref[c]);
      } else if constexpr (P == Polarity::darker) {
        d = ref[c] - g;
      } else {
        d = g - ref[c];
      }
      if (d <= threshold) continue;
      ++differing;
      if (first < 0) first = c;
      last = c;
      const std::size_t i = row + c;
      if (covered[i] == 0) {
        covered[i] = 255;
        newly += obstacle[i] == 0;
        newly_set_.push_back(static_cast<std::uint32_t>(i));
      }
    }
    if (first >= 0) {
      found.add(first, r);
      found.add(last, r);
    }
    // Past the limit the frame is left out whatever the rest holds.
    if (differing_px_ + differing > change_limit_px_) break;
  }
  covered_px_ += newly;
  differing_px_ += differing;
  examined_px_ += static_cast<std::size_t>(win.c1 - win.c0 + 1) * (win.r1 - win.r0 + 1);
  return found;
}

CoverageMap::Box CoverageMap::scan(const Box& win, const cv::Mat& frame) {
  const std::uint8_t* px = frame.ptr<std::uint8_t>();
  const bool grey = frame.channels() == 1;
  switch (settings_.polarity) {
    case Polarity::absolute:
      return grey ? scan_rows<1, Polarity::absolute>(win, px)
                  : scan_rows<3, Polarity::absolute>(win, px);
    case Polarity::darker:
      return grey ? scan_rows<1, Polarity::darker>(win, px)
                  : scan_rows<3, Polarity::darker>(win, px);
    case Polarity::lighter:
      return grey ? scan_rows<1, Polarity::lighter>(win, px)
                  : scan_rows<3, Polarity::lighter>(win, px);
  }
  return {};
}

bool CoverageMap::add_frame(const cv::Mat& frame_in) {
  if (frame_in.cols != frame_w_ || frame_in.rows != frame_h_)
    throw std::invalid_argument("a " + std::to_string(frame_in.cols) + " x " +
                                std::to_string(frame_in.rows) + " frame for a " +
                                std::to_string(frame_w_) + " x " + std::to_string(frame_h_) +
                                " reference");
  if (frame_in.type() != CV_8UC3 && frame_in.type() != CV_8UC1)
    throw std::invalid_argument("frames must be 8-bit BGR or 8-bit luma");
  const cv::Mat frame = frame_in.isContinuous() ? frame_in : frame_in.clone();
  examined_px_ = 0;
  newly_set_.clear();
  const Box all = full();
  // Each window scan covers the one before it, so its count is the frame's count so far.
  const auto scan_window = [&](const Box& win) {
    differing_px_ = 0;
    return scan(win, frame);
  };
  const auto too_changed = [&] { return differing_px_ > change_limit_px_; };
  // Grow towards every side that what was found touches, until it touches none (or the map's
  // edge): a blob is then wholly inside. Rescanning is harmless, the OR is idempotent. The step
  // doubles each time, so that a large blob costs a few scans of about its size, not dozens.
  const auto grow = [&](Box& win, Box& found) {
    for (int step = kMarginPx; !found.empty() && !too_changed(); step *= 2) {
      Box grown = win;
      if (found.c0 == win.c0) grown.c0 = std::max(0, win.c0 - step);
      if (found.r0 == win.r0) grown.r0 = std::max(0, win.r0 - step);
      if (found.c1 == win.c1) grown.c1 = std::min(all.c1, win.c1 + step);
      if (found.r1 == win.r1) grown.r1 = std::min(all.r1, win.r1 + step);
      if (grown.c0 == win.c0 && grown.r0 == win.r0 && grown.c1 == win.c1 && grown.r1 == win.r1)
        return;
      win = grown;
      found = scan_window(win);
    }
  };
  Box win = all;
  if (!last_found_.empty())
    win = {std::max(0, last_found_.c0 - kMarginPx), std::max(0, last_found_.r0 - kMarginPx),
           std::min(all.c1, last_found_.c1 + kMarginPx),
           std::min(all.r1, last_found_.r1 + kMarginPx)};
  Box found = scan_window(win);
  grow(win, found);
  // The robot left the window (a jump, or it left the view): look everywhere, this frame.
  if (found.empty() && !too_changed()) found = scan_window(win = all);
  // The background stripe, so that a second thing in view is found within kStripes frames: its
  // rows outside the window. What it finds there is taken in whole, as the robot is, so that
  // the count covers it before the frame is taken (a change the window and the stripe do not
  // reach in this frame is neither seen nor mapped in it).
  const int rows = (settings_.map_h + kStripes - 1) / kStripes;
  const int r0 = stripe_ * rows;
  stripe_ = (stripe_ + 1) % kStripes;
  const bool whole = win.c0 == all.c0 && win.r0 == all.r0 && win.c1 == all.c1 && win.r1 == all.r1;
  if (!too_changed() && !whole && r0 < settings_.map_h) {
    const int r1 = std::min(all.r1, r0 + rows - 1);
    Box elsewhere;
    const auto part = [&](int c0, int pr0, int c1, int pr1) {
      if (c0 <= c1 && pr0 <= pr1) elsewhere.add(scan({c0, pr0, c1, pr1}, frame));
    };
    part(0, r0, all.c1, std::min(r1, win.r0 - 1));                   // above the window
    part(0, std::max(r0, win.r1 + 1), all.c1, r1);                   // below it
    const int m0 = std::max(r0, win.r0), m1 = std::min(r1, win.r1);  // beside it
    part(0, m0, win.c0 - 1, m1);
    part(win.c1 + 1, m0, all.c1, m1);
    if (!elsewhere.empty() && !too_changed()) {
      win.add(elsewhere);
      found = scan_window(win);
      grow(win, found);
    }
  }
  if (too_changed()) {
    // Left out whole: what it set is unset, and the next frame starts from the last taken one's.
    std::uint8_t* covered = covered_.ptr<std::uint8_t>();
    const std::uint8_t* obstacle = obstacles_.ptr<std::uint8_t>();
    for (const std::uint32_t i : newly_set_) {
      covered[i] = 0;
      covered_px_ -= obstacle[i] == 0;
    }
    ++rejected_;
    return false;
  }
  ++frames_;
  last_found_ = found;
  return true;
}

}  // namespace coverd::camera
