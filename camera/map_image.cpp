#include "camera/map_image.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string_view>

#include "config/files.hpp"

namespace coverd::camera {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr int kMargin = 8;
constexpr int kSwatchPx = 12;
const cv::Scalar kBackground(40, 40, 40);
const cv::Scalar kText(235, 235, 235);

struct Entry {
  const char* label;
  cv::Vec3b colour;
};
const Entry kLegend[] = {
    {"covered", kCoveredColour}, {"obstacle", kObstacleColour}, {"missed", kMissedColour}};

int text_width(const std::string& text, double scale) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, 1, &baseline).width;
}

std::string title(const MapAreas& a) {
  char text[160];
  if (std::isnan(a.coverage_percent)) {
    std::snprintf(text, sizeof text, "C n/a  (no floor)");
  } else {
    std::snprintf(text, sizeof text, "C %.2f %%  A_r %zu  A_o %zu  A_t %zu", a.coverage_percent,
                  a.covered_px, a.obstacle_px, a.total_px);
  }
  return text;
}

}  // namespace

cv::Mat map_image(const CoverageMap& map, int shrink) {
  const cv::Mat& covered = map.covered();
  const cv::Mat& obstacles = map.obstacles();
  cv::Mat colours(covered.size(), CV_8UC3);
  for (int r = 0; r < covered.rows; ++r) {
    const auto* c = covered.ptr<std::uint8_t>(r);
    const auto* o = obstacles.ptr<std::uint8_t>(r);
    auto* out = colours.ptr<cv::Vec3b>(r);
    for (int x = 0; x < covered.cols; ++x)
      out[x] = o[x] ? kObstacleColour : c[x] ? kCoveredColour : kMissedColour;
  }
  if (shrink > 1) {
    // Nearest: every pixel stays one of the three colours.
    const cv::Size small(std::max(1, covered.cols / shrink), std::max(1, covered.rows / shrink));
    cv::resize(colours, colours, small, 0, 0, cv::INTER_NEAREST);
  }
  const std::string heading = title(map.areas());
  const int width = std::max(colours.cols, text_width(heading, 0.45) + 2 * kMargin);
  cv::Mat image(colours.rows + kCaptionPx, width, CV_8UC3, kBackground);
  colours.copyTo(image(cv::Rect(0, 0, colours.cols, colours.rows)));
  const int top = colours.rows;
  cv::putText(image, heading, {kMargin, top + 20}, kFont, 0.45, kText, 1, cv::LINE_AA);
  int x = kMargin;
  for (const auto& e : kLegend) {
    const cv::Rect box(x, top + 32, kSwatchPx, kSwatchPx);
    cv::rectangle(image, box, cv::Scalar(e.colour[0], e.colour[1], e.colour[2]), cv::FILLED);
    cv::rectangle(image, box, cv::Scalar(200, 200, 200), 1);
    x += kSwatchPx + 4;
    cv::putText(image, e.label, {x, top + 32 + kSwatchPx - 2}, kFont, 0.4, kText, 1, cv::LINE_AA);
    x += text_width(e.label, 0.4) + 14;
  }
  return image;
}

std::vector<std::uint8_t> map_png(const CoverageMap& map, int shrink) {
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".png", map_image(map, shrink), bytes))
    throw std::runtime_error("cannot encode the coverage map as PNG");
  return bytes;
}

std::vector<std::uint8_t> map_png_within(const CoverageMap& map, std::size_t max_bytes,
                                         int& shrink) {
  const int side = std::max(map.covered().cols, map.covered().rows);
  const int most = std::max(1, side / kMinShrunkSidePx);
  shrink = std::clamp(shrink, 1, most);
  for (;;) {
    auto bytes = map_png(map, shrink);
    if (bytes.size() <= max_bytes) return bytes;
    if (shrink == most)
      throw std::runtime_error("the coverage map's PNG does not fit in " +
                               std::to_string(max_bytes) + " bytes even at " +
                               std::to_string(side / shrink) + " pixels a side");
    // A map's PNG shrinks about as its side does (its rows are long runs of one colour): jump to
    // the shrink that should fit rather than encode every one on the way.
    const int guess = static_cast<int>(
        std::ceil(shrink * static_cast<double>(bytes.size()) / static_cast<double>(max_bytes)));
    shrink = std::min(std::max(shrink + 1, guess), most);
  }
}

void write_map_png(const CoverageMap& map, const std::string& file, mode_t mode) {
  // Whole or not at all: encoded first, written beside the file, then renamed over it, so that
  // a reader (or a kill) never meets part of an image.
  const std::string ext = std::filesystem::path(file).extension().string();
  std::vector<std::uint8_t> bytes;
  bool encoded = false;
  try {
    encoded = !ext.empty() && cv::imencode(ext, map_image(map), bytes);
  } catch (const cv::Exception&) {
  }
  if (!encoded) {
    const std::string why = why_unwritable(file);
    throw std::runtime_error("cannot write " + file + ": " +
                             (why.empty() ? "not as an image (is its extension .png?)" : why));
  }
  const std::string_view data(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (const std::error_code ec = files::write_file_atomically(file, data, mode)) {
    const std::string why = why_unwritable(file);
    throw std::runtime_error("cannot write " + file + ": " + (why.empty() ? ec.message() : why));
  }
}

std::string why_unwritable(const std::string& file) {
  std::error_code ec;
  const bool existed = std::filesystem::exists(file, ec);
  std::FILE* f = std::fopen(file.c_str(), "ab");
  if (!f) return std::strerror(errno);
  std::fclose(f);
  if (!existed) std::filesystem::remove(file, ec);
  return {};
}

}  // namespace coverd::camera
