#pragma once
// Closed-loop moves on odometry alone: drive a distance, turn an angle. For bring-up, the
// `coverd drive` check and tests; the planner has its own control. Each move ends with the
// motors stopped (also when it fails, as far as the link allows). Thread-bound, like Driver.

#include <functional>

#include "khepera/driver.hpp"
#include "khepera/odometry.hpp"

namespace coverd::khepera {

struct MoveOptions {
  int speed_units = 10;           // cruise wheel speed (8 mm/s a unit on a Khepera I)
  double decel_m_s2 = 0.15;       // slow down in time for the robot's acceleration limit
  double wheel_base_m = 0.053;    // for turning: wheel speed from angular speed
  double speed_unit_m_s = 0.008;  // m/s per speed unit
  // Called after every encoder reading, with the proximity values when `read_ir` is set.
  std::function<void(const Odometry&, const std::array<int, 8>* ir)> on_cycle;
  bool read_ir = false;
  // Stop early when this returns true (a front obstacle, a stop request...).
  std::function<bool(const Odometry&, const std::array<int, 8>* ir)> stop_when;
};

// Drives straight by `distance_m` (negative: backwards), measured by odometry.
asio::awaitable<std::error_code> drive_straight(Driver& driver, Odometry& odometry,
                                                double distance_m, const MoveOptions& options);
// Turns on the spot by `angle_rad` (positive: counter-clockwise), measured by odometry.
asio::awaitable<std::error_code> turn_in_place(Driver& driver, Odometry& odometry, double angle_rad,
                                               const MoveOptions& options);

}  // namespace coverd::khepera
