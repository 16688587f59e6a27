#pragma once
// The true coverage of a simulated run as a false-colour PNG: one pixel a grid cell, world y up
// (the grid's row 0, y = 0, is the image's bottom map row), the robot's true centre path as a
// 1 px line, and a caption strip below the map with C_true, C_reachable and a colour legend.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "emulator/truth.hpp"

namespace coverd::daemon {

// A colour in OpenCV's channel order.
struct Bgr {
  std::uint8_t b, g, r;
};

inline constexpr Bgr kMapCoveredOnce{60, 200, 60};    // floor the disc touched once
inline constexpr Bgr kMapCoveredRepeat{20, 110, 20};  // ... on two or more separate occasions
inline constexpr Bgr kMapMissed{40, 40, 220};         // reachable floor never touched
inline constexpr Bgr kMapUnreachable{160, 160, 160};  // floor the disc cannot reach from the start
inline constexpr Bgr kMapObstacle{70, 25, 10};        // obstacles (dark blue)
inline constexpr Bgr kMapPath{255, 255, 255};         // the robot's true centre path

// Height of the caption strip under the map, in pixels. The image is
// max(grid cols, the legend's width) x (grid rows + kMapCaptionPx).
inline constexpr int kMapCaptionPx = 56;

// Draws `truth` (cells read through truth.grid() and truth.reachable()) with `path_m`, the
// robot's true centre at successive instants in metres (non-finite points break the line), and
// writes it to `file` whole or not at all; the extension picks the format (".png"). Throws
// std::runtime_error naming the file when it cannot be encoded or written.
void write_truth_map_png(const emu::TruthMap& truth, const std::vector<Eigen::Vector2d>& path_m,
                         const std::string& file);

}  // namespace coverd::daemon
