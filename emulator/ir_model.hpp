#pragma once
// The optics of the 8 IR proximity sensors, noise-free: beam sampling, the distance-to-reading
// curve, and a per-call culling of far segments. SimRobot adds the noise. Internal to the
// emulator. Allocates only at construction.

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <vector>

#include "config/robot_params.hpp"
#include "emulator/geometry.hpp"
#include "emulator/segment_math.hpp"

namespace coverd::emu {

class IrModel {
 public:
  static constexpr std::size_t kLutSize = 1024;  // intervals over [0, range]

  IrModel(const WorldGeometry& geometry, const config::RobotParams& robot, double range_m,
          double half_angle_deg, int rays);

  // Noise-free readings (0..1023, fractional) of the 8 sensors with the robot at (x, y, theta).
  // Not const: reuses an internal candidate buffer.
  std::array<double, 8> readings(double x_m, double y_m, double theta_rad);

  // The response curve: reading for an obstacle at d_m along a ray (0 beyond the range).
  double response(double d_m) const;

 private:
  double range_m_;
  std::vector<detail::SegmentData> segments_;
  std::vector<std::size_t> near_;           // segments within reach this call (capacity fixed)
  std::array<Eigen::Vector2d, 8> origins_;  // sensor positions, robot frame
  std::vector<Eigen::Vector2d> rays_;       // 8 x n ray directions, robot frame, sensor-major
  std::vector<double> weights_;             // n weights, sum 1
  double reach_m_ = 0.0;                    // farthest sensor origin from the centre
  std::array<double, kLutSize + 1> lut_{};  // response at i * range / kLutSize
};

}  // namespace coverd::emu
