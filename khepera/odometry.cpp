#include "khepera/odometry.hpp"

#include <cmath>
#include <numbers>

#include "khepera/codec.hpp"

namespace coverd::khepera {

Odometry::Odometry(const config::RobotParams& robot, OdometryPose start)
    : metres_per_pulse_(robot.mm_per_pulse / 1000.0),
      wheel_base_m_(robot.wheel_base_m),
      pose_(start) {}

void Odometry::reset(OdometryPose start) {
  pose_ = start;
  distance_m_ = 0.0;
  has_baseline_ = false;
}

void Odometry::update(const std::array<std::int32_t, 2>& counts, bool discontinuity) {
  if (!has_baseline_ || discontinuity) {
    last_ = counts;
    has_baseline_ = true;
    return;
  }
  const double dl = counter_delta(last_[0], counts[0]) * metres_per_pulse_;
  const double dr = counter_delta(last_[1], counts[1]) * metres_per_pulse_;
  last_ = counts;
  const double ds = (dl + dr) / 2.0;
  const double dtheta = (dr - dl) / wheel_base_m_;
  const double mid = pose_.theta_rad + dtheta / 2.0;
  pose_.position_m += ds * Eigen::Vector2d(std::cos(mid), std::sin(mid));
  pose_.theta_rad = std::remainder(pose_.theta_rad + dtheta, 2.0 * std::numbers::pi);
  distance_m_ += std::abs(ds);
}

}  // namespace coverd::khepera
