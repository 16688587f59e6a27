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

inline double deg(double d) {
  return d * kPi / 180.0;
}

}  // namespace coverd::planner::detail
