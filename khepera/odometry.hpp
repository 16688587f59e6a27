#pragma once
// Dead reckoning from encoder counts (khepera-protocol.md, "Odometry"): wrap-safe deltas,
// ds = (dl + dr) / 2, dtheta = (dr - dl) / wheel_base, integrated at the midpoint heading.
// Plain value type, thread-bound.

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "config/robot_params.hpp"

namespace coverd::khepera {

struct OdometryPose {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  double theta_rad = 0.0;
};

class Odometry {
 public:
  explicit Odometry(const config::RobotParams& robot, OdometryPose start = {});

  // Feeds one H reading. The first reading, and any reading flagged `discontinuity`, only sets
  // the baseline: the pose does not move.
  void update(const std::array<std::int32_t, 2>& counts, bool discontinuity = false);

  const OdometryPose& pose() const { return pose_; }
  double distance_m() const { return distance_m_; }  // D_a: path length of the centre
  void reset(OdometryPose start);                    // new pose, distance 0, no baseline

 private:
  double metres_per_pulse_;
  double wheel_base_m_;
  OdometryPose pose_;
  double distance_m_ = 0.0;
  bool has_baseline_ = false;
  std::array<std::int32_t, 2> last_{};
};

}  // namespace coverd::khepera
