// Whole runs: SimRobot + Odometry + Planner at 50 Hz on the shared worlds. The thresholds are
// what the current planner reliably reaches (runs are deterministic per seed), a little below
// the figures it prints; the targets are higher (see planner/DESIGN.md).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "tests/planner/sim_run.hpp"

namespace coverd::testing {
namespace {

struct Case {
  const char* world;
  double min_ideal;     // C_reachable with exact sensing
  double min_ir_noise;  // C_reachable with the emulator's default IR noise
};

class WorldRun : public ::testing::TestWithParam<Case> {};

std::string path(const char* world) {
  return std::string(COVERD_SOURCE_DIR) + "/worlds/" + world + ".json";
}

void check(const RunResult& r, double min_reachable) {
  EXPECT_TRUE(r.done) << "no unexplored frontier left within the budget";
  EXPECT_LT(r.sim_s, 1400.0);
  EXPECT_LE(r.contacts, 45) << "touching only (SimRobot never lets the body penetrate)";
  EXPECT_GE(r.coverage_reachable, min_reachable);
  EXPECT_LT(r.efficiency, 2.6);
  EXPECT_LT(r.wall_s, 5.0);
}

TEST_P(WorldRun, IdealSensing) {
  emu::EmulatorParams ep;
  ep.ir_noise = 0.0;
  ep.odometry_noise = 0.0;
  const RunResult r = run_world(path(GetParam().world), ep, 1500.0);
  std::printf("%s\n", describe(std::string(GetParam().world) + "/ideal", r).c_str());
  check(r, GetParam().min_ideal);
}

// The emulator's defaults: IR noise (3 %), exact encoders (wheels still slip on contact).
TEST_P(WorldRun, IrNoise) {
  const RunResult r = run_world(path(GetParam().world), emu::EmulatorParams{}, 1500.0, 7);
  std::printf("%s\n", describe(std::string(GetParam().world) + "/ir-noise", r).c_str());
  check(r, GetParam().min_ir_noise);
}

INSTANTIATE_TEST_SUITE_P(Worlds, WorldRun,
                         ::testing::Values(Case{"open-tray", 0.98, 0.975},
                                           Case{"one-block", 0.975, 0.965},
                                           Case{"paper-tray", 0.96, 0.965},
                                           Case{"five-blocks", 0.91, 0.95}),
                         [](const ::testing::TestParamInfo<Case>& p) {
                           std::string n = p.param.world;
                           for (char& ch : n)
                             if (ch == '-') ch = '_';
                           return n;
                         });

}  // namespace
}  // namespace coverd::testing
