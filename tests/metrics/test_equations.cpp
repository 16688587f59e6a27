#include <gtest/gtest.h>

#include <cmath>

#include "metrics/equations.hpp"

namespace coverd::metrics {
namespace {

// The paper's section 6 run: a 512 x 334 reachable image, one obstacle, 6.00 m of odometry.
TEST(Equations, CoverageOfThePaperRun) {
  EXPECT_NEAR(coverage_percent(171008, 20000, 118586), 78.53, 0.01);
}

TEST(Equations, MinimumPathOfThePaperTray) {
  EXPECT_NEAR(minimum_path_m(0.3116, 0.053), 5.88, 0.01);
}

TEST(Equations, EfficiencyOfThePaperRun) {
  const double c = coverage_percent(171008, 20000, 118586);
  const double e = efficiency(6.00, minimum_path_m(0.3116, 0.053), c);
  EXPECT_NEAR(e, 1.30, 0.005);  // the paper's 1.29 used C rounded to 79 %
  EXPECT_NEAR(efficiency(6.00, 5.88, 79.0), 1.29, 0.005);
}

TEST(Equations, FullCoverageAtMinimumPathIsEfficiencyOne) {
  EXPECT_DOUBLE_EQ(efficiency(5.0, 5.0, 100.0), 1.0);
  EXPECT_DOUBLE_EQ(coverage_percent(100, 0, 100), 100.0);
}

TEST(Equations, DegenerateInputIsNaN) {
  EXPECT_TRUE(std::isnan(coverage_percent(100, 100, 0)));
  EXPECT_TRUE(std::isnan(coverage_percent(100, 120, 0)));
  EXPECT_TRUE(std::isnan(coverage_percent(100, -1, 0)));
  EXPECT_TRUE(std::isnan(coverage_percent(100, 0, NAN)));
  EXPECT_TRUE(std::isnan(minimum_path_m(0.3, 0.0)));
  EXPECT_TRUE(std::isnan(minimum_path_m(-0.3, 0.053)));
  EXPECT_TRUE(std::isnan(efficiency(6.0, 5.88, 0.0)));
  EXPECT_TRUE(std::isnan(efficiency(6.0, 0.0, 50.0)));
  EXPECT_TRUE(std::isnan(efficiency(-1.0, 5.88, 50.0)));
  EXPECT_TRUE(std::isnan(efficiency(INFINITY, 5.88, 50.0)));
}

}  // namespace
}  // namespace coverd::metrics
