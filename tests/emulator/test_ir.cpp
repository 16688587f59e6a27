// IR proximity and ambient readings, and the seeded noise models (IR and odometry).

#include <gtest/gtest.h>

#include <numeric>

#include "emulator/sim_robot.hpp"
#include "test_worlds.hpp"

namespace coverd::emu {
namespace {

using test::quiet;
using test::tray;

constexpr double kRadius = 0.0265;
constexpr double kWall = 0.75;

// A robot facing the right wall with its front `gap_m` from it.
SimRobot facing_wall(double gap_m, EmulatorParams p = quiet(), std::uint64_t seed = 1) {
  return SimRobot(tray(kWall - kRadius - gap_m, 0.375, 0), config::RobotParams{}, p, seed);
}

TEST(Ir, FrontSensorsRiseMonotonicallyTowardsAWall) {
  int prev2 = -1;
  int prev3 = -1;
  for (int gap_mm = 60; gap_mm >= 0; gap_mm -= 2) {
    SimRobot r = facing_wall(gap_mm / 1000.0);
    const auto n = r.proximity();
    SCOPED_TRACE(testing::Message() << "gap " << gap_mm << " mm: " << n[2] << " " << n[3]);
    // Only the 0..6 noise floor may jitter; the signal itself never falls when closer.
    EXPECT_GE(n[2], prev2 - 6);
    EXPECT_GE(n[3], prev3 - 6);
    if (gap_mm < 34) {
      EXPECT_GT(n[2], prev2);
      EXPECT_GT(n[3], prev3);
    }
    prev2 = n[2];
    prev3 = n[3];
    if (gap_mm >= 50) {
      EXPECT_LT(n[2], 20);
      EXPECT_LT(n[3], 20);
    }
  }
  EXPECT_GT(prev2, 900);
  EXPECT_GT(prev3, 900);
}

TEST(Ir, CurveMatchesKheperaFigures) {
  EmulatorParams p = quiet();
  p.ir_rays = 1;  // the centre ray alone: the reading is the curve itself
  // Sensor 2 sits 25 mm ahead of the centre: place it d mm from the wall.
  const auto reading = [&p](double d_mm) {
    SimRobot r(tray(kWall - 0.025 - d_mm / 1000.0, 0.375, 0), config::RobotParams{}, p, 3);
    return r.proximity()[2];
  };
  EXPECT_GE(reading(0), 1017);
  EXPECT_GE(reading(1.5), 1000);
  EXPECT_NEAR(reading(11), 500, 60);
  EXPECT_NEAR(reading(27.5), 100, 25);
  EXPECT_LE(reading(45), 10);
  EXPECT_LE(reading(50), 6);
  EXPECT_LE(reading(80), 6);
}

TEST(Ir, ContactReadsNearSaturationWithDefaultNoise) {
  SimRobot r(tray(0.6, 0.375, 0), config::RobotParams{}, EmulatorParams{}, 11);
  r.set_speed(40, 40);
  r.step(3.0);
  ASSERT_TRUE(r.in_contact());
  for (int i = 0; i < 50; ++i) {
    const auto n = r.proximity();
    EXPECT_GT(n[2], 900);
    EXPECT_GT(n[3], 900);
    EXPECT_LE(n[2], 1023);
    EXPECT_LE(n[5], 6);  // the right side sees nothing
    r.step(0.02);
  }
}

TEST(Ir, SideSensorsSeeASideWall) {
  // Heading +x, 10 mm from the top wall: the left side (sensor 0) faces it.
  SimRobot left(tray(0.375, kWall - kRadius - 0.010, 0), config::RobotParams{}, quiet(), 1);
  const auto n = left.proximity();
  EXPECT_GT(n[0], 300);
  EXPECT_GT(n[1], 50);
  EXPECT_LT(n[1], n[0]);
  for (int i : {2, 3, 4, 5, 6, 7}) EXPECT_LE(n[i], 6) << i;
  // Heading -x near the top wall: now the right side (sensor 5) faces it.
  SimRobot right(tray(0.375, kWall - kRadius - 0.010, 180), config::RobotParams{}, quiet(), 1);
  const auto m = right.proximity();
  EXPECT_GT(m[5], 300);
  EXPECT_NEAR(m[5], n[0], 6);
  EXPECT_LE(m[0], 6);
}

TEST(Ir, RearSensorsSeeAWallBehind) {
  SimRobot r(tray(kRadius + 0.005, 0.375, 0), config::RobotParams{}, quiet(), 1);
  const auto n = r.proximity();
  EXPECT_GT(n[6], 600);
  EXPECT_GT(n[7], 600);
  EXPECT_LE(n[2], 6);
}

TEST(Ir, ObstaclesAreSeenLikeWalls) {
  SimRobot r(tray(0.3 - kRadius - 0.008, 0.35, 0, {test::rect(0.3, 0.3, 0.1, 0.1)}),
             config::RobotParams{}, quiet(), 1);
  const auto n = r.proximity();
  EXPECT_GT(n[2], 500);
  EXPECT_GT(n[3], 500);
}

TEST(Ir, OpenSpaceReadsOnlyTheNoiseFloor) {
  SimRobot r(tray(0.375, 0.375, 30), config::RobotParams{}, EmulatorParams{}, 5);
  bool any_nonzero = false;
  for (int i = 0; i < 200; ++i) {
    for (int v : r.proximity()) {
      ASSERT_GE(v, 0);
      ASSERT_LE(v, 6);
      any_nonzero |= v > 0;
    }
  }
  EXPECT_TRUE(any_nonzero);  // it is noise, not a constant
}

TEST(Ir, RelativeNoiseHasTheConfiguredSpread) {
  SimRobot r = facing_wall(0.011, EmulatorParams{}, 9);  // about 500
  std::vector<double> v;
  for (int i = 0; i < 400; ++i) v.push_back(r.proximity()[2]);
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double var = 0.0;
  for (double x : v) var += (x - mean) * (x - mean);
  const double sd = std::sqrt(var / v.size());
  EXPECT_NEAR(sd / mean, 0.03, 0.008);
}

TEST(Ir, SameSeedSameReadingsDifferentSeedDifferent) {
  SimRobot a = facing_wall(0.01, EmulatorParams{}, 42);
  SimRobot b = facing_wall(0.01, EmulatorParams{}, 42);
  SimRobot c = facing_wall(0.01, EmulatorParams{}, 43);
  bool differs = false;
  for (int i = 0; i < 20; ++i) {
    const auto na = a.proximity();
    EXPECT_EQ(na, b.proximity());
    EXPECT_EQ(a.ambient(), b.ambient());
    differs |= na != c.proximity();
  }
  EXPECT_TRUE(differs);
}

TEST(Ambient, DarkAndLightLevels) {
  EmulatorParams p;
  SimRobot dark(tray(0.3, 0.3, 0), config::RobotParams{}, p, 1);
  p.ambient_light = 1.0;
  SimRobot bright(tray(0.3, 0.3, 0), config::RobotParams{}, p, 1);
  p.ambient_light = 0.5;
  SimRobot half(tray(0.3, 0.3, 0), config::RobotParams{}, p, 1);
  for (int i = 0; i < 50; ++i) {
    for (int v : dark.ambient()) EXPECT_NEAR(v, 500, 25);
    for (int v : bright.ambient()) EXPECT_NEAR(v, 50, 3);
    for (int v : half.ambient()) EXPECT_NEAR(v, 275, 14);
  }
}

// Heading error of dead reckoning from H after driving circles for `seconds`.
double heading_error(double odometry_noise, std::uint64_t seed, double seconds, bool poll) {
  EmulatorParams p = quiet();
  p.odometry_noise = odometry_noise;
  SimRobot r(tray(0.375, 0.375 - 0.13, 0), config::RobotParams{}, p, seed);
  test::Odometry odo(r);
  r.set_speed(20, 30);
  for (int i = 0; i < static_cast<int>(seconds * 100); ++i) {
    r.step(0.01);
    odo.update(r);
    if (poll) r.proximity();
  }
  return std::abs(std::remainder(odo.theta - r.pose().theta_rad, 2 * std::numbers::pi));
}

TEST(OdometryNoise, DriftGrowsWithDistance) {
  double short_run = 0.0;
  double long_run = 0.0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    short_run += heading_error(0.005, seed, 2.5, false);  // ~0.5 m
    long_run += heading_error(0.005, seed, 10.0, false);  // ~2 m
  }
  EXPECT_GT(long_run, 2.0 * short_run);
  EXPECT_GT(short_run / 12, 5e-3);
  EXPECT_LT(heading_error(0.0, 1, 10.0, false), 2e-3);
}

TEST(OdometryNoise, SeededAndIndependentOfSensorPolling) {
  EXPECT_DOUBLE_EQ(heading_error(0.01, 7, 3.0, false), heading_error(0.01, 7, 3.0, true));
  EXPECT_NE(heading_error(0.01, 7, 3.0, false), heading_error(0.01, 8, 3.0, false));
}

TEST(OdometryNoise, EncodersDisagreeWithTrueDistance) {
  EmulatorParams p = quiet();
  p.odometry_noise = 0.02;
  SimRobot r(tray(0.05, 0.375, 0), config::RobotParams{}, p, 3);
  r.set_speed(30, 30);
  r.step(2.5);
  const auto c = r.counters();
  const double encoder_m = 0.5 * (c[0] + c[1]) * 8e-5;
  EXPECT_GT(std::abs(encoder_m - r.distance_m()), 2 * 8e-5);  // more than a pulse or two
  EXPECT_LT(std::abs(encoder_m - r.distance_m()), 0.1 * r.distance_m());
}

}  // namespace
}  // namespace coverd::emu
