#include <gtest/gtest.h>

#include <stdexcept>

#include "planner/floor_map.hpp"

namespace coverd::planner {
namespace {

TEST(FloorMap, CoverDiscCountsNewCellsOnce) {
  FloorMap m(0.0, 0.0, 0.005, 0.5, 0.02);
  const int first = m.cover_disc(0.1, 0.1, 0.026);
  // pi r^2 / cell^2 = 85 cells, give or take the rim.
  EXPECT_NEAR(first, 85, 8);
  EXPECT_EQ(m.cover_disc(0.1, 0.1, 0.026), 0);
  EXPECT_GT(m.cover_disc(0.11, 0.1, 0.026), 0);
  EXPECT_TRUE(m.has(m.col(0.1), m.row(0.1), FloorMap::kCovered));
  EXPECT_FALSE(m.has(m.col(0.2), m.row(0.1), FloorMap::kCovered));
}

TEST(FloorMap, ObstacleBlocksTheCentreWithinItsRadius) {
  FloorMap m(0.0, 0.0, 0.005, 0.5, 0.025);
  m.mark_obstacle(0.2, 0.2);
  EXPECT_TRUE(m.has(m.col(0.2), m.row(0.2), FloorMap::kObstacle));
  EXPECT_TRUE(m.has(m.col(0.22), m.row(0.2), FloorMap::kBlocked));
  EXPECT_FALSE(m.has(m.col(0.24), m.row(0.2), FloorMap::kBlocked));
  EXPECT_TRUE(m.obstacle_within(0.215, 0.2, 0.02));
  EXPECT_FALSE(m.obstacle_within(0.23, 0.2, 0.02));
  EXPECT_FALSE(m.open_floor(m.col(0.2), m.row(0.2)));
}

TEST(FloorMap, ObstacleWithinCanLeaveOutAWallBeside) {
  // A move along y slides past the cells of a wall beside it; a corner nearer its line stops it.
  FloorMap m(0.0, 0.0, 0.005, 0.5, 0.025);
  const int wall = m.col(0.1);
  for (int j = m.row(0.1); j <= m.row(0.3); ++j) m.mark_obstacle(m.x_of(wall), m.y_of(j));
  const double x = m.x_of(wall) + 0.023;
  EXPECT_TRUE(m.obstacle_within(x, 0.2, 0.0235));
  EXPECT_FALSE(m.obstacle_within(x, 0.2, 0.0235, 0.0225));
  m.mark_obstacle(m.x_of(wall) + 0.005, 0.25);
  EXPECT_FALSE(m.obstacle_within(x, 0.2, 0.0235, 0.0225));
  EXPECT_TRUE(m.obstacle_within(x, 0.24, 0.0235, 0.0225));
}

TEST(FloorMap, OpenFloorAlongRowsEndsAtAWall) {
  // Cells beyond a wall were never seen and never swept: they are no floor to count on.
  FloorMap m(0.0, 0.0, 0.005, 0.5, 0.02);
  const int j0 = m.row(0.09), j1 = m.row(0.11), wall = m.col(0.2);
  for (int j = j0; j <= j1; ++j) m.mark_obstacle(m.x_of(wall), m.y_of(j));
  const int rows = j1 - j0 + 1;
  const int towards_wall = m.open_beyond_x(0.17, 0.27, 0.09, 0.11);
  const int away = m.open_beyond_x(0.17, 0.07, 0.09, 0.11);
  EXPECT_EQ(towards_wall, rows * (wall - m.col(0.17)));
  EXPECT_EQ(away, rows * (m.col(0.17) - m.col(0.07) + 1));
  m.cover_disc(0.13, 0.1, 0.02);
  EXPECT_LT(m.open_beyond_x(0.17, 0.07, 0.09, 0.11), away);
}

TEST(FloorMap, TheDiscSweepingAnObstacleCellClearsIt) {
  // A reflection placed where the robot's own disc then passes was misplaced.
  FloorMap m(0.0, 0.0, 0.005, 0.5, 0.025);
  m.mark_obstacle(0.2, 0.2);
  m.cover_disc(0.2, 0.2, 0.01);
  EXPECT_FALSE(m.has(m.col(0.2), m.row(0.2), FloorMap::kObstacle));
  EXPECT_FALSE(m.has(m.col(0.22), m.row(0.2), FloorMap::kBlocked));
}

TEST(FloorMap, GainCountsOnlySeenOpenFloor) {
  FloorMap m(0.0, 0.0, 0.005, 0.5, 0.025);
  EXPECT_EQ(m.gain_at(0.1, 0.1, 0.026), 0);  // nothing seen yet
  m.mark_seen(0.05, 0.1, 0.15, 0.1);         // a beam across
  const int seen = m.gain_at(0.1, 0.1, 0.026);
  EXPECT_GT(seen, 5);
  m.cover_disc(0.1, 0.1, 0.026);
  EXPECT_EQ(m.gain_at(0.1, 0.1, 0.026), 0);
}

TEST(FloorMap, OpenBeyondStopsAtTheFirstObstacle) {
  FloorMap m(0.0, 0.0, 0.005, 0.5, 0.025);
  const int all = m.open_beyond(0.1, 0.1, 0.1, 0.2);
  m.mark_obstacle(0.1, 0.15);
  EXPECT_LT(m.open_beyond(0.1, 0.1, 0.1, 0.2), all / 2 + 2);
}

TEST(FloorMap, OpenBeyondCanCountOnlyBesideWhereTheRobotSwept) {
  // Beside an obstacle's face the next band lies inside it, never seen: it is no floor.
  FloorMap m(0.0, 0.0, 0.005, 0.5, 0.025);
  for (double x = 0.15; x <= 0.25; x += 0.005) m.cover_disc(x, 0.1, 0.026);
  const int all = m.open_beyond(0.05, 0.25, 0.13, 0.18);
  const int beside = m.open_beyond(0.05, 0.25, 0.13, 0.18, 0.1);
  int first = m.col(0.05);  // the first column the discs swept at y 0.1
  while (!m.has(first, m.row(0.1), FloorMap::kCovered)) ++first;
  EXPECT_GT(first, m.col(0.05) + 5);
  EXPECT_LT(beside, all);
  EXPECT_EQ(beside, m.open_beyond(m.x_of(first), 0.25, 0.13, 0.18));
}

TEST(FloorMap, FirstOpenRowSkipsTheCoveredBandAndStopsColumnsAtObstacles) {
  FloorMap m(0.0, 0.0, 0.005, 0.5, 0.025);
  // Two strips' swaths along y 0.1 and 0.15, from x 0.1 to 0.3: covered up to about y 0.176.
  for (double x = 0.1; x <= 0.3; x += 0.005) {
    m.cover_disc(x, 0.1, 0.026);
    m.cover_disc(x, 0.15, 0.026);
  }
  const auto open = m.first_open_row(0.12, 0.28, 0.13, 0.3, 2);
  ASSERT_TRUE(open.has_value());
  EXPECT_GT(*open, 0.17);
  EXPECT_LT(*open, 0.185);
  EXPECT_TRUE(m.open_floor(m.col(0.2), m.row(*open)));
  EXPECT_FALSE(m.open_floor(m.col(0.2), m.row(*open - m.cell())));
  // Downwards from inside the band: the first open row is below the lower swath.
  const auto below = m.first_open_row(0.12, 0.28, 0.12, 0.0, 2);
  ASSERT_TRUE(below.has_value());
  EXPECT_LT(*below, 0.075);
  // A face across every column before the open floor: nothing beyond it counts.
  for (double x = 0.1; x <= 0.3; x += 0.0025) m.mark_obstacle(x, 0.178);
  const auto walled = m.first_open_row(0.12, 0.28, 0.13, 0.3, 2);
  EXPECT_FALSE(walled.has_value());
  // Within the covered band: no open row.
  EXPECT_FALSE(m.first_open_row(0.12, 0.28, 0.13, 0.17, 2).has_value());
}

TEST(FloorMap, OutsideIsObstacleAndBlocked) {
  FloorMap m(0.0, 0.0, 0.005, 0.1, 0.025);
  EXPECT_TRUE(m.has(-1, 0, FloorMap::kObstacle));
  EXPECT_TRUE(m.has(0, m.size(), FloorMap::kBlocked));
  EXPECT_THROW(FloorMap(0, 0, 0.0, 1.0, 0.02), std::invalid_argument);
}

}  // namespace
}  // namespace coverd::planner
