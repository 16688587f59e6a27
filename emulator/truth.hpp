#pragma once
// The true coverage of a run: the world rasterised (a cell is an obstacle when its centre is in
// an obstacle or on an edge), the reachable floor of the paper's section 7, and the robot's disc
// swept along its true poses. The sim's ground truth for the camera metric. Not thread-safe: one
// owner (the loop that steps the emulator).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "config/world.hpp"
#include "metrics/coverage_grid.hpp"

namespace coverd::emu {

// The reachable floor a run missed, by what lies within a robot's radius of it straight along
// the axes (the arena's walls count): a surface across x only (walls and faces facing +-x,
// where strips along x end), across y only (faces a strip along x runs beside), both (corners
// and slanted faces), or none (open floor). Floor that near a surface is swept only by a disc
// that comes within its own radius of it; the scallops a zigzag leaves between the ends of its
// strips lie there.
struct MissedFloor {
  double across_x_m2 = 0.0;
  double across_y_m2 = 0.0;
  double corner_m2 = 0.0;
  double open_m2 = 0.0;

  MissedFloor& operator+=(const MissedFloor& o) {
    across_x_m2 += o.across_x_m2;
    across_y_m2 += o.across_y_m2;
    corner_m2 += o.corner_m2;
    open_m2 += o.open_m2;
    return *this;
  }
  MissedFloor operator*(double k) const {
    return {k * across_x_m2, k * across_y_m2, k * corner_m2, k * open_m2};
  }
};

struct TruthSummary {
  std::size_t total_cells = 0;              // A_t: the whole arena
  std::size_t obstacle_cells = 0;           // A_o
  std::size_t covered_cells = 0;            // A_r: free cells the disc touched
  std::size_t reachable_cells = 0;          // floor a disc from the start can touch
  std::size_t covered_reachable_cells = 0;  // reachable cells the disc touched
  double cell_area_m2 = 0.0;
  double floor_area_m2 = 0.0;               // (A_t - A_o) x cell area, for D_m
  double reachable_area_m2 = 0.0;           // reachable cells x cell area
  double coverage_percent = 0.0;            // C_true, eq. (8); NaN when there is no floor
  double reachable_coverage_percent = 0.0;  // 100 covered reachable / reachable; NaN if none
  double repeated_share = 0.0;              // covered cells entered twice or more / covered cells
  MissedFloor missed;                       // reachable floor not covered, by where it lies
};

class TruthMap {
 public:
  // Throws std::invalid_argument on a non-positive radius or cell size, or a bad arena.
  TruthMap(const config::World& world, double robot_radius_m, double cell_m = 0.001);

  // The robot's centre at a new true pose: the disc sweeps in a straight line from the previous
  // pose (the first pose stamps the disc where it stands). A non-finite pose is skipped.
  void add_pose(double x_m, double y_m);

  TruthSummary summary() const;
  const metrics::CoverageGrid& grid() const { return grid_; }
  // 1 = reachable, in grid().index() order.
  const std::vector<std::uint8_t>& reachable() const { return reachable_; }
  double robot_radius_m() const { return radius_m_; }

 private:
  double radius_m_;
  metrics::CoverageGrid grid_;
  std::vector<std::uint8_t> reachable_;
  // Per cell: bit 0 a surface within the robot's radius along x, bit 1 along y.
  std::vector<std::uint8_t> near_;
  bool has_pose_ = false;
  Eigen::Vector2d last_m_ = Eigen::Vector2d::Zero();
};

}  // namespace coverd::emu
