#pragma once
// Angle helpers shared by the planner's translation units. Internal to planner/.

#include <cmath>
#include <numbers>

namespace coverd::planner::detail {

inline constexpr double kPi = std::numbers::pi;

// The angle in (-pi, pi].
inline double wrap(double a) {
  return std::remainder(a, 2.0 * kPi);
}

// The error of a turn towards a heading, from the wrapped error: over a quarter turn it keeps
// the way the turn began (`way`, 0 until then), since at +-pi the wrapped error changes sign
// with every small wiggle of the heading, and a robot following it would rock in place.
inline double held_turn(double error, int& way) {
  if (std::abs(error) < 0.5 * kPi) {
    way = 0;
    return error;
  }
  if (way == 0) way = error >= 0.0 ? 1 : -1;
  return error * way < 0.0 ? error + way * 2.0 * kPi : error;
}

inline double deg(double d) {
  return d * kPi / 180.0;
}

}  // namespace coverd::planner::detail
