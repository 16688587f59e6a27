#pragma once
// The robot's physical figures: configuration values, never constants in code
// (khepera-protocol.md, "Choices for this project"). Defaults are the Khepera I of the paper.
// Every field names its key under "robot" in the configuration file.

#include <array>
#include <nlohmann/json_fwd.hpp>

namespace coverd::config {

struct IrSensorPose {
  double x_m = 0.0;        // robot frame: x forward
  double y_m = 0.0;        // y to the left
  double theta_deg = 0.0;  // beam direction, counter-clockwise from forward
};

struct RobotParams {
  double diameter_m = 0.053;    // robot.diameter_m
  double wheel_base_m = 0.053;  // robot.wheel_base_m
  double mm_per_pulse = 0.08;   // robot.mm_per_pulse; the speed unit is one pulse per 10 ms
  // robot.ir_sensors: 8 x {x_m, y_m, theta_deg}, in the order of the N reply (Player's table).
  std::array<IrSensorPose, 8> ir_sensors{{{0.010, 0.024, 90.0},
                                          {0.019, 0.017, 45.0},
                                          {0.025, 0.006, 0.0},
                                          {0.025, -0.006, 0.0},
                                          {0.019, -0.017, -45.0},
                                          {0.010, -0.024, -90.0},
                                          {-0.024, -0.010, 180.0},
                                          {-0.024, 0.010, 180.0}}};

  double radius_m() const { return diameter_m / 2.0; }
  // Wheel speed in m/s for one unit of the D command (1 pulse / 10 ms).
  double speed_unit_m_s() const { return mm_per_pulse * 100.0 / 1000.0; }
};

}  // namespace coverd::config
