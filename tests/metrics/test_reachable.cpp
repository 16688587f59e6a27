#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "metrics/reachable.hpp"

namespace coverd::metrics {
namespace {

// Clearance of an open w x h box at 1 mm cells, for cols x rows cells.
std::vector<double> box_clearance(int cols, int rows) {
  std::vector<double> c(static_cast<std::size_t>(cols) * rows);
  for (int r = 0; r < rows; ++r)
    for (int k = 0; k < cols; ++k) {
      const double x = (k + 0.5) * 0.001, y = (r + 0.5) * 0.001;
      c[r * cols + k] = std::min({x, y, cols * 0.001 - x, rows * 0.001 - y});
    }
  return c;
}

std::size_t count(const std::vector<std::uint8_t>& m) {
  return static_cast<std::size_t>(std::count(m.begin(), m.end(), 1));
}

TEST(Reachable, OpenBoxMissesOnlyTheCorners) {
  const double r = 0.0265;
  const std::vector<double> c = box_clearance(200, 150);
  const auto m = reachable_cells({200, 150, 0.001, c}, r, 100, 75);
  const double expected = (0.2 * 0.15 - (4 - M_PI) * r * r) / 1e-6;
  EXPECT_NEAR(double(count(m)), expected, 0.002 * expected);
  EXPECT_EQ(m[0], 0);             // the corner cell
  EXPECT_EQ(m[100], 1);           // against the bottom wall
  EXPECT_EQ(m[75 * 200 + 0], 1);  // against the left wall
}

TEST(Reachable, BoxTooSmallForTheDiscIsUnreachable) {
  const std::vector<double> c = box_clearance(40, 40);
  EXPECT_EQ(count(reachable_cells({40, 40, 0.001, c}, 0.0265, 20, 20)), 0u);
}

TEST(Reachable, SizeMismatchThrows) {
  const std::vector<double> c(10);
  EXPECT_THROW(reachable_cells({4, 4, 0.001, c}, 0.01, 0, 0), std::invalid_argument);
}

}  // namespace
}  // namespace coverd::metrics
