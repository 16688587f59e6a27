#pragma once
// The deskewed coverage map in false colour, as the paper's figure 9: covered floor, obstacles
// and missed floor in three distinct colours, with a caption strip below giving C and A_t, A_o,
// A_r and a legend. For `coverd measure --map-out`, run records' map.png and the socket's `map`.

#include <sys/types.h>

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "camera/coverage_map.hpp"

namespace coverd::camera {

// BGR, OpenCV's channel order.
inline const cv::Vec3b kCoveredColour{200, 110, 30};  // blue, as in figure 9
inline const cv::Vec3b kObstacleColour{40, 30, 128};  // maroon, as in figure 9
inline const cv::Vec3b kMissedColour{150, 230, 245};  // pale yellow

// Height of the caption strip, pixels; the image is max(map_w, legend) x (map_h + this).
inline constexpr int kCaptionPx = 56;

// The false-colour image (CV_8UC3). Obstacle wins over covered. With `shrink` > 1 the map is
// that many times smaller on each side (each pixel one of the map's); the caption's figures are
// the whole map's.
cv::Mat map_image(const CoverageMap& map, int shrink = 1);
// map_image() as PNG bytes.
std::vector<std::uint8_t> map_png(const CoverageMap& map, int shrink = 1);
// map_png() within `max_bytes` (for a reply of bounded size): at `shrink` if it fits there, else
// at a larger shrink that fits, which it sets in `shrink`. Start from 1 for the whole map, or
// from the last shrink that fitted (a run's map only grows more detailed) to save encodings.
// Throws std::runtime_error when even a map of kMinShrunkSidePx a side would not fit.
inline constexpr int kMinShrunkSidePx = 64;
std::vector<std::uint8_t> map_png_within(const CoverageMap& map, std::size_t max_bytes,
                                         int& shrink);
// Writes map_image() to `file` (format from its extension), whole or not at all; `mode` for a new
// file, before the umask. Throws std::runtime_error naming the file when it cannot be encoded or
// written.
void write_map_png(const CoverageMap& map, const std::string& file, mode_t mode = 0666);
// Why `file` cannot be written ("No such file or directory", ...), or "" when it can; the file
// is left as it was (a probe that created it removes it).
std::string why_unwritable(const std::string& file);

}  // namespace coverd::camera
