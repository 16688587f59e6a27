#pragma once
// Tray layouts made up from a seed, for measuring the planner on layouts that are in no file
// (coverd bench planner). The same seed gives the same layout on every platform: the numbers
// come from std::mt19937's raw output, not from the std:: distributions, which differ between
// standard libraries.

#include "config/world.hpp"

namespace coverd::config {

struct RandomTrayOptions {
  double side_m = 0.75;  // square tray
  int min_blocks = 2, max_blocks = 6;
  double min_block_m = 0.05, max_block_m = 0.15;  // each side of an axis-aligned block
  double spacing_m = 0.065;     // between blocks and (when not against it) from a wall
  double wall_share = 0.25;     // blocks pushed against a wall
  double start_clear_m = 0.09;  // no block nearer the start point (0.035, 0.035)
};

// A tray of options.side_m with the robot at (0.035, 0.035) facing +x and blocks placed at
// random under the options' rules (fewer than min_blocks if the tray has no room for them).
World random_tray(unsigned seed, const RandomTrayOptions& options = {});

}  // namespace coverd::config
