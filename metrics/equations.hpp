#pragma once
// The coverage metrics of Wong, Middleton and MacDonald, "Performance metrics for robot coverage
// tasks": coverage C (eq. 8), the idealised minimum path D_m (section 4) and efficiency E
// (eq. 9). Pure functions; areas in any one unit (cells, pixels, m^2).
//
// Degenerate input (no floor left, a zero width, zero coverage, negative or non-finite values)
// gives NaN, never a division by zero: callers test with std::isnan and report "undefined".

namespace coverd::metrics {

// Eq. (8): C = 100 A_r / (A_t - A_o), in percent. NaN unless A_t > A_o >= 0 and A_r >= 0.
// Not clamped: A_r larger than the floor gives more than 100.
double coverage_percent(double total_area, double obstacle_area, double covered_area);

// Section 4: D_m = floor area / robot width, in metres. NaN unless width > 0 and area >= 0.
double minimum_path_m(double floor_area_m2, double robot_width_m);

// Eq. (9): E = D_a / (D_m x C), C as a fraction (C_percent / 100). NaN unless D_a >= 0,
// D_m > 0 and C_percent > 0.
double efficiency(double actual_path_m, double minimum_path_m, double coverage_percent);

}  // namespace coverd::metrics
