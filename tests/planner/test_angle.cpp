#include <gtest/gtest.h>

#include "planner/angle.hpp"

namespace coverd::planner::detail {
namespace {

TEST(HeldTurn, AHalfTurnKeepsTheWayItBeganWhenTheHeadingWigglesAcrossPi) {
  // Turning from heading pi - 0.002 to 0: the wrapped error is -pi + 0.002, so the turn goes
  // clockwise. The heading wiggles to -pi + 0.001 (the wheels settling): wrapped, the error
  // is now +pi - 0.001, and followed it would turn back the other way.
  int way = 0;
  const double first = held_turn(wrap(0.0 - (kPi - 0.002)), way);
  EXPECT_LT(first, 0.0);
  EXPECT_EQ(way, -1);
  const double wiggled = held_turn(wrap(0.0 - (-kPi + 0.001)), way);
  EXPECT_LT(wiggled, 0.0);
  EXPECT_NEAR(wiggled, -kPi - 0.001, 1e-9);
  // Past a quarter turn to go, the error is the plain wrapped one again.
  EXPECT_NEAR(held_turn(wrap(0.0 - 1.0), way), -1.0, 1e-12);
  EXPECT_EQ(way, 0);
  // The next turn picks its own way.
  EXPECT_GT(held_turn(wrap(kPi - 0.01), way), 0.0);
  EXPECT_EQ(way, 1);
}

}  // namespace
}  // namespace coverd::planner::detail
