#pragma once
// A raster of a W x H metre rectangle (origin at its lower-left corner; cell (col, row) has its
// centre at ((col + 0.5) cell_m, (row + 0.5) cell_m); storage row-major from y = 0) recording
// which cells a moving disc touched and whether it entered them on separate occasions.
// Not thread-safe: one owner.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace coverd::metrics {

enum class CellState : std::uint8_t {
  free = 0,      // not touched yet
  covered = 1,   // entered once
  repeated = 2,  // entered on two or more separate occasions
  blocked = 3,   // an obstacle: never covered
};

class CoverageGrid {
 public:
  // cols = ceil(width_m / cell_m) (a part cell counts whole). Throws std::invalid_argument unless
  // every size is finite and > 0.
  explicit CoverageGrid(double width_m, double height_m, double cell_m = 0.001);

  // One byte a cell in index() order, non-zero = blocked. Throws std::invalid_argument on a size
  // mismatch and std::logic_error once a sweep has been made.
  void set_blocked(std::span<const std::uint8_t> mask);
  // Cells counted apart by covered_in_region() (e.g. the reachable floor); same layout and
  // errors as set_blocked, but may be set at any time.
  void set_region(std::span<const std::uint8_t> mask);

  // Marks every free cell whose centre comes within radius_m of the segment from_m -> to_m (the
  // disc's centre moving in a straight line). A sweep starting exactly where the previous one
  // ended, with the same radius, continues it: cells the disc touched at that point were never
  // left, so they are not entered again. Any other start lifts the disc. A non-finite point or
  // radius is ignored and lifts the disc.
  void sweep_disc(const Eigen::Vector2d& from_m, const Eigen::Vector2d& to_m, double radius_m);

  int cols() const { return cols_; }
  int rows() const { return rows_; }
  double cell_m() const { return cell_m_; }
  double cell_area_m2() const { return cell_m_ * cell_m_; }
  std::size_t index(int col, int row) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(cols_) +
           static_cast<std::size_t>(col);
  }
  Eigen::Vector2d centre_m(int col, int row) const {
    return {(col + 0.5) * cell_m_, (row + 0.5) * cell_m_};
  }

  std::size_t total_cells() const { return states_.size(); }
  std::size_t blocked_cells() const { return blocked_; }
  std::size_t covered_cells() const { return covered_; }    // free cells entered at least once
  std::size_t repeated_cells() const { return repeated_; }  // ... at least twice
  std::size_t region_cells() const { return region_count_; }
  std::size_t covered_in_region() const { return covered_region_; }
  // Repeated coverage (Gabriely and Rimon): repeated / covered; 0 while nothing is covered.
  double repeated_share() const;

  CellState state(int col, int row) const { return states_[index(col, row)]; }
  std::span<const CellState> states() const { return states_; }

 private:
  void enter(int row, double x_lo, double x_hi);

  int cols_ = 0;
  int rows_ = 0;
  double cell_m_ = 0.0;
  std::vector<CellState> states_;
  std::vector<std::uint8_t> region_;  // empty: no region
  std::size_t blocked_ = 0;
  std::size_t covered_ = 0;
  std::size_t repeated_ = 0;
  std::size_t region_count_ = 0;
  std::size_t covered_region_ = 0;
  bool swept_ = false;
  bool has_last_ = false;
  Eigen::Vector2d last_to_m_ = Eigen::Vector2d::Zero();
  double last_radius_m_ = 0.0;
};

}  // namespace coverd::metrics
