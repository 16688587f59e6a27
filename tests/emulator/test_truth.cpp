#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "config/world.hpp"
#include "emulator/truth.hpp"
#include "test_worlds.hpp"

namespace coverd::emu {
namespace {

using test::rect;
using test::tray;
constexpr double kR = 0.0265;  // the Khepera's 53 mm disc

// The robot's centre driven in a straight line in 2 mm steps (50 Hz at 10 cm/s).
void drive_to(TruthMap& m, Eigen::Vector2d& at, const Eigen::Vector2d& to) {
  const int n = std::max(1, static_cast<int>(std::ceil((to - at).norm() / 0.002)));
  const Eigen::Vector2d from = at;
  for (int i = 1; i <= n; ++i) {
    const Eigen::Vector2d p = from + (to - from) * (double(i) / n);
    m.add_pose(p.x(), p.y());
  }
  at = to;
}

bool reachable_at(const TruthMap& m, double x_m, double y_m) {
  const double cell = m.grid().cell_m();
  return m.reachable()[m.grid().index(int(x_m / cell), int(y_m / cell))] != 0;
}

TEST(Truth, OpenTrayReachableFloorMissesTheFourCorners) {
  const TruthMap m(tray(0.035, 0.035, 0), kR);
  const TruthSummary s = m.summary();
  EXPECT_EQ(s.total_cells, 750u * 750u);
  EXPECT_EQ(s.obstacle_cells, 0u);
  const double expected = 0.75 * 0.75 - (4 - std::numbers::pi) * kR * kR;
  EXPECT_NEAR(s.reachable_area_m2, expected, 0.005 * expected);
  EXPECT_FALSE(reachable_at(m, 0.002, 0.002));
  EXPECT_TRUE(reachable_at(m, 0.0005, 0.3));
  EXPECT_EQ(s.reachable_coverage_percent, 0.0);
  EXPECT_EQ(s.covered_cells, 0u);
}

TEST(Truth, BoustrophedonCoversTheReachableFloor) {
  TruthMap m(tray(kR, kR, 0), kR);
  const double spacing = 0.045;  // < 2r: strips overlap
  Eigen::Vector2d at(kR, kR);
  m.add_pose(at.x(), at.y());
  bool right = true;
  for (double y = kR;; y = std::min(y + spacing, 0.75 - kR)) {
    drive_to(m, at, {at.x(), y});
    drive_to(m, at, {right ? 0.75 - kR : kR, y});
    right = !right;
    if (y >= 0.75 - kR) break;
  }
  // Strips alone leave scallops at the walls between their ends: one lap along the walls.
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(kR, 0.75 - kR), Eigen::Vector2d(kR, kR), Eigen::Vector2d(0.75 - kR, kR),
        Eigen::Vector2d(0.75 - kR, 0.75 - kR)})
    drive_to(m, at, corner);
  const TruthSummary s = m.summary();
  EXPECT_GT(s.reachable_coverage_percent, 99.9);
  EXPECT_LT(s.coverage_percent, 100.0);  // a disc never reaches the corners
  EXPECT_GT(s.coverage_percent, 99.5);
  EXPECT_EQ(s.covered_reachable_cells,
            s.covered_cells);  // a disc from the start only reaches reachable floor
  // Neighbouring strips overlap by 2r - spacing and the wall lap re-covers a band of the
  // strips' ends: about 39 %.
  EXPECT_GT(s.repeated_share, 0.3);
  EXPECT_LT(s.repeated_share, 0.45);
}

// The missed floor, by what lies beside it: a zigzag with no lap along the walls leaves only
// the scallops between the strips' ends that no move along the wall joins, against the walls
// across x (16 gaps between strips, each joined at one end; 1.65 cm^2 a scallop 45 mm apart).
TEST(Truth, MissedFloorIsToldApartByWhatLiesBesideIt) {
  TruthMap m(tray(kR, kR, 0), kR);
  Eigen::Vector2d at(kR, kR);
  m.add_pose(at.x(), at.y());
  bool right = true;
  for (double y = kR;; y = std::min(y + 0.045, 0.75 - kR)) {
    drive_to(m, at, {at.x(), y});
    drive_to(m, at, {right ? 0.75 - kR : kR, y});
    right = !right;
    if (y >= 0.75 - kR) break;
  }
  const TruthSummary s = m.summary();
  const MissedFloor& f = s.missed;
  const double missed_m2 =
      static_cast<double>(s.reachable_cells - s.covered_reachable_cells) * s.cell_area_m2;
  EXPECT_NEAR(f.across_x_m2 + f.across_y_m2 + f.corner_m2 + f.open_m2, missed_m2, 1e-9);
  EXPECT_GT(f.across_x_m2, 20e-4);
  EXPECT_LT(f.across_x_m2, 30e-4);
  EXPECT_LT(f.across_y_m2, 0.5e-4);  // the first and last strips run along those walls
  EXPECT_LT(f.open_m2, 0.5e-4);      // strips 45 mm apart overlap
  EXPECT_LT(f.corner_m2, 1e-4);

  // Nothing covered: all the reachable floor is missed, each cell in one class. A 10 cm block in
  // open floor adds bands a radius wide along its faces (27 cells of 1 mm: those whose centre
  // lies within 26.5 mm): 2 x 27 mm x 10 cm across x, as much across y.
  const TruthMap bare(tray(0.035, 0.035, 0), kR);
  const TruthMap blocked(tray(0.035, 0.035, 0, {rect(0.3, 0.3, 0.1, 0.1)}), kR);
  const MissedFloor a = bare.summary().missed, b = blocked.summary().missed;
  EXPECT_NEAR(a.across_x_m2 + a.across_y_m2 + a.corner_m2 + a.open_m2,
              bare.summary().reachable_area_m2, 1e-9);
  EXPECT_NEAR(a.across_x_m2, a.across_y_m2, 1e-9);  // a square arena
  EXPECT_NEAR(b.across_x_m2 - a.across_x_m2, 2 * 0.027 * 0.1, 0.6e-4);
  EXPECT_NEAR(b.across_y_m2 - a.across_y_m2, 2 * 0.027 * 0.1, 0.6e-4);
}

