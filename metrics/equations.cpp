#include "metrics/equations.hpp"

#include <cmath>
#include <limits>

namespace coverd::metrics {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool finite(double a, double b, double c) {
  return std::isfinite(a) && std::isfinite(b) && std::isfinite(c);
}

}  // namespace

double coverage_percent(double total_area, double obstacle_area, double covered_area) {
  if (!finite(total_area, obstacle_area, covered_area) || obstacle_area < 0.0 ||
      covered_area < 0.0 || !(total_area > obstacle_area))
    return kNaN;
  return 100.0 * covered_area / (total_area - obstacle_area);
}

double minimum_path_m(double floor_area_m2, double robot_width_m) {
  if (!finite(floor_area_m2, robot_width_m, 0.0) || floor_area_m2 < 0.0 || !(robot_width_m > 0.0))
    return kNaN;
  return floor_area_m2 / robot_width_m;
}

double efficiency(double actual_path_m, double minimum_path_m, double coverage_percent) {
  if (!finite(actual_path_m, minimum_path_m, coverage_percent) || actual_path_m < 0.0 ||
      !(minimum_path_m > 0.0) || !(coverage_percent > 0.0))
    return kNaN;
  return actual_path_m / (minimum_path_m * coverage_percent / 100.0);
}

}  // namespace coverd::metrics
