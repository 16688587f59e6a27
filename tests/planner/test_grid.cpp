#include <gtest/gtest.h>

#include "planner/planner.hpp"
#include "planner/strip_grid.hpp"

namespace coverd::planner {
namespace {

TEST(StripGrid, RowsAndColumnsRoundTrip) {
  const StripGrid g(0.1, 0.2, 0.05, 0.01, 0.5);
  const int r = g.row_of(0.2);
  EXPECT_DOUBLE_EQ(g.row_y(r), 0.2);
  EXPECT_DOUBLE_EQ(g.row_y(r + 1), 0.25);
  EXPECT_NEAR(g.col_x(g.col_of(0.137)), 0.14, 1e-12);
  EXPECT_EQ(g.state(-1, 0), CellState::Blocked);
}

TEST(StripGrid, NearestFrontierFollowsCoveredCells) {
  StripGrid g(0.0, 0.0, 0.05, 0.01, 0.2);
  const int r = g.row_of(0.0);
  const int c = g.col_of(0.0);
  for (int k = -3; k <= 3; ++k) g.cover(r, c + k, 0.0, 0.0);
  for (int k = -3; k <= 3; ++k) {
    g.block(r + 1, c + k);
    g.block(r - 1, c + k);
  }
  g.block(r, c - 4);
  const auto f = g.nearest_frontier(r, c);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->row, r);
  EXPECT_EQ(f->col, c + 3);
  EXPECT_EQ(f->next_col, c + 4);
  EXPECT_EQ(f->path.size(), 3U);

  g.forbid(r, c + 3, r, c + 4);
  EXPECT_FALSE(g.nearest_frontier(r, c).has_value());
}

TEST(StripGrid, BlockDoesNotUndoCoverage) {
  StripGrid g(0.0, 0.0, 0.05, 0.01, 0.1);
  g.cover(2, 2, 0.0, 0.0);
  g.block(2, 2);
  EXPECT_EQ(g.state(2, 2), CellState::Covered);
}

TEST(Planner, StopsBeforeAWallAhead) {
  Planner p;
  Readings in;
  in.ir = {0, 0, 1023, 1023, 0, 0, 0, 0};
  for (int i = 0; i < 5; ++i) {
    const WheelSpeeds w = p.step(in);
    EXPECT_LE(w.left + w.right, 0) << "must not drive into the wall";
    in.time_s += 0.02;
  }
}

TEST(Planner, FirstBacksDownThenSweepsInTheOpen) {
  Planner p;
  Readings in;
  const WheelSpeeds first = p.step(in);
  EXPECT_GT(first.left, first.right) << "turns clockwise, towards -y, first";
  EXPECT_EQ(p.mode(), Mode::Boundary);
  // Pretend the turn is done and a wall is touching ahead: the planner anchors its strips there.
  in.theta_rad = -1.5707963267948966;
  in.ir = {0, 0, 1023, 1023, 0, 0, 0, 0};
  for (int i = 0; i < 10; ++i) p.step(in);
  in.ir = {};
  in.theta_rad = 0.0;
  WheelSpeeds w;
  for (int i = 0; i < 10; ++i) w = p.step(in);
  EXPECT_GT(w.left, 0);
  EXPECT_GT(w.right, 0);
  EXPECT_LE(w.left, 127);
  EXPECT_EQ(p.mode(), Mode::Normal);
  EXPECT_FALSE(p.done());
  EXPECT_GT(p.snapshot().covered_cells, 0);
}

}  // namespace
}  // namespace coverd::planner
