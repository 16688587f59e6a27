#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "metrics/coverage_grid.hpp"

namespace coverd::metrics {
namespace {

using V = Eigen::Vector2d;
constexpr double kR = 0.0265;
constexpr double kPi = std::numbers::pi;

double covered_m2(const CoverageGrid& g) {
  return static_cast<double>(g.covered_cells()) * g.cell_area_m2();
}

// A straight run in 50 Hz steps of step_m, as the sim feeds poses.
void drive(CoverageGrid& g, V from, V to, double step_m) {
  const int n = static_cast<int>(std::ceil((to - from).norm() / step_m));
  V last = from;
  for (int i = 1; i <= n; ++i) {
    const V next = from + (to - from) * (double(i) / n);
    g.sweep_disc(last, next, kR);
    last = next;
  }
}

TEST(CoverageGrid, SizesInCells) {
  const CoverageGrid g(0.75, 0.49);
  EXPECT_EQ(g.cols(), 750);
  EXPECT_EQ(g.rows(), 490);
  EXPECT_EQ(g.total_cells(), 750u * 490u);
  EXPECT_EQ(g.covered_cells(), 0u);
  EXPECT_EQ(g.repeated_share(), 0.0);
  EXPECT_THROW(CoverageGrid(0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(CoverageGrid(1.0, 1.0, -0.001), std::invalid_argument);
}

TEST(CoverageGrid, StationaryDiscCoversPiRSquared) {
  CoverageGrid g(0.75, 0.75);
  g.sweep_disc(V(0.30021, 0.29987), V(0.30021, 0.29987), kR);
  g.sweep_disc(V(0.30021, 0.29987), V(0.30021, 0.29987), kR);
  EXPECT_NEAR(covered_m2(g), kPi * kR * kR, 0.005 * kPi * kR * kR);
  EXPECT_EQ(g.repeated_cells(), 0u);
}

TEST(CoverageGrid, StraightSweepCoversAStadium) {
  CoverageGrid g(0.75, 0.75);
  const V a(0.1, 0.2), b(0.6, 0.45);
  g.sweep_disc(a, b, kR);
  const double stadium = 2 * kR * (b - a).norm() + kPi * kR * kR;
  EXPECT_NEAR(covered_m2(g), stadium, 0.005 * stadium);
  EXPECT_EQ(g.state(350, 325), CellState::covered);  // on the segment
  EXPECT_EQ(g.state(100, 600), CellState::free);
}

double segment_distance(V p, V a, V b) {
  const V d = b - a;
  const double t =
      d.squaredNorm() > 0 ? std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * d - p).norm();
}

TEST(CoverageGrid, MarksExactlyTheCellsWithinRadiusOfTheSegment) {
  for (const auto& [a, b] :
       {std::pair{V(0.05, 0.07), V(0.0513, 0.0714)}, std::pair{V(0.10013, 0.1), V(0.10013, 0.2)},
        std::pair{V(0.14, 0.03), V(0.02, 0.11)}, std::pair{V(0.1002, 0.0997), V(0.1002, 0.0997)}}) {
    CoverageGrid g(0.2, 0.2);
    g.sweep_disc(a, b, kR);
    for (int r = 0; r < g.rows(); ++r)
      for (int c = 0; c < g.cols(); ++c)
        ASSERT_EQ(g.state(c, r) != CellState::free, segment_distance(g.centre_m(c, r), a, b) <= kR)
            << c << "," << r;
  }
}

TEST(CoverageGrid, BothDirectionsMarkTheSameCells) {
  for (const auto& [a, b] :
       {std::pair{V(0.1, 0.2), V(0.6, 0.45)}, std::pair{V(0.1, 0.3), V(0.7, 0.3)},
        std::pair{V(0.3, 0.1), V(0.3, 0.7)}, std::pair{V(0.7011, 0.0123), V(0.0377, 0.6049)}}) {
    CoverageGrid there(0.75, 0.75), back(0.75, 0.75);
    there.sweep_disc(a, b, kR);
    back.sweep_disc(b, a, kR);
    EXPECT_EQ(there.covered_cells(), back.covered_cells());
    EXPECT_TRUE(std::equal(there.states().begin(), there.states().end(), back.states().begin()));
  }
}

TEST(CoverageGrid, ManySmallStepsEqualOneSweepWithoutRepeats) {
  CoverageGrid whole(0.75, 0.75), steps(0.75, 0.75);
  const V a(0.05, 0.07), b(0.68, 0.51);
  whole.sweep_disc(a, b, kR);
  drive(steps, a, b, 0.002);
  EXPECT_NEAR(double(steps.covered_cells()), double(whole.covered_cells()),
              1e-3 * whole.covered_cells());
  EXPECT_EQ(steps.repeated_cells(), 0u);
  EXPECT_EQ(steps.repeated_share(), 0.0);
}

TEST(CoverageGrid, OutAndBackRepeatsAllButTheTurningDisc) {
  CoverageGrid g(0.75, 0.75);
  const V a(0.1, 0.3), b(0.5, 0.3);
  drive(g, a, b, 0.002);
  drive(g, b, a, 0.002);
  // Only the cells under the disc at the turn were never left.
  const double turn_cells = kPi * kR * kR / g.cell_area_m2();
  const double expected = double(g.covered_cells()) - turn_cells;
  EXPECT_NEAR(double(g.repeated_cells()), expected, 0.01 * expected);
  EXPECT_GT(g.repeated_share(), 0.85);
}

TEST(CoverageGrid, ALiftedDiscEntersAgain) {
  CoverageGrid g(0.75, 0.75);
  g.sweep_disc(V(0.3, 0.3), V(0.3, 0.3), kR);
  g.sweep_disc(V(0.6, 0.6), V(0.6, 0.6), kR);
  g.sweep_disc(V(0.3, 0.3), V(0.3, 0.3), kR);
  EXPECT_EQ(g.repeated_cells() * 2, g.covered_cells());
}

TEST(CoverageGrid, BlockedCellsAreNeverCovered) {
  CoverageGrid g(0.1, 0.1);
  std::vector<std::uint8_t> mask(g.total_cells(), 0);
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < 50; ++c) mask[g.index(c, r)] = 1;
  g.set_blocked(mask);
  EXPECT_EQ(g.blocked_cells(), 5000u);
  drive(g, V(0.0, 0.05), V(0.1, 0.05), 0.002);
  drive(g, V(0.1, 0.05), V(0.0, 0.05), 0.002);
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < 50; ++c) ASSERT_EQ(g.state(c, r), CellState::blocked);
  EXPECT_LE(g.covered_cells(), 5000u);
  EXPECT_GT(g.covered_cells(), 2000u);
  EXPECT_THROW(g.set_blocked(mask), std::logic_error);
  EXPECT_THROW(g.set_region(std::vector<std::uint8_t>(3)), std::invalid_argument);
}

TEST(CoverageGrid, RegionCountsItsCoveredCells) {
  CoverageGrid g(0.1, 0.1);
  std::vector<std::uint8_t> region(g.total_cells(), 0);
  for (int c = 0; c < g.cols(); ++c) region[g.index(c, 50)] = 1;
  g.set_region(region);
  g.sweep_disc(V(0.05, 0.05), V(0.05, 0.05), 0.0105);
  EXPECT_EQ(g.region_cells(), 100u);
  // Row 50's centre is 0.5 mm above the disc's: half a chord of sqrt(10.5^2 - 0.5^2) cells.
  EXPECT_EQ(g.covered_in_region(), 20u);
}

TEST(CoverageGrid, DiscOffTheGridIsClippedAndBadInputIgnored) {
  CoverageGrid g(0.1, 0.1);
  g.sweep_disc(V(-1.0, -1.0), V(2.0, -1.0), kR);
  EXPECT_EQ(g.covered_cells(), 0u);
  g.sweep_disc(V(0.0, 0.0), V(0.0, 0.0), kR);
  EXPECT_NEAR(covered_m2(g), kPi * kR * kR / 4, 0.02 * kPi * kR * kR / 4);
  const std::size_t before = g.covered_cells();
  g.sweep_disc(V(NAN, 0.0), V(0.05, 0.05), kR);
  g.sweep_disc(V(0.05, 0.05), V(0.05, 0.05), -1.0);
  EXPECT_EQ(g.covered_cells(), before);
}

}  // namespace
}  // namespace coverd::metrics
