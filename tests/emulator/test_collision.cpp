// The body never penetrates walls or obstacles, stops at contact, and its wheels slip.

#include <gtest/gtest.h>

#include "emulator/sim_robot.hpp"
#include "test_worlds.hpp"

namespace coverd::emu {
namespace {

using test::quiet;
using test::rect;
using test::tray;

// Drives at full speed for `seconds`, checking the clearance after every 10 ms step. Returns
// false (with a gtest failure) if the body ever penetrated.
bool drive_checked(SimRobot& r, int left, int right, double seconds) {
  const double limit = r.robot().radius_m() - 1e-6;
  r.set_speed(left, right);
  for (int i = 0; i < static_cast<int>(seconds * 100); ++i) {
    r.step(0.01);
    const double c = r.geometry().clearance({r.pose().x_m, r.pose().y_m});
    if (c < limit) {
      ADD_FAILURE() << "clearance " << c << " at t=" << r.time_s();
      return false;
    }
  }
  return true;
}

// Checks the robot has come to rest against something while its wheels keep turning.
void expect_stuck_and_slipping(SimRobot& r) {
  ASSERT_TRUE(r.in_contact());
  const TruePose p = r.pose();
  const auto c = r.counters();
  const double d = r.distance_m();
  r.step(0.5);
  EXPECT_NEAR(r.pose().x_m, p.x_m, 1e-9);
  EXPECT_NEAR(r.pose().y_m, p.y_m, 1e-9);
  EXPECT_NEAR(r.distance_m(), d, 1e-9);
  const double slip_pulses = 0.5 * 127 * 100;  // half a second at full speed
  EXPECT_NEAR(khepera::counter_delta(c[0], r.counters()[0]), slip_pulses, 2);
  EXPECT_NEAR(khepera::counter_delta(c[1], r.counters()[1]), slip_pulses, 2);
  // At contact: the gap is under the contact tolerance.
  const double gap = r.geometry().clearance({p.x_m, p.y_m}) - r.robot().radius_m();
  EXPECT_GE(gap, -1e-9);
  EXPECT_LT(gap, 1e-6);
}

TEST(Collision, FullSpeedIntoWallsFromManyAnglesAndStarts) {
  const double starts[][2] = {{0.375, 0.375}, {0.1, 0.1}, {0.65, 0.2}, {0.2, 0.7}, {0.05, 0.5}};
  for (const auto& s : starts) {
    for (int a = 0; a < 360; a += 15) {
      SCOPED_TRACE(testing::Message() << "start " << s[0] << "," << s[1] << " angle " << a);
      SimRobot r(tray(s[0], s[1], a), config::RobotParams{}, quiet(), 1);
      // The 5 s ramp to full speed crosses the whole tray; 8 s is enough from anywhere.
      ASSERT_TRUE(drive_checked(r, 127, 127, 8.0));
      expect_stuck_and_slipping(r);
      EXPECT_EQ(r.contacts(), 1);
      EXPECT_NEAR(r.pose().theta_rad, test::deg(a > 180 ? a - 360 : a), 1e-9);  // no sliding
    }
  }
}

TEST(Collision, IntoACornerDiagonally) {
  SimRobot r(tray(0.6, 0.6, 45), config::RobotParams{}, quiet(), 1);
  ASSERT_TRUE(drive_checked(r, 127, 127, 6.0));
  expect_stuck_and_slipping(r);
}

TEST(Collision, IntoAPolygonObstacleFromAllSides) {
  // Driven at a pentagon from all round: the body meets it, never enters it, and (the
  // approaches are oblique to its faces) slides along it rather than sticking.
  const config::Polygon pentagon{
      {0.35, 0.30}, {0.42, 0.33}, {0.43, 0.40}, {0.37, 0.45}, {0.31, 0.38}};
  const Eigen::Vector2d centre(0.376, 0.372);
  for (int a = 0; a < 360; a += 20) {
    SCOPED_TRACE(testing::Message() << "approach from " << a);
    const double ang = test::deg(a);
    // Start 0.2 m from the pentagon's centre, heading at it (slightly off for some).
    const double x = centre.x() + 0.2 * std::cos(ang);
    const double y = centre.y() + 0.2 * std::sin(ang);
    const double heading = a + 180 + (a % 40 == 0 ? 7 : 0);
    SimRobot r(tray(x, y, heading, {pentagon}), config::RobotParams{}, quiet(), 1);
    ASSERT_TRUE(drive_checked(r, 127, 127, 6.0));  // up to full speed
    EXPECT_GE(r.contacts(), 1);
    EXPECT_FALSE(r.geometry().inside_obstacle({r.pose().x_m, r.pose().y_m}));
    EXPECT_GE(r.geometry().clearance({r.pose().x_m, r.pose().y_m}), r.robot().radius_m() - 1e-6);
  }
}

TEST(Collision, GlancingAlongAWallSlidesSquareOnSticks) {
  // 10 degrees into the bottom wall: the body slides along it at the wall, the encoders
  // count more than it moves. Square on (the other tests) it stays put.
  SimRobot r(tray(0.1, 0.05, -10), config::RobotParams{}, quiet(), 1);
  ASSERT_TRUE(drive_checked(r, 20, 20, 1.5));  // meets the wall after about 0.14 m
  EXPECT_TRUE(r.in_contact());
  EXPECT_NEAR(r.pose().y_m, r.robot().radius_m(), 1e-5);
  const double x0 = r.pose().x_m;
  const auto c = r.counters();
  r.step(1.0);
  const double wheel_m = khepera::counter_delta(c[0], r.counters()[0]) * 0.08e-3;
  const double moved = r.pose().x_m - x0;
  EXPECT_NEAR(moved, wheel_m * std::cos(test::deg(10)), 0.002);
  EXPECT_LT(moved, wheel_m);
}

TEST(Collision, CurvingAlongObstaclesNeverPenetrates) {
  SimRobot r(tray(0.1, 0.1, 0, {rect(0.3, 0.3, 0.1, 0.1), rect(0.35, 0.05, 0.1, 0.2)}),
             config::RobotParams{}, quiet(), 7);
  const int cmds[][2] = {{127, 90}, {60, 127}, {127, 127}, {-40, 127}, {127, 10}, {80, 80}};
  for (int rep = 0; rep < 3; ++rep)
    for (const auto& c : cmds) ASSERT_TRUE(drive_checked(r, c[0], c[1], 2.0));
  EXPECT_GE(r.contacts(), 1);
}

TEST(Collision, TurningInPlaceAtContactIsAllowed) {
  SimRobot r(tray(0.6, 0.375, 0), config::RobotParams{}, quiet(), 1);
  ASSERT_TRUE(drive_checked(r, 127, 127, 5.0));
  ASSERT_TRUE(r.in_contact());
  const TruePose p = r.pose();
  r.set_speed(0, 0);
  r.step(6.0);
  ASSERT_TRUE(drive_checked(r, -20, 20, 1.0));
  EXPECT_NEAR(r.pose().x_m, p.x_m, 1e-12);
  EXPECT_NEAR(r.pose().y_m, p.y_m, 1e-12);
  EXPECT_GT(std::abs(std::remainder(r.pose().theta_rad - p.theta_rad, 2 * std::numbers::pi)), 0.5);
}

TEST(Collision, BackingAwayLeavesContactAndContactsCount) {
  SimRobot r(tray(0.6, 0.375, 0), config::RobotParams{}, quiet(), 1);
  ASSERT_TRUE(drive_checked(r, 20, 20, 3.0));
  ASSERT_TRUE(r.in_contact());
  EXPECT_EQ(r.contacts(), 1);
  ASSERT_TRUE(drive_checked(r, -20, -20, 3.0));  // ~0.29 m back
  EXPECT_FALSE(r.in_contact());
  EXPECT_LT(r.pose().x_m, 0.5);
  ASSERT_TRUE(drive_checked(r, 20, 20, 5.0));
  EXPECT_TRUE(r.in_contact());
  EXPECT_EQ(r.contacts(), 2);
}

TEST(Collision, SlowApproachStopsAtContactToo) {
  SimRobot r(tray(0.70, 0.375, 0), config::RobotParams{}, quiet(), 1);
  r.set_speed(3, 3);
  for (int i = 0; i < 400; ++i) r.step(0.01);
  ASSERT_TRUE(r.in_contact());
  EXPECT_NEAR(r.pose().x_m, 0.75 - r.robot().radius_m(), 1e-6);
  EXPECT_LE(r.pose().x_m, 0.75 - r.robot().radius_m());
}

TEST(Collision, StartingOverlappingCanOnlyMoveOut) {
  // A bad start pose 10 mm into the right wall: forward is refused, backing out works.
  SimRobot r(tray(0.75 - 0.0165, 0.375, 0), config::RobotParams{}, quiet(), 1);
  r.set_speed(20, 20);
  r.step(1.0);
  EXPECT_NEAR(r.pose().x_m, 0.75 - 0.0165, 1e-12);
  r.set_speed(-20, -20);
  r.step(3.0);
  EXPECT_LT(r.pose().x_m, 0.75 - 0.0265);
}

TEST(Collision, WheelSlipAgainstObstacleKeepsCountingBothWays) {
  SimRobot r(tray(0.2, 0.35, 0, {rect(0.3, 0.3, 0.1, 0.1)}), config::RobotParams{}, quiet(), 1);
  ASSERT_TRUE(drive_checked(r, 40, 40, 3.0));
  ASSERT_TRUE(r.in_contact());
  EXPECT_NEAR(r.pose().x_m, 0.3 - r.robot().radius_m(), 1e-6);
  const auto c = r.counters();
  const double body_pulses = r.distance_m() / 8e-5;
  EXPECT_GT(c[0] - body_pulses, 1000);  // the wheels turned further than the body went
}

}  // namespace
}  // namespace coverd::emu
