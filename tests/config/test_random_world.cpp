// The made-up tray layouts of coverd bench planner: the same for a seed everywhere, within the
// tray, apart as the rules say, clear of the start, and written as world files parse_world reads.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "config/random_world.hpp"
#include "support/layout_options.hpp"

namespace coverd::config {
namespace {

struct Bounds {
  double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
};

Bounds bounds(const Polygon& p) {
  Bounds b;
  for (const Eigen::Vector2d& v : p) {
    b.x0 = std::min(b.x0, v.x());
    b.y0 = std::min(b.y0, v.y());
    b.x1 = std::max(b.x1, v.x());
    b.y1 = std::max(b.y1, v.y());
  }
  return b;
}

double gap(const Bounds& a, const Bounds& b) {
  return std::hypot(std::max({0.0, a.x0 - b.x1, b.x0 - a.x1}),
                    std::max({0.0, a.y0 - b.y1, b.y0 - a.y1}));
}

TEST(RandomTray, TheSameSeedGivesTheSameLayout) {
  const World a = random_tray(7), b = random_tray(7), c = random_tray(8);
  EXPECT_EQ(world_json(a), world_json(b));
  EXPECT_NE(world_json(a), world_json(c));
  EXPECT_EQ(a.name, "generated-7");
}

// Over seeds 1-60: the options' block count, sizes, spacing and start clearance; returns how
// many blocks of how many lie against a wall.
std::pair<int, int> check_rules(const RandomTrayOptions& o) {
  std::set<std::size_t> counts;
  int against_wall = 0, blocks = 0;
  for (unsigned seed = 1; seed <= 60; ++seed) {
    const World w = random_tray(seed, o);
    counts.insert(w.obstacles.size());
    EXPECT_GE(static_cast<int>(w.obstacles.size()), o.min_blocks) << seed;
    EXPECT_LE(static_cast<int>(w.obstacles.size()), o.max_blocks) << seed;
    for (std::size_t i = 0; i < w.obstacles.size(); ++i) {
      const Bounds b = bounds(w.obstacles[i]);
      ++blocks;
      EXPECT_GE(b.x0, 0.0);
      EXPECT_GE(b.y0, 0.0);
      EXPECT_LE(b.x1, o.side_m + 1e-12);
      EXPECT_LE(b.y1, o.side_m + 1e-12);
      EXPECT_GE(b.x1 - b.x0, o.min_block_m);
      EXPECT_LT(b.y1 - b.y0, o.max_block_m);
      const double sx = std::max({0.0, b.x0 - 0.035, 0.035 - b.x1});
      const double sy = std::max({0.0, b.y0 - 0.035, 0.035 - b.y1});
      EXPECT_GE(std::hypot(sx, sy), o.start_clear_m) << seed;
      const bool walled = b.x0 == 0.0 || b.y0 == 0.0 || b.x1 == o.side_m || b.y1 == o.side_m;
      if (walled) {
        ++against_wall;
      } else {
        EXPECT_GE(std::min({b.x0, b.y0, o.side_m - b.x1, o.side_m - b.y1}), o.spacing_m) << seed;
      }
      for (std::size_t k = 0; k < i; ++k)
        EXPECT_GE(gap(b, bounds(w.obstacles[k])), o.spacing_m) << seed;
    }
  }
  EXPECT_GE(counts.size(), std::min<std::size_t>(4, o.max_blocks - o.min_blocks + 1));
  return {against_wall, blocks};
}

TEST(RandomTray, BlocksKeepTheRules) {
  const auto [against_wall, blocks] = check_rules({});
  EXPECT_GT(against_wall, blocks / 10);
  EXPECT_LT(against_wall, blocks / 2);
}

// The planner layout tests' options (tests/planner/test_layouts.cpp): none against a wall.
TEST(RandomTray, OptionsWithNoWallShareKeepEveryBlockOffTheWalls) {
  const auto [against_wall, blocks] = check_rules(testing::layout_test_blocks());
  EXPECT_EQ(against_wall, 0);
  EXPECT_GT(blocks, 60 * 2);
}

TEST(RandomTray, ItsWorldFileReadsBack) {
  const World w = random_tray(3);
  const World back = parse_world(world_json(w), "generated-3.json");
  EXPECT_EQ(back.name, w.name);
  EXPECT_DOUBLE_EQ(back.width_m, 0.75);
  ASSERT_EQ(back.obstacles.size(), w.obstacles.size());
  for (std::size_t i = 0; i < w.obstacles.size(); ++i) {
    const Bounds a = bounds(w.obstacles[i]), b = bounds(back.obstacles[i]);
    EXPECT_DOUBLE_EQ(a.x0, b.x0);
    EXPECT_DOUBLE_EQ(a.y1, b.y1);
  }
  EXPECT_DOUBLE_EQ(back.start.x_m, 0.035);
}

}  // namespace
}  // namespace coverd::config
