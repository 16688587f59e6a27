#include <gtest/gtest.h>

#include "emulator/geometry.hpp"
#include "test_worlds.hpp"

namespace coverd::emu {
namespace {

using test::rect;
using test::tray;
using V = Eigen::Vector2d;

TEST(Geometry, SegmentsAreWallsThenObstacleEdges) {
  const config::Polygon tri{{0.3, 0.3}, {0.4, 0.3}, {0.35, 0.4}};
  const WorldGeometry g(tray(0.1, 0.1, 0, {rect(0.1, 0.5, 0.1, 0.1), tri}));
  ASSERT_EQ(g.segments().size(), 4u + 4u + 3u);
  EXPECT_EQ(g.segments()[0].a, V(0, 0));
  EXPECT_EQ(g.segments()[0].b, V(0.75, 0));
  EXPECT_EQ(g.segments()[4].a, V(0.1, 0.5));
  EXPECT_EQ(g.segments()[10].b, V(0.3, 0.3));  // the triangle closes
}

TEST(Geometry, ClearanceInsideArenaIsDistanceToNearestWall) {
  const WorldGeometry g(tray(0.1, 0.1, 0));
  EXPECT_NEAR(g.clearance(V(0.375, 0.375)), 0.375, 1e-12);
  EXPECT_NEAR(g.clearance(V(0.02, 0.4)), 0.02, 1e-12);
  EXPECT_NEAR(g.clearance(V(0.7, 0.74)), 0.01, 1e-12);
  EXPECT_NEAR(g.clearance(V(0.0, 0.3)), 0.0, 1e-12);
}

TEST(Geometry, ClearanceIsNegativeOutsideArena) {
  const WorldGeometry g(tray(0.1, 0.1, 0));
  EXPECT_NEAR(g.clearance(V(-0.01, 0.3)), -0.01, 1e-12);
  EXPECT_NEAR(g.clearance(V(0.3, 0.76)), -0.01, 1e-12);
  EXPECT_NEAR(g.clearance(V(-0.03, -0.04)), -0.05, 1e-12);  // nearest is the corner
}

TEST(Geometry, ClearanceAroundAndInsideObstacle) {
  const WorldGeometry g(tray(0.1, 0.1, 0, {rect(0.3, 0.3, 0.1, 0.1)}));
  EXPECT_NEAR(g.clearance(V(0.25, 0.35)), 0.05, 1e-12);
  EXPECT_NEAR(g.clearance(V(0.43, 0.44)), 0.05, 1e-12);  // corner: 3-4-5
  EXPECT_NEAR(g.clearance(V(0.32, 0.35)), -0.02, 1e-12);
  EXPECT_NEAR(g.clearance(V(0.35, 0.35)), -0.05, 1e-12);
  EXPECT_TRUE(g.disc_fits(V(0.25, 0.35), 0.0499));
  EXPECT_FALSE(g.disc_fits(V(0.25, 0.35), 0.0501));
}

TEST(Geometry, InsideObstacleCountsTheBoundary) {
  const config::Polygon cw{{0.5, 0.5}, {0.5, 0.6}, {0.6, 0.5}};  // clockwise triangle
  const WorldGeometry g(tray(0.1, 0.1, 0, {rect(0.3, 0.3, 0.1, 0.1), cw}));
  EXPECT_TRUE(g.inside_obstacle(V(0.35, 0.35)));
  EXPECT_TRUE(g.inside_obstacle(V(0.3, 0.35)));  // edge
  EXPECT_TRUE(g.inside_obstacle(V(0.4, 0.4)));   // vertex
  EXPECT_FALSE(g.inside_obstacle(V(0.2999, 0.35)));
  EXPECT_TRUE(g.inside_obstacle(V(0.52, 0.52)));
  EXPECT_TRUE(g.inside_obstacle(V(0.55, 0.55)));  // hypotenuse
  EXPECT_FALSE(g.inside_obstacle(V(0.56, 0.56)));
  EXPECT_FALSE(g.inside_obstacle(V(0.1, 0.1)));
}

TEST(Geometry, OverlappingObstaclesAndWalls) {
  // Two overlapping blocks, one block sticking out through the right wall.
  const WorldGeometry g(
      tray(0.1, 0.1, 0,
           {rect(0.2, 0.2, 0.1, 0.1), rect(0.25, 0.25, 0.1, 0.1), rect(0.7, 0.4, 0.2, 0.1)}));
  EXPECT_TRUE(g.inside_obstacle(V(0.27, 0.27)));  // in both
  EXPECT_LT(g.clearance(V(0.27, 0.27)), 0.0);
  EXPECT_LT(g.clearance(V(0.33, 0.33)), 0.0);          // only in the second
  EXPECT_NEAR(g.clearance(V(0.4, 0.3)), 0.05, 1e-12);  // free: distance to the union
  EXPECT_NEAR(g.clearance(V(0.65, 0.45)), 0.05, 1e-12);
  EXPECT_LT(g.clearance(V(0.72, 0.45)), 0.0);
  EXPECT_LT(g.clearance(V(0.8, 0.45)), 0.0);  // outside the arena and in the block
}

TEST(Geometry, RayDistanceToWallsAndObstacles) {
  const WorldGeometry g(tray(0.1, 0.1, 0, {rect(0.3, 0.3, 0.1, 0.1)}));
  EXPECT_NEAR(g.ray_distance(V(0.1, 0.1), V(1, 0), 1.0), 0.65, 1e-12);
  EXPECT_NEAR(g.ray_distance(V(0.1, 0.1), V(-1, 0), 1.0), 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(g.ray_distance(V(0.1, 0.1), V(-1, 0), 0.05), 0.05);  // nothing within max
  EXPECT_NEAR(g.ray_distance(V(0.2, 0.35), V(1, 0), 1.0), 0.1, 1e-12);
  const V diag = V(1, 1).normalized();
  EXPECT_NEAR(g.ray_distance(V(0.2, 0.2), diag, 1.0), std::sqrt(2.0) * 0.1, 1e-12);
  // Grazing the block's corner still hits it; passing beside it does not.
  EXPECT_NEAR(g.ray_distance(V(0.2, 0.4), V(1, 0), 1.0), 0.1, 1e-12);
  EXPECT_NEAR(g.ray_distance(V(0.2, 0.41), V(1, 0), 1.0), 0.55, 1e-12);
}

TEST(Geometry, RayAlongAnEdgeHitsItsNearEnd) {
  const WorldGeometry g(tray(0.1, 0.1, 0, {rect(0.3, 0.3, 0.1, 0.1)}));
  EXPECT_NEAR(g.ray_distance(V(0.2, 0.3), V(1, 0), 1.0), 0.1, 1e-12);
  EXPECT_NEAR(g.ray_distance(V(0.3, 0.1), V(0, 1), 1.0), 0.2, 1e-12);
}

}  // namespace
}  // namespace coverd::emu
