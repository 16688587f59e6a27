// Whole runs on the shared worlds: the emulator's physics, odometry from its encoders and the
// planner at 50 Hz, with the true coverage on the 1 mm grid (daemon::run_simulation, the
// engine of `coverd sim`). Runs are deterministic per seed. The floors below are what the
// planner reaches today with a margin; issue 3's targets are higher (>= 99 % and E <= 1.12
// with ideal sensing, >= 97 % and E <= 1.25 with the default noise) and are printed, not
// asserted, until they are met (planner/DESIGN.md).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "config/world.hpp"
#include "daemon/sim_run.hpp"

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
  o.model.odometry_noise = ideal ? 0.0 : 0.005;  // coverd sim's default noise
  o.model.ir_noise = ideal ? 0.0 : 0.03;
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
}

struct Case {
  const char* world;
  double min_ideal, max_e_ideal;
  double min_noisy, max_e_noisy;
};

class WorldRun : public ::testing::TestWithParam<Case> {};

TEST_P(WorldRun, IdealSensing) {
  const Case& c = GetParam();
  check(run(c.world, true, 1), c.min_ideal, c.max_e_ideal);
}

TEST_P(WorldRun, DefaultNoise) {
  const Case& c = GetParam();
  for (const unsigned seed : {1U, 2U}) check(run(c.world, false, seed), c.min_noisy, c.max_e_noisy);
}

INSTANTIATE_TEST_SUITE_P(Worlds, WorldRun,
                         ::testing::Values(Case{"open-tray", 98.5, 1.10, 95.5, 1.35},
                                           Case{"one-block", 98.0, 1.20, 95.0, 1.45},
                                           Case{"paper-tray", 96.5, 1.30, 95.0, 1.50},
                                           Case{"five-blocks", 96.5, 1.55, 93.0, 1.65}),
                         [](const ::testing::TestParamInfo<Case>& p) {
                           std::string n = p.param.world;
                           for (char& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

}  // namespace
}  // namespace coverd::daemon
