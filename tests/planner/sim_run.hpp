#pragma once
// In-process runs of the planner against the emulator's physics at the daemon's control rate:
// SimRobot + Odometry + Planner, 50 Hz, with a 2 mm true-coverage estimate stamped from the
// true pose. A test helper, not the exact truth module.

#include <string>

#include "daemon/sim_run.hpp"
#include "emulator/sim_robot.hpp"
#include "planner/planner.hpp"

namespace coverd::testing {

struct RunResult {
  bool done = false;
  double sim_s = 0.0;
  double wall_s = 0.0;
  double distance_m = 0.0;     // D_a, from odometry
  double free_m2 = 0.0;        // floor not under obstacles
  double reachable_m2 = 0.0;   // floor a disc of the robot's size can touch
  double coverage_free = 0.0;  // covered / free
  double coverage_reachable = 0.0;
  double efficiency = 0.0;  // E = D_a / (D_m C), D_m = free / diameter
  int contacts = 0;
  planner::Snapshot snapshot;
};

using daemon::planner_params;

RunResult run_world(const std::string& world_file, const emu::EmulatorParams& params,
                    double budget_s, unsigned seed = 1);

std::string describe(const std::string& name, const RunResult& r);

}  // namespace coverd::testing
