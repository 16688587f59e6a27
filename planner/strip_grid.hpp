#pragma once
// The planner's memory of the floor, in the odometry frame: one row per boustrophedon strip
// (rows strip_spacing apart, row 0 through the start pose), each row cut into cells along x.
// A cell is Unknown, Covered (the robot's centre passed through it, at the recorded y) or
// Blocked (the robot's disc cannot reach it). Plain value type, thread-bound.

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

namespace coverd::planner {

enum class CellState : std::uint8_t { Unknown, Covered, Blocked };

struct GridCell {
  CellState state = CellState::Unknown;
  float x_m = 0.0F;          // where the centre crossed it (Covered), else the column's x
  float y_m = 0.0F;          // ... else the row's y
  std::uint8_t no_edge = 0;  // bit per neighbour (kUp, kDown, kLeft, kRight): transit failed
};

// A covered cell next to an unknown one, and the path of cells to it (start excluded).
struct Frontier {
  int row = 0;
  int col = 0;
  int next_row = 0;  // the unknown neighbour
  int next_col = 0;
  std::vector<std::pair<int, int>> path;
};

class StripGrid {
 public:
  static constexpr std::uint8_t kUp = 1, kDown = 2, kLeft = 4, kRight = 8;

  StripGrid(double x0_m, double y0_m, double spacing_m, double cell_m, double half_extent_m);

  int rows() const { return rows_; }
  int cols() const { return cols_; }
  bool inside(int row, int col) const { return row >= 0 && row < rows_ && col >= 0 && col < cols_; }
  int row_of(double y_m) const;
  int col_of(double x_m) const;
  double row_y(int row) const;  // nominal y of a strip
  double col_x(int col) const;  // centre x of a column

  const GridCell& at(int row, int col) const { return cells_[index(row, col)]; }
  CellState state(int row, int col) const;  // Blocked outside the grid
  void cover(int row, int col, double x_m, double y_m);
  void block(int row, int col);  // only Unknown cells become Blocked
  void forbid(int row, int col, int to_row, int to_col);

  // Breadth-first search over covered cells from (row, col), nearest first.
  std::optional<Frontier> nearest_frontier(int row, int col) const;
  int count(CellState s) const;

 private:
  std::size_t index(int row, int col) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(cols_) +
           static_cast<std::size_t>(col);
  }
  double x0_, y0_, spacing_, cell_;
  int rows_, cols_, row_base_, col_base_;
  std::vector<GridCell> cells_;
};

}  // namespace coverd::planner
