#pragma once
// One coverage run in a single process, as fast as the CPU allows: the emulator's physics
// (SimRobot), odometry from its encoder counts, the planner at the daemon's control rate, and
// the true coverage from the true pose (1 mm grid). No serial line, no camera.

#include <functional>
#include <string>

#include "config/robot_params.hpp"
#include "config/world.hpp"
#include "emulator/sim_robot.hpp"
#include "emulator/truth.hpp"
#include "planner/planner.hpp"

namespace coverd::daemon {

struct SimOptions {
  config::World world;
  config::RobotParams robot;
  emu::EmulatorParams model;  // noise figures
  unsigned seed = 1;
  double control_period_s = 0.02;  // the daemon's control rate: 50 Hz
  double budget_s = 3600.0;        // simulated time after which the run is cut
  // Called after every control cycle with the true robot (for traces).
  std::function<void(const emu::SimRobot&)> on_cycle;
  // Called once when the run ends with its true coverage (e.g. to draw the map). An exception
  // it throws leaves run_simulation.
  std::function<void(const emu::TruthMap&)> on_finish;
};

struct SimSummary {
  bool finished = false;  // the planner said done (else the budget ran out)
  double sim_s = 0.0;
  double wall_s = 0.0;
  double c_true = 0.0;            // percent of the free floor the disc touched (eq. 8)
  double c_reachable_true = 0.0;  // percent of the floor a disc of the robot's size can reach
  double repeated_share = 0.0;    // covered floor entered twice or more, fraction
  double d_a_m = 0.0;             // distance from odometry
  double d_m_m = 0.0;             // free floor / robot diameter
  double e = 0.0;                 // eq. (9) with C_true
  double floor_area_m2 = 0.0;
  double reachable_area_m2 = 0.0;
  emu::MissedFloor missed;  // the reachable floor missed, by where it lies (emulator/truth.hpp)
  int collisions = 0;  // times the body was driven into a wall or an obstacle (a move cut short)
  int contacts = 0;    // times it came within 0.5 mm of one (touching included)
  // How far the planner's believed centre was from the true one: at the end, and at most.
  double belief_error_final_m = 0.0, belief_error_max_m = 0.0;
  planner::Snapshot planner;
};

planner::PlannerParams planner_params(const config::RobotParams& robot);
SimSummary run_simulation(const SimOptions& options);

// coverd sim's noise: the emulator's IR noise and 0.5 % encoder noise (wheel sizes, slip), or
// none at all with ideal sensing (--ideal).
emu::EmulatorParams sim_noise(bool ideal);

// "X cm^2 beside walls and faces across x, Y across y, Z at corners, W in open floor".
std::string describe(const emu::MissedFloor& missed);

}  // namespace coverd::daemon
