// Drive physics in free space: speed ramps, kinematics, encoders, position mode, reset.

#include <gtest/gtest.h>

#include <climits>

#include "emulator/sim_robot.hpp"
#include "test_worlds.hpp"

namespace coverd::emu {
namespace {

using test::deg;
using test::quiet;
using test::tray;

SimRobot centre_robot(double theta_deg = 0.0, EmulatorParams p = quiet()) {
  return SimRobot(tray(0.375, 0.375, theta_deg), config::RobotParams{}, p, 1);
}

TEST(Motion, StartsAtTheWorldStartPoseAtRest) {
  SimRobot r(tray(0.2, 0.3, 90.0), config::RobotParams{}, quiet(), 1);
  EXPECT_DOUBLE_EQ(r.pose().x_m, 0.2);
  EXPECT_DOUBLE_EQ(r.pose().y_m, 0.3);
  EXPECT_NEAR(r.pose().theta_rad, deg(90), 1e-12);
  r.step(1.0);
  EXPECT_DOUBLE_EQ(r.pose().x_m, 0.2);
  EXPECT_EQ(r.counters(), (std::array<std::int32_t, 2>{0, 0}));
  EXPECT_EQ(r.measured_speed(), (std::array<int, 2>{0, 0}));
  EXPECT_DOUBLE_EQ(r.time_s(), 1.0);
  EXPECT_FALSE(r.in_contact());
}

TEST(Motion, StraightDriveCoversCommandedSpeedTimesTime) {
  SimRobot r(tray(0.1, 0.375, 0.0), config::RobotParams{}, quiet(), 1);
  r.set_speed(10, 10);
  r.step(0.5);  // the ramp to 10 units (0.08 m/s at 0.2 m/s^2) takes 0.4 s
  const double x0 = r.pose().x_m;
  const double d0 = r.distance_m();
  for (int i = 0; i < 200; ++i) r.step(0.01);
  EXPECT_NEAR(r.pose().x_m - x0, 0.16, 1e-9);
  EXPECT_NEAR(r.distance_m() - d0, 0.16, 1e-9);
  EXPECT_NEAR(r.pose().y_m, 0.375, 1e-12);
  EXPECT_NEAR(r.pose().theta_rad, 0.0, 1e-12);
  EXPECT_NEAR(r.time_s(), 2.5, 1e-9);
}

TEST(Motion, SpeedRampIsAccelerationLimited) {
  SimRobot r = centre_robot();
  r.set_speed(127, 127);
  r.step(1.0);  // 0.2 m/s^2 = 25 units/s
  auto e = r.measured_speed();
  EXPECT_NEAR(e[0], 25, 1);
  EXPECT_NEAR(r.distance_m(), 0.5 * 0.2 * 1.0, 1e-9);
  r.set_speed(-127, -127);  // towards the centre again
  r.step(1.0);
  e = r.measured_speed();
  EXPECT_NEAR(e[0], 0, 1);
  EXPECT_NEAR(e[1], 0, 1);
}

TEST(Motion, SpeedIsClampedTo127) {
  SimRobot r(tray(0.375, 0.375, 0), config::RobotParams{}, quiet(), 1);
  r.set_speed(500, -500);  // spins in place: never meets a wall
  r.step(6.0);
  const auto e = r.measured_speed();
  EXPECT_NEAR(e[0], 127, 1);
  EXPECT_NEAR(e[1], -127, 1);
  EXPECT_EQ(r.status()[0].error, 0);
}

TEST(Motion, PwmIsOpenLoopFractionOfFullSpeed) {
  SimRobot r = centre_robot();
  r.set_pwm(-300, 300);  // clamped to +-255 -> +-127 units
  r.step(6.0);
  auto e = r.measured_speed();
  EXPECT_NEAR(e[0], -127, 1);
  EXPECT_NEAR(e[1], 127, 1);
  r.set_pwm(100, -100);  // 100/255*127 = 49.8
  r.step(8.0);
  e = r.measured_speed();
  EXPECT_NEAR(e[0], 50, 1);
  EXPECT_NEAR(e[1], -50, 1);
  EXPECT_EQ(r.status()[0].mode, 0);
}

TEST(Motion, SpinInPlaceNinetyDegrees) {
  SimRobot r = centre_robot();
  const config::RobotParams rp;
  // Symmetric ramps cancel: the turn equals omega times the command's duration.
  const double omega = 2 * 5 * rp.speed_unit_m_s() / rp.wheel_base_m;
  r.set_speed(-5, 5);
  r.step(deg(90) / omega);
  r.set_speed(0, 0);
  r.step(1.0);
  EXPECT_NEAR(r.pose().theta_rad, deg(90), 1e-5);
  EXPECT_NEAR(r.pose().x_m, 0.375, 1e-12);
  EXPECT_NEAR(r.pose().y_m, 0.375, 1e-12);
  EXPECT_NEAR(r.distance_m(), 0.0, 1e-12);
  const auto c = r.counters();
  EXPECT_NEAR(c[0], -c[1], 1);  // the counters floor fractional pulses
  EXPECT_NEAR(c[1] * rp.mm_per_pulse / 1000.0, deg(90) * rp.wheel_base_m / 2, 1e-4);
}

TEST(Motion, HeadingStaysNormalised) {
  SimRobot r = centre_robot();
  r.set_speed(50, -50);
  for (int i = 0; i < 1000; ++i) {
    r.step(0.01);
    ASSERT_LE(std::abs(r.pose().theta_rad), std::numbers::pi + 1e-12);
  }
}

TEST(Motion, EncodersMatchTrueTravelWithoutNoise) {
  SimRobot r(tray(0.375, 0.2, 0), config::RobotParams{}, quiet(), 1);
  test::Odometry odo(r);
  const int speeds[][2] = {{20, 30}, {35, 5}, {-10, 25}, {15, 15}, {0, 0}};
  for (const auto& s : speeds) {
    r.set_speed(s[0], s[1]);
    for (int i = 0; i < 150; ++i) {
      r.step(0.01);
      odo.update(r);
    }
  }
  ASSERT_FALSE(r.in_contact());
  // Within the 1-pulse quantisation of the heading (1.5e-3 rad) over about a metre.
  EXPECT_LT(odo.error(r), 2e-3);
  EXPECT_NEAR(std::remainder(odo.theta - r.pose().theta_rad, 2 * std::numbers::pi), 0.0, 2e-3);
}

TEST(Motion, StraightEncodersWithinOnePulseOfDistance) {
  SimRobot r(tray(0.05, 0.375, 0), config::RobotParams{}, quiet(), 1);
  r.set_speed(33, 33);
  r.step(2.0);
  r.set_speed(7, 7);
  r.step(1.33);
  const auto c = r.counters();
  const double pulses = r.distance_m() / (r.robot().mm_per_pulse / 1000.0);
  EXPECT_LE(std::abs(c[0] - pulses), 1.0);
  EXPECT_LE(std::abs(c[1] - pulses), 1.0);
}

TEST(Motion, NoDriftOverManySmallSteps) {
  // 1 unit = 1 pulse per 10 ms: 100 s at 1 unit must count 10000 pulses (less the ramp).
  SimRobot r = centre_robot();
  r.set_speed(1, -1);
  for (int i = 0; i < 100000; ++i) r.step(0.001);
  const double ramp_loss = 0.5 * (1.0 / 25.0) * 100.0;  // pulses lost while accelerating
  EXPECT_NEAR(r.counters()[0], 10000 - ramp_loss, 1.0);
}

TEST(Motion, CountersWrapAroundInt32) {
  SimRobot r(tray(0.05, 0.375, 0), config::RobotParams{}, quiet(), 1);
  const std::int32_t start = INT32_MAX - 100;
  r.set_counters(start, start);
  EXPECT_EQ(r.counters()[0], start);
  r.set_speed(20, 20);
  r.step(1.0);
  const auto c = r.counters();
  EXPECT_LT(c[0], 0);  // wrapped
  const std::int32_t delta = khepera::counter_delta(start, c[0]);
  EXPECT_NEAR(delta, r.distance_m() / 8e-5, 1.0);
  EXPECT_GT(delta, 1000);
  r.set_speed(0, 0);
  r.step(1.0);
  r.set_counters(INT32_MIN + 5, 0);
  r.set_speed(-20, -20);
  r.step(1.0);
  EXPECT_GT(r.counters()[0], 0);
  EXPECT_LT(r.counters()[1], 0);
}

// Steps until both wheels report on target; returns the time taken, or -1.
double run_to_target(SimRobot& r, double limit_s, int* max_speed = nullptr) {
  for (double t = 0; t < limit_s; t += 0.01) {
    r.step(0.01);
    if (max_speed) {
      const auto e = r.measured_speed();
      *max_speed = std::max({*max_speed, std::abs(e[0]), std::abs(e[1])});
    }
    const auto s = r.status();
    if (s[0].on_target && s[1].on_target) return t + 0.01;
  }
  return -1;
}

TEST(Motion, PositionModeReachesExactTarget) {
  SimRobot r = centre_robot();
  r.set_position_target(1000, -500);
  auto s = r.status();
  EXPECT_EQ(s[0].on_target, 0);
  EXPECT_EQ(s[0].mode, 1);
  EXPECT_EQ(s[0].error, 1000);
  EXPECT_EQ(s[1].error, -500);
  int vmax = 0;
  const double t = run_to_target(r, 10.0, &vmax);
  ASSERT_GT(t, 0);
  // 1000 pulses with the default profile (max 20 units, 2500 pulses/s^2) is a triangle
  // peaking at 15.8 units: 2 * sqrt(1000 / 2500) s.
  EXPECT_NEAR(t, 1.265, 0.03);
  EXPECT_LE(vmax, 21);
  EXPECT_EQ(r.counters(), (std::array<std::int32_t, 2>{1000, -500}));
  s = r.status();
  EXPECT_EQ(s[0].on_target, 1);
  EXPECT_EQ(s[1].on_target, 1);
  EXPECT_EQ(s[0].mode, 1);
  EXPECT_EQ(s[0].error, 0);
  r.step(1.0);  // stays put
  EXPECT_EQ(r.counters(), (std::array<std::int32_t, 2>{1000, -500}));
  EXPECT_EQ(r.measured_speed(), (std::array<int, 2>{0, 0}));
}

TEST(Motion, PositionModeSmallAndZeroMoves) {
  SimRobot r = centre_robot();
  r.set_position_target(0, 0);
  EXPECT_EQ(r.status()[0].on_target, 1);
  for (std::int32_t target : {1, -3, 7, 0}) {
    r.set_position_target(target, target);
    ASSERT_GT(run_to_target(r, 2.0), 0) << target;
    EXPECT_EQ(r.counters()[0], target);
  }
}

TEST(Motion, ProfileSetsSpeedAndAcceleration) {
  SimRobot r = centre_robot();
  r.set_profile(60, 255, 5, 16);
  r.set_position_target(6000, 300);
  int vmax = 0;
  ASSERT_GT(run_to_target(r, 20.0, &vmax), 0);
  EXPECT_GE(vmax, 59);
  EXPECT_LE(vmax, 61);
  EXPECT_EQ(r.counters(), (std::array<std::int32_t, 2>{6000, 300}));
}

TEST(Motion, PositionTargetWhileDrivingFastOvershootsThenSettles) {
  SimRobot r(tray(0.05, 0.375, 0), config::RobotParams{}, quiet(), 1);
  r.set_speed(30, 30);
  r.step(2.0);
  const auto c = r.counters();
  r.set_position_target(c[0] + 100, c[1] + 100);
  r.step(1.0);  // braking from 30 units takes 1.2 s and 1800 pulses
  EXPECT_GT(khepera::counter_delta(c[0], r.counters()[0]), 1000);
  ASSERT_GT(run_to_target(r, 10.0), 0);
  EXPECT_EQ(r.counters()[0], c[0] + 100);
  EXPECT_EQ(r.counters()[1], c[1] + 100);
}

TEST(Motion, SpeedCommandLeavesPositionMode) {
  SimRobot r = centre_robot();
  r.set_position_target(5000, 5000);
  r.step(0.5);
  r.set_speed(0, 0);
  auto s = r.status();
  EXPECT_EQ(s[0].mode, 0);
  EXPECT_EQ(s[0].on_target, 0);  // still decelerating
  r.step(2.0);
  s = r.status();
  EXPECT_EQ(s[0].on_target, 1);
  EXPECT_EQ(s[0].error, 0);
}

TEST(Motion, ResetStopsMotorsAndClearsCountersButKeepsPose) {
  SimRobot r = centre_robot();
  r.set_profile(5, 10, 5, 10);
  r.set_speed(30, 20);
  r.step(1.0);
  const TruePose before = r.pose();
  r.reset();
  EXPECT_EQ(r.counters(), (std::array<std::int32_t, 2>{0, 0}));
  EXPECT_EQ(r.measured_speed(), (std::array<int, 2>{0, 0}));
  r.step(1.0);
  EXPECT_DOUBLE_EQ(r.pose().x_m, before.x_m);
  EXPECT_DOUBLE_EQ(r.pose().theta_rad, before.theta_rad);
  const auto s = r.status();
  EXPECT_EQ(s[0].mode, 0);
  EXPECT_EQ(s[0].on_target, 1);
  // Default profile again: max 20 units.
  r.set_position_target(2000, 2000);
  int vmax = 0;
  ASSERT_GT(run_to_target(r, 10.0, &vmax), 0);
  EXPECT_GE(vmax, 19);
}

TEST(Motion, SpeedModeStatusReportsSpeedError) {
  SimRobot r = centre_robot();
  r.set_speed(50, -50);
  r.step(1.0);  // 25 units reached, 25 to go
  const auto s = r.status();
  EXPECT_EQ(s[0].on_target, 0);
  EXPECT_EQ(s[0].mode, 0);
  EXPECT_EQ(s[0].error, 25);
  EXPECT_EQ(s[1].error, -25);
}

}  // namespace
}  // namespace coverd::emu
