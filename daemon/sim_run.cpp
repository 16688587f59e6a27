#include "daemon/sim_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "emulator/truth.hpp"
#include "khepera/odometry.hpp"
#include "metrics/equations.hpp"

namespace coverd::daemon {

planner::PlannerParams planner_params(const config::RobotParams& robot) {
  planner::PlannerParams p;
  p.radius_m = robot.radius_m();
  p.wheel_base_m = robot.wheel_base_m;
  p.speed_unit_m_s = robot.speed_unit_m_s();
  for (std::size_t i = 0; i < p.ir_sensors.size(); ++i)
    p.ir_sensors[i] = {robot.ir_sensors[i].x_m, robot.ir_sensors[i].y_m,
                       robot.ir_sensors[i].theta_deg};
  return p;
}

emu::EmulatorParams sim_noise(bool ideal) {
  emu::EmulatorParams p;
  p.odometry_noise = ideal ? 0.0 : 0.005;
  if (ideal) p.ir_noise = 0.0;
  return p;
}

SimSummary run_simulation(const SimOptions& o) {
  const auto wall0 = std::chrono::steady_clock::now();
  emu::SimRobot robot(o.world, o.robot, o.model, o.seed);
  const auto& start = o.world.start;
  khepera::Odometry odometry(o.robot, {{start.x_m, start.y_m}, start.theta_rad()});
  planner::Planner planner(planner_params(o.robot));
  emu::TruthMap truth(o.world, o.robot.radius_m());
  truth.add_pose(robot.pose().x_m, robot.pose().y_m);

  SimSummary s;
  while (robot.time_s() < o.budget_s) {
    odometry.update(robot.counters());
    planner::Readings in;
    in.time_s = robot.time_s();
    in.x_m = odometry.pose().position_m.x();
    in.y_m = odometry.pose().position_m.y();
    in.theta_rad = odometry.pose().theta_rad;
    in.ir = robot.proximity();
    const planner::WheelSpeeds w = planner.step(in);
    const planner::Pose belief = planner.pose();
    s.belief_error_final_m =
        std::hypot(belief.x_m - robot.pose().x_m, belief.y_m - robot.pose().y_m);
    s.belief_error_max_m = std::max(s.belief_error_max_m, s.belief_error_final_m);
    if (planner.done()) break;
    robot.set_speed(w.left, w.right);
    robot.step(o.control_period_s);
    truth.add_pose(robot.pose().x_m, robot.pose().y_m);
    if (o.on_cycle) o.on_cycle(robot);
  }
  robot.set_speed(0, 0);
  if (o.on_finish) o.on_finish(truth);

  const emu::TruthSummary t = truth.summary();
  s.finished = planner.done();
  s.sim_s = robot.time_s();
  s.c_true = t.coverage_percent;
  s.c_reachable_true = t.reachable_coverage_percent;
  s.repeated_share = t.repeated_share;
  s.d_a_m = odometry.distance_m();
  s.floor_area_m2 = t.floor_area_m2;
  s.reachable_area_m2 = t.reachable_area_m2;
  s.missed = t.missed;
  s.d_m_m = metrics::minimum_path_m(t.floor_area_m2, o.robot.diameter_m);
  s.e = metrics::efficiency(s.d_a_m, s.d_m_m, s.c_true);
  s.collisions = robot.collisions();
  s.contacts = robot.contacts();
  s.planner = planner.snapshot();
  s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return s;
}

std::string describe(const emu::MissedFloor& missed) {
  char text[160];
  std::snprintf(text, sizeof text,
                "%.1f cm^2 beside walls and faces across x, %.1f across y, %.1f at corners, %.1f "
                "in open floor",
                1e4 * missed.across_x_m2, 1e4 * missed.across_y_m2, 1e4 * missed.corner_m2,
                1e4 * missed.open_m2);
  return text;
}

}  // namespace coverd::daemon
