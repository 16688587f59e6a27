#include "khepera/odometry.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace coverd::khepera {
namespace {

constexpr double kPulse = 0.08e-3;

TEST(Odometry, FirstReadingIsABaseline) {
  Odometry odo{config::RobotParams{}};
  odo.update({123456, -98765});
  EXPECT_EQ(odo.pose().position_m, Eigen::Vector2d::Zero());
  EXPECT_EQ(odo.distance_m(), 0.0);
}

TEST(Odometry, StraightAlongTheHeading) {
  Odometry odo{config::RobotParams{}, {{0.1, 0.2}, std::numbers::pi / 2}};
  odo.update({0, 0});
  odo.update({1250, 1250});  // 100 mm
  EXPECT_NEAR(odo.pose().position_m.x(), 0.1, 1e-12);
  EXPECT_NEAR(odo.pose().position_m.y(), 0.3, 1e-12);
  EXPECT_NEAR(odo.distance_m(), 0.1, 1e-12);
}

TEST(Odometry, SpinOnTheSpot) {
  config::RobotParams robot;
  Odometry odo{robot};
  odo.update({0, 0});
  // A quarter turn: each wheel travels (pi/2) * b/2.
  const double arc = std::numbers::pi / 2 * robot.wheel_base_m / 2;
  const int pulses = static_cast<int>(std::lround(arc / kPulse));
  for (int i = 1; i <= 10; ++i) odo.update({-pulses * i / 10, pulses * i / 10});
  EXPECT_NEAR(odo.pose().theta_rad, std::numbers::pi / 2, 2 * kPulse / robot.wheel_base_m);
  EXPECT_NEAR(odo.pose().position_m.norm(), 0.0, 1e-9);
}

TEST(Odometry, CountersWrapWithoutAJump) {
  Odometry odo{config::RobotParams{}};
  odo.update({INT32_MAX - 100, INT32_MAX - 100});
  odo.update({INT32_MIN + 149, INT32_MIN + 149});  // 250 pulses forward across the wrap
  EXPECT_NEAR(odo.pose().position_m.x(), 250 * kPulse, 1e-12);
  EXPECT_NEAR(odo.distance_m(), 250 * kPulse, 1e-12);
}

TEST(Odometry, ADiscontinuityRebaselines) {
  Odometry odo{config::RobotParams{}};
  odo.update({5000, 5000});
  odo.update({0, 0}, /*discontinuity=*/true);
  EXPECT_EQ(odo.pose().position_m, Eigen::Vector2d::Zero());
  odo.update({100, 100});
  EXPECT_NEAR(odo.pose().position_m.x(), 100 * kPulse, 1e-12);
}

TEST(Odometry, BackwardsCountsInTheDistance) {
  Odometry odo{config::RobotParams{}};
  odo.update({0, 0});
  odo.update({-500, -500});
  EXPECT_NEAR(odo.pose().position_m.x(), -500 * kPulse, 1e-12);
  EXPECT_NEAR(odo.distance_m(), 500 * kPulse, 1e-12);
}

}  // namespace
}  // namespace coverd::khepera
