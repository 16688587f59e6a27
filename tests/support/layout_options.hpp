#pragma once
// The random blocks of the planner's layout tests (tests/planner/test_layouts.cpp), as options
// of config::random_tray, whose rules tests/config checks for this set too.

#include "config/random_world.hpp"

namespace coverd::testing {

// Two to five axis-aligned blocks, 6-14 cm a side, at least 7 cm apart from each other and from
// the walls (none against one), none within 8 cm of the start.
inline config::RandomTrayOptions layout_test_blocks() {
  config::RandomTrayOptions o;
  o.max_blocks = 5;
  o.min_block_m = 0.06;
  o.max_block_m = 0.14;
  o.spacing_m = 0.07;
  o.wall_share = 0.0;
  o.start_clear_m = 0.08;
  return o;
}

}  // namespace coverd::testing