TEST(Truth, GapNarrowerThanTheRobotClosesTheRoom) {
  const auto divided = [](double gap_m) {
    const double lower = (0.75 - gap_m) / 2;
    return tray(0.1, 0.1, 0,
                {rect(0.37, 0.0, 0.01, lower), rect(0.37, lower + gap_m, 0.01, lower)});
  };
  const TruthMap closed(divided(0.045), kR);
  EXPECT_TRUE(reachable_at(closed, 0.2, 0.4));
  EXPECT_FALSE(reachable_at(closed, 0.6, 0.4));
  EXPECT_LT(closed.summary().reachable_area_m2, 0.5 * closed.summary().floor_area_m2);
  const TruthMap open(divided(0.06), kR);
  EXPECT_TRUE(reachable_at(open, 0.6, 0.4));
  EXPECT_GT(open.summary().reachable_area_m2, 0.9 * open.summary().floor_area_m2);
}

TEST(Truth, BlocksAreObstacleCellsAndNeverCovered) {
  TruthMap m(tray(0.1, 0.1, 0, {rect(0.3, 0.3, 0.1, 0.1)}), kR);
  EXPECT_EQ(m.summary().obstacle_cells, 100u * 100u);
  Eigen::Vector2d at(0.1, 0.35);
  m.add_pose(at.x(), at.y());
  drive_to(m, at, {0.3 - kR, 0.35});
  const metrics::CoverageGrid& g = m.grid();
  EXPECT_EQ(g.state(300, 350), metrics::CellState::blocked);
  EXPECT_EQ(g.state(299, 350), metrics::CellState::covered);
  EXPECT_FALSE(reachable_at(m, 0.35, 0.35));
}

TEST(Truth, SkipsANonFinitePoseWithoutLiftingTheDisc) {
  TruthMap m(tray(0.1, 0.1, 0), kR);
  Eigen::Vector2d at(0.1, 0.1);
  m.add_pose(at.x(), at.y());
  m.add_pose(NAN, 0.1);
  drive_to(m, at, {0.3, 0.1});
  EXPECT_EQ(m.summary().repeated_share, 0.0);
}

TEST(Truth, RejectsABadRadius) {
  EXPECT_THROW(TruthMap(tray(0.1, 0.1, 0), 0.0), std::invalid_argument);
  EXPECT_THROW(TruthMap(tray(0.1, 0.1, 0), kR, 0.0), std::invalid_argument);
}

TEST(Truth, PaperTrayFloorIsTheSeparatedTrayMinusTwoBlocks) {
  const TruthMap m(config::load_world(COVERD_SOURCE_DIR "/worlds/paper-tray.json"), kR);
  const TruthSummary s = m.summary();
  // 0.75 x 0.49 - 2 x 0.1 x 0.1; the paper measured 0.3116 m^2 on its own tray.
  EXPECT_NEAR(s.floor_area_m2, 0.3475, 1e-4);
  EXPECT_LT(s.reachable_area_m2, s.floor_area_m2);
  EXPECT_GT(s.reachable_area_m2, 0.95 * s.floor_area_m2);
  EXPECT_FALSE(reachable_at(m, 0.3, 0.6));  // behind the separator
}

TEST(Truth, EveryWorldHasReachableFloorAroundItsStart) {
  for (const std::string name : {"open-tray", "one-block", "five-blocks", "paper-tray"}) {
    SCOPED_TRACE(name);
    const config::World w =
        config::load_world(std::string(COVERD_SOURCE_DIR "/worlds/") + name + ".json");
    const TruthMap m(w, kR);
    const TruthSummary s = m.summary();
    EXPECT_TRUE(reachable_at(m, w.start.x_m, w.start.y_m));
    EXPECT_GT(s.reachable_area_m2, 0.9 * s.floor_area_m2);
    EXPECT_LT(s.reachable_area_m2, s.floor_area_m2);
  }
}

}  // namespace
}  // namespace coverd::emu
