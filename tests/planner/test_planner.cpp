// Whole runs on the shared worlds: the emulator's physics, odometry from its encoders and the
// planner at 50 Hz, with the true coverage on the 1 mm grid (daemon::run_simulation, the
// engine of `coverd sim`). Runs are deterministic per seed. The floors below are what the
// planner reaches today with a margin; issue 3's targets are higher (>= 99 % and E <= 1.12
// with ideal sensing, >= 97 % and E <= 1.25 with the default noise) and are printed, not
// asserted, until they are met (planner/DESIGN.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <ostream>
#include <string>

#include "config/robot_params.hpp"
#include "config/world.hpp"
#include "daemon/sim_run.hpp"
#include "emulator/sim_robot.hpp"

namespace coverd::daemon {
namespace {

std::string path(const char* world) {
  return std::string(COVERD_SOURCE_DIR) + "/worlds/" + world + ".json";
}

SimSummary run(const char* world, bool ideal, unsigned seed) {
  SimOptions o;
  o.world = config::load_world(path(world));
  o.seed = seed;
  o.budget_s = 2000.0;
  o.model = sim_noise(ideal);
  const SimSummary s = run_simulation(o);
  std::printf(
      "%-12s %-5s seed %u: C_reachable %.2f %% (target %s) E %.3f (target %s) sim %.0f s "
      "wall %.2f s collisions %d landmarks %zu subregions %zu\n",
      world, ideal ? "ideal" : "noisy", seed, s.c_reachable_true, ideal ? ">= 99" : ">= 97", s.e,
      ideal ? "<= 1.12" : "<= 1.25", s.sim_s, s.wall_s, s.collisions, s.planner.landmarks.size(),
      s.planner.subregions.size());
  return s;
}

void check(const SimSummary& s, double min_reachable, double max_e) {
  EXPECT_TRUE(s.finished) << "the planner did not end on its own within the budget";
  EXPECT_GE(s.c_reachable_true, min_reachable);
  EXPECT_LE(s.e, max_e);
  EXPECT_LE(s.collisions, 15) << "driven into walls or obstacles beyond touching";
  EXPECT_FALSE(s.planner.landmarks.empty());
  EXPECT_FALSE(s.planner.subregions.empty());
  for (const auto& sub : s.planner.subregions) EXPECT_GT(sub.strips, 0);
  // The planner's odometry, by motion, is the path driven (the encoders count on a little
  // while the wheels slip), and the strips take most of it.
  const auto& p = s.planner;
  const double driven = p.driven_m();
  EXPECT_NEAR(driven, s.d_a_m, 0.05 * s.d_a_m);
  EXPECT_GT(p.strip_m, 0.6 * driven);
  EXPECT_GE(std::min({p.shift_m, p.travel_m, p.other_m}), 0.0);
}

struct WorldCase {
  const char* world;
  double min_ideal, max_e_ideal;
  double min_noisy, max_e_noisy;  // means over seeds 1-4
};

// The world's name, not the struct's bytes (a pointer among them), in the test's listed name:
// ctest's names stay the same from build to build.
void PrintTo(const WorldCase& c, std::ostream* os) {
  *os << c.world;
}

class WorldRun : public ::testing::TestWithParam<WorldCase> {};

TEST_P(WorldRun, IdealSensing) {
  const WorldCase& c = GetParam();
  const SimSummary s = run(c.world, true, 1);
  check(s, c.min_ideal, c.max_e_ideal);
  // With exact readings every face is seen before the body reaches it: a diagonal beam's face
  // the front beams look past included (five blocks ran onto two such corners).
  EXPECT_EQ(s.collisions, 0);
}

// Single noisy runs move by a few points with the seed: the floors hold for the mean over four
// seeds, and every run keeps within 4 points (and 0.15 of E) of them.
TEST_P(WorldRun, DefaultNoise) {
  const WorldCase& c = GetParam();
  double sum_c = 0.0, sum_e = 0.0;
  const unsigned seeds[] = {1U, 2U, 3U, 4U};
  for (const unsigned seed : seeds) {
    const SimSummary s = run(c.world, false, seed);
    check(s, c.min_noisy - 4.0, c.max_e_noisy + 0.15);
    sum_c += s.c_reachable_true;
    sum_e += s.e;
  }
  const double n = std::size(seeds);
  std::printf("%-12s noisy mean of seeds 1-4: C_reachable %.2f %% E %.3f\n", c.world, sum_c / n,
              sum_e / n);
  EXPECT_GE(sum_c / n, c.min_noisy);
  EXPECT_LE(sum_e / n, c.max_e_noisy);
}

// Today's figures (ideal C %, E; noisy means of seeds 1-4 C %, E): open tray 99.41, 1.064;
// 97.83, 1.081. One block 99.19, 1.083; 97.36, 1.180. Paper tray 98.56, 1.171; 97.37, 1.163.
// Five blocks 97.86, 1.361; 96.97, 1.406. The paper tray's ideal E was 1.209 and five blocks'
// 1.525 before a strip's neighbour was placed beside floor already covered beyond it, and a
// shift an obstacle's face cuts short at a strip's end was left to travel (planner/DESIGN.md).
// The ideal obstacle runs' E moves either way with the travel order, which a small change in
// the heading fixes reshuffles. One block is held to the targets with ideal sensing
// (99 % and 1.12), and to its E target with noise.
INSTANTIATE_TEST_SUITE_P(Worlds, WorldRun,
                         ::testing::Values(WorldCase{"open-tray", 99.0, 1.08, 97.0, 1.16},
                                           WorldCase{"one-block", 99.0, 1.12, 97.0, 1.25},
                                           WorldCase{"paper-tray", 98.0, 1.20, 95.0, 1.30},
                                           WorldCase{"five-blocks", 97.5, 1.48, 96.0, 1.50}),
                         [](const ::testing::TestParamInfo<WorldCase>& i) {
                           std::string n = i.param.world;
                           for (char& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

// The first moves: down to the wall below, then back along the row into the corner if the
// beams have seen a wall within 4 cm behind (corner_reach_m), before the first strip sweeps the
// row. Where the true centre gets to in the first 10 s: against the left wall from the shared
// worlds' start 8.5 mm off it; nowhere back from a start in open floor (the strip back would
// stop at the floor just swept, leaving the rest of the row).
double leftmost_early_x(double start_x) {
  SimOptions o;
  o.world = config::load_world(path("open-tray"));
  o.world.start.x_m = start_x;
  o.budget_s = 10.0;
  o.model = sim_noise(true);
  double leftmost = start_x;
  o.on_cycle = [&](const emu::SimRobot& r) { leftmost = std::min(leftmost, r.pose().x_m); };
  run_simulation(o);
  return leftmost;
}

TEST(StartCorner, TheFirstStripBeginsInTheCornerBehindItIfThereIsOne) {
  const double r = config::RobotParams{}.radius_m();
  EXPECT_LT(leftmost_early_x(0.035), r + 0.001);
  EXPECT_GT(leftmost_early_x(0.20), 0.20 - 0.002);
}

// A block's face 2.3 cm above the first strip's band, near the right wall: the zigzag passes
// it, and the floor under it is reached by travel. There the shift up to a strip's place stops
// at once against the face, which the map took (unseen from the first strip) to lie farther.
// The robot then stands where a strip under the face adds floor, and sweeps it from there.
// Where the true centre gets to under the face, per centimetre of its width: within 1.5 mm
// of touching it all along (before, the robot hopped along the face, shift after failed shift,
// and left a 6 mm sliver under 4 cm of it).
TEST(UnderAFace, AShiftStoppedAtOnceByAFaceLeavesAStripAlongIt) {
  constexpr double kX0 = 0.35, kWidth = 0.10, kFace = 0.08;
  SimOptions o;
  o.world.name = "block-near-the-right-wall";
  o.world.width_m = 0.5;
  o.world.height_m = 0.4;
  o.world.obstacles = {
      {{kX0, kFace}, {kX0 + kWidth, kFace}, {kX0 + kWidth, kFace + 0.1}, {kX0, kFace + 0.1}}};
  o.world.start = {0.035, 0.035, 0.0};
  o.budget_s = 600.0;
  o.model = sim_noise(true);
  std::array<double, 10> highest{};
  o.on_cycle = [&](const emu::SimRobot& r) {
    const auto p = r.pose();
    if (p.x_m < kX0 || p.x_m >= kX0 + kWidth || p.y_m >= kFace) return;
    const auto k = std::min<std::size_t>(static_cast<std::size_t>((p.x_m - kX0) * 100.0), 9);
    auto& h = highest[k];
    h = std::max(h, p.y_m);
  };
  const SimSummary s = run_simulation(o);
  EXPECT_TRUE(s.finished);
  const double touching = kFace - config::RobotParams{}.radius_m();
  for (std::size_t k = 0; k < highest.size(); ++k)
    EXPECT_GT(highest[k], touching - 0.0015)
        << "the centimetre from x = " << std::lround(1000.0 * kX0) + 10 * static_cast<long>(k)
        << " mm";
}

}  // namespace
}  // namespace coverd::daemon
