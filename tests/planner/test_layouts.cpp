// Whole runs (daemon::run_simulation) on tray layouts generated here rather than read from
// worlds/ (issue 3): random blocks, obstacles touching the walls, two rooms joined by a doorway,
// a gap narrower than the robot, non-rectilinear polygons. Each run must end on its own (not at
// the budget), cover the reachable floor and not drive the body into things beyond touching.
//
// The random blocks are config::random_tray's (the same layout for a seed on every platform)
// under this file's options; the other layouts are drawn here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <ostream>
#include <string>
#include <vector>

#include "config/random_world.hpp"
#include "config/world.hpp"
#include "daemon/sim_run.hpp"
#include "support/layout_options.hpp"
#include "support/sanitizers.hpp"

namespace coverd::daemon {
namespace {

constexpr double kTray = 0.75;     // 75 x 75 cm tray
constexpr double kStartX = 0.035;  // start pose, kept free
constexpr double kStartY = 0.035;  //

// ---------------------------------------------------------------------------------------------
// Generator

// Counter-clockwise rectangle.
config::Polygon rect(double x, double y, double w, double h) {
  return {{x, y}, {x + w, y}, {x + w, y + h}, {x, y + h}};
}

// Regular polygon, counter-clockwise, first vertex at angle `phase_rad` from +x.
config::Polygon regular(double cx, double cy, double r, int n, double phase_rad) {
  config::Polygon p;
  for (int i = 0; i < n; ++i) {
    const double a = phase_rad + 2.0 * std::numbers::pi * i / n;
    p.emplace_back(cx + r * std::cos(a), cy + r * std::sin(a));
  }
  return p;
}

config::World empty_tray(const std::string& name) {
  config::World w;
  w.name = name;
  w.width_m = kTray;
  w.height_m = kTray;
  w.start = {kStartX, kStartY, 0.0};
  return w;
}

// 1. Two to five axis-aligned blocks, 6-14 cm a side, at least 7 cm apart from each other and
// from the walls, none within 8 cm of the start: config::random_tray's generator with the
// options of tests/support/layout_options.hpp (tests/config checks its rules for them).
config::World random_blocks(unsigned seed) {
  config::World w = config::random_tray(seed, testing::layout_test_blocks());
  w.name = "random-blocks-" + std::to_string(seed);
  return w;
}

// 2. Blocks flush against the walls: a 10 x 25 cm block hanging from the top wall, one sticking
// out of the right wall, one standing on the bottom wall, one in the top-right corner (touching
// two walls) and a thin one sticking out of the left wall.
config::World wall_blocks() {
  config::World w = empty_tray("wall-blocks");
  w.obstacles = {
      rect(0.30, 0.50, 0.10, 0.25),  // top wall
      rect(0.60, 0.20, 0.15, 0.10),  // right wall
      rect(0.40, 0.00, 0.10, 0.12),  // bottom wall
      rect(0.62, 0.62, 0.13, 0.13),  // top-right corner
      rect(0.00, 0.30, 0.12, 0.06),  // left wall
  };
  return w;
}

// 3. Two rooms: a 2 cm wall across the tray at y = 0.40 (0.39..0.41) with a 10 cm doorway
// starting at `door_x`, made of two rectangles touching the side walls.
config::World two_rooms(double door_x) {
  config::World w = empty_tray("two-rooms-" + std::to_string(std::lround(door_x * 1000.0)));
  constexpr double kDoor = 0.10;
  w.obstacles = {
      rect(0.0, 0.39, door_x, 0.02),
      rect(door_x + kDoor, 0.39, kTray - door_x - kDoor, 0.02),
  };
  return w;
}

// 4. A gap narrower than the robot: the wall across the tray at y = 0.40 again, but its left
// part is two rectangles only 4 cm apart (x 0.26..0.30), too narrow for the 53 mm body; the upper
// room must be reached the other way round, through a 10 cm doorway at x 0.55..0.65.
config::World narrow_gap() {
  config::World w = empty_tray("narrow-gap");
  w.obstacles = {
      rect(0.00, 0.39, 0.26, 0.02),
      rect(0.30, 0.39, 0.25, 0.02),
      rect(0.65, 0.39, 0.10, 0.02),
  };
  return w;
}

// 5. Non-rectilinear obstacles in the middle of the tray.
config::World pentagon() {
  config::World w = empty_tray("pentagon");
  w.obstacles = {regular(0.40, 0.40, 0.12, 5, std::numbers::pi / 2.0)};
  return w;
}

// 6. A block leaving a column 8 cm wide (the robot is 5.3 cm) beside the right wall: the zigzag
// there has strips of under 3 cm between shifts, and the floor beside it inside the block was
// never seen.
config::World narrow_column() {
  config::World w = empty_tray("narrow-column");
  w.obstacles = {rect(0.55, 0.30, 0.12, 0.10)};
  return w;
}

// 7. A layout of coverd bench planner's (config::random_tray, seed 162): six blocks, two of them
// against the left wall, a passage 6.7 cm wide between one of them and a block beside. With
// 10 mm of pose error the robot no longer fits through where it came; replanning through it
// again and again gave up the whole upper third (C 64 %).
config::World generated_162() {
  return config::random_tray(162);
}

config::World diamond() {  // a 14 cm square turned by 45 degrees
  config::World w = empty_tray("diamond");
  w.obstacles = {regular(0.42, 0.38, 0.10, 4, 0.0)};
  return w;
}

// ---------------------------------------------------------------------------------------------
// Generator checks (no simulation)

TEST(LayoutGenerator, PolygonsAreCounterClockwise) {
  for (const config::World& w : {pentagon(), diamond(), wall_blocks()}) {
    for (const config::Polygon& p : w.obstacles) {
      double area2 = 0.0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        const Eigen::Vector2d& u = p[i];
        const Eigen::Vector2d& v = p[(i + 1) % p.size()];
        area2 += u.x() * v.y() - v.x() * u.y();
      }
      EXPECT_GT(area2, 0.0) << w.name;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Runs

struct LayoutCase {
  const char* name;
  config::World (*make)();
  bool ideal;
  // Floor for C_reachable_true, set a few points below what the current planner achieves
  // (measured figures at kCases), never below 80 % on ideal sensing. The targets are
  // higher (near-complete coverage, cf. the 99 % / 97 % floors test_planner.cpp sets for the
  // worlds/ files): these floors catch regressions, they do not certify the targets.
  double min_c_reachable;
  double max_e;  // today's E and a margin: a planner that dithers in a corner shows here
};

// gtest prints a parameter in CTest names and failure messages: the name, not its bytes.
void PrintTo(const LayoutCase& c, std::ostream* os) {
  *os << c.name;
}

config::World random_blocks_3() {
  return random_blocks(3);
}
config::World random_blocks_7() {
  return random_blocks(7);
}
config::World random_blocks_11() {
  return random_blocks(11);
}
config::World two_rooms_middle() {
  return two_rooms(0.325);
}
config::World two_rooms_right() {
  return two_rooms(0.60);
}

class LayoutRun : public ::testing::TestWithParam<LayoutCase> {};

TEST_P(LayoutRun, TerminatesCoversAndDoesNotCollide) {
  const LayoutCase& c = GetParam();
  SimOptions o;
  o.world = c.make();
  o.seed = 1;
  o.budget_s = 3000.0;
  o.model = sim_noise(c.ideal);
  const SimSummary s = run_simulation(o);
  std::printf(
      "%-18s %-5s obstacles %zu: finished %d C_true %.2f %% C_reachable %.2f %% E %.3f "
      "sim %.0f s wall %.2f s collisions %d contacts %d landmarks %zu subregions %zu\n",
      o.world.name.c_str(), c.ideal ? "ideal" : "noisy", o.world.obstacles.size(),
      s.finished ? 1 : 0, s.c_true, s.c_reachable_true, s.e, s.sim_s, s.wall_s, s.collisions,
      s.contacts, s.planner.landmarks.size(), s.planner.subregions.size());
  EXPECT_TRUE(s.finished) << "cut at the budget after " << s.sim_s << " s";
  EXPECT_LT(s.sim_s, o.budget_s);
  EXPECT_GE(s.c_reachable_true, c.min_c_reachable);
  EXPECT_LE(s.collisions, 20);
  EXPECT_LE(s.e, c.max_e);
  // A sanity bound on speed (the paper tray's target is 1 s, coverd sim prints it), not kept
  // under a sanitizer: there the run's wall time is the instrumentation's and the machine's.
  if (!testing::kSanitized) {
    EXPECT_LT(s.wall_s, 5.0);
  }
}

// Measured on 2026-12-20 (seed 1): C_reachable %, E, collisions, sim s. Most of the missed
// floor is thin strips along walls and obstacle sides. The C floors are a few points below,
// the E bounds 0.1 above; issue 3's targets are higher. narrow_column's bound is tighter:
// before the zigzag counted only the floor beside where it swept, it shifted up and down in the
// column for a minute (E 1.226, 384 s); today's E has 0.9 m of travel back to a piece beside
// the right wall that a strip placed on arrival left.
const LayoutCase kCases[] = {
    {"random_blocks_3", random_blocks_3, true, 93.0, 1.43},           // 98.43  1.329  0  404
    {"random_blocks_7", random_blocks_7, true, 93.0, 1.41},           // 97.46  1.314  1  416
    {"random_blocks_11", random_blocks_11, true, 93.0, 1.35},         // 98.90  1.249  1  360
    {"random_blocks_7_noisy", random_blocks_7, false, 90.0, 1.38},    // 97.49  1.277  8  404
    {"wall_blocks", wall_blocks, true, 95.0, 1.42},                   // 98.54  1.318  1  364
    {"two_rooms_middle", two_rooms_middle, true, 95.0, 1.30},         // 99.29  1.198  2  327
    {"two_rooms_middle_noisy", two_rooms_middle, false, 90.0, 1.34},  // 98.04  1.238  5  316
    {"two_rooms_right", two_rooms_right, true, 95.0, 1.38},           // 99.40  1.283  1  328
    {"narrow_gap", narrow_gap, true, 95.0, 1.34},                     // 99.05  1.244  1  317
    {"narrow_column", narrow_column, true, 95.0, 1.28},               // 99.14  1.236  0  296
    {"generated_162", generated_162, true, 93.0, 1.47},               // 98.27  1.372  0  443
    {"pentagon", pentagon, true, 95.0, 1.32},                         // 98.49  1.219  1  351
    {"diamond", diamond, true, 93.0, 1.40},                           // 98.38  1.301  3  365
    {"diamond_noisy", diamond, false, 90.0, 1.38},                    // 97.49  1.275  8  354
};

INSTANTIATE_TEST_SUITE_P(Layouts, LayoutRun, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<LayoutCase>& p) {
                           return std::string(p.param.name);
                         });

}  // namespace
}  // namespace coverd::daemon
