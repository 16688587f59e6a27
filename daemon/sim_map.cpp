#include "daemon/sim_map.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string_view>

#include "config/files.hpp"

namespace coverd::daemon {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kTitleScale = 0.5;
constexpr double kLegendScale = 0.4;
constexpr int kMargin = 8;
constexpr int kSwatchPx = 12;
const cv::Scalar kCaptionBackground(40, 40, 40);
const cv::Scalar kCaptionText(235, 235, 235);
const cv::Scalar kSwatchOutline(200, 200, 200);

cv::Vec3b vec(Bgr c) {
  return {c.b, c.g, c.r};
}
cv::Scalar scalar(Bgr c) {
  return {double(c.b), double(c.g), double(c.r)};
}

std::string percent(double v) {
  if (std::isnan(v)) return "n/a";
  char text[32];
  std::snprintf(text, sizeof text, "%.2f %%", v);
  return text;
}

struct LegendEntry {
  const char* label;
  Bgr colour;
  bool line;  // drawn as a line across the swatch (the path) rather than a filled box
};

constexpr LegendEntry kLegend[] = {
    {"covered once", kMapCoveredOnce, false},
    {"covered 2+", kMapCoveredRepeat, false},
    {"missed", kMapMissed, false},
    {"unreachable", kMapUnreachable, false},
    {"obstacle", kMapObstacle, false},
    {"path", kMapPath, true},
};

int text_width(const std::string& text, double scale) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, scale, 1, &baseline).width;
}

// Width of the legend row: swatch, gap, label, gap before the next entry.
int legend_width() {
  int w = kMargin;
  for (const auto& e : kLegend) w += kSwatchPx + 4 + text_width(e.label, kLegendScale) + 14;
  return w;
}

void fill_cells(const emu::TruthMap& truth, cv::Mat& map) {
  const metrics::CoverageGrid& grid = truth.grid();
  const auto states = grid.states();
  const auto& reachable = truth.reachable();
  const bool has_reachable = reachable.size() == states.size();
  for (int row = 0; row < grid.rows(); ++row) {
    auto* out = map.ptr<cv::Vec3b>(grid.rows() - 1 - row);  // world y up
    for (int col = 0; col < grid.cols(); ++col) {
      const std::size_t i = grid.index(col, row);
      switch (states[i]) {
        case metrics::CellState::blocked:
          out[col] = vec(kMapObstacle);
          break;
        case metrics::CellState::covered:
          out[col] = vec(kMapCoveredOnce);
          break;
        case metrics::CellState::repeated:
          out[col] = vec(kMapCoveredRepeat);
          break;
        case metrics::CellState::free:
          out[col] = !has_reachable || reachable[i] ? vec(kMapMissed) : vec(kMapUnreachable);
          break;
      }
    }
  }
}

// The centre path, with sub-pixel positions (OpenCV puts pixel centres on integer coordinates).
void draw_path(const std::vector<Eigen::Vector2d>& path_m, double cell_m, cv::Mat& map) {
  constexpr int kShift = 4;
  constexpr double kOne = 1 << kShift;
  const double limit = 2.0 * std::max(map.cols, map.rows) + 10;  // far out: a break, no overflow
  auto pixel = [&](const Eigen::Vector2d& p, cv::Point& out) {
    const double x = p.x() / cell_m - 0.5;
    const double y = map.rows - 0.5 - p.y() / cell_m;
    if (!std::isfinite(x) || !std::isfinite(y) || std::abs(x) > limit || std::abs(y) > limit)
      return false;
    out = {static_cast<int>(std::lround(x * kOne)), static_cast<int>(std::lround(y * kOne))};
    return true;
  };
  cv::Point last;
  bool has_last = false;
  for (const auto& p : path_m) {
    cv::Point here;
    if (!pixel(p, here)) {
      has_last = false;
      continue;
    }
    if (has_last) cv::line(map, last, here, scalar(kMapPath), 1, cv::LINE_8, kShift);
    last = here;
    has_last = true;
  }
}

void draw_caption(const emu::TruthSummary& t, cv::Mat& caption) {
  caption.setTo(kCaptionBackground);
  const std::string title = "C_true " + percent(t.coverage_percent) + "  C_reachable " +
                            percent(t.reachable_coverage_percent);
  cv::putText(caption, title, {kMargin, 20}, kFont, kTitleScale, kCaptionText, 1, cv::LINE_AA);
  int x = kMargin;
  const int top = 34;
  for (const auto& e : kLegend) {
    const cv::Rect box(x, top, kSwatchPx, kSwatchPx);
    if (e.line) {
      cv::line(caption, {x, top + kSwatchPx / 2}, {x + kSwatchPx - 1, top + kSwatchPx / 2},
               scalar(e.colour), 1);
    } else {
      cv::rectangle(caption, box, scalar(e.colour), cv::FILLED);
      cv::rectangle(caption, box, kSwatchOutline, 1);
    }
    x += kSwatchPx + 4;
    cv::putText(caption, e.label, {x, top + kSwatchPx - 2}, kFont, kLegendScale, kCaptionText, 1,
                cv::LINE_AA);
    x += text_width(e.label, kLegendScale) + 14;
  }
}

}  // namespace

void write_truth_map_png(const emu::TruthMap& truth, const std::vector<Eigen::Vector2d>& path_m,
                         const std::string& file) {
  const metrics::CoverageGrid& grid = truth.grid();
  const int width = std::max(grid.cols(), legend_width());
  cv::Mat image(grid.rows() + kMapCaptionPx, width, CV_8UC3, kCaptionBackground);
  cv::Mat map = image(cv::Rect(0, 0, grid.cols(), grid.rows()));
  fill_cells(truth, map);
  draw_path(path_m, grid.cell_m(), map);
  cv::Mat caption = image(cv::Rect(0, grid.rows(), width, kMapCaptionPx));
  draw_caption(truth.summary(), caption);

  // Whole or not at all, as the daemon's map.png: encoded first, then written atomically.
  const std::string ext = std::filesystem::path(file).extension().string();
  std::vector<std::uint8_t> bytes;
  try {
    if (ext.empty() || !cv::imencode(ext, image, bytes))
      throw std::runtime_error("cannot write " + file +
                               ": not as an image (is its extension .png?)");
  } catch (const cv::Exception& e) {
    throw std::runtime_error("cannot write " + file + ": " + e.err);
  }
  const std::string_view data(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  if (const std::error_code ec = files::write_file_atomically(file, data))
    throw std::runtime_error("cannot write " + file + ": " + ec.message());
}

}  // namespace coverd::daemon
