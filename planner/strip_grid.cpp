#include "planner/strip_grid.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>

namespace coverd::planner {

namespace {
struct Step {
  int dr, dc;
  std::uint8_t bit;
};
constexpr std::array<Step, 4> kSteps{{{1, 0, StripGrid::kUp},
                                      {-1, 0, StripGrid::kDown},
                                      {0, -1, StripGrid::kLeft},
                                      {0, 1, StripGrid::kRight}}};
std::uint8_t bit_towards(int dr, int dc) {
  for (const Step& s : kSteps)
    if (s.dr == dr && s.dc == dc) return s.bit;
  return 0;
}
}  // namespace

StripGrid::StripGrid(double x0_m, double y0_m, double spacing_m, double cell_m,
                     double half_extent_m)
    : x0_(x0_m), y0_(y0_m), spacing_(spacing_m), cell_(cell_m) {
  row_base_ = static_cast<int>(std::ceil(half_extent_m / spacing_m));
  col_base_ = static_cast<int>(std::ceil(half_extent_m / cell_m));
  rows_ = 2 * row_base_ + 1;
  cols_ = 2 * col_base_ + 1;
  cells_.resize(static_cast<std::size_t>(rows_) * static_cast<std::size_t>(cols_));
  for (int r = 0; r < rows_; ++r)
    for (int c = 0; c < cols_; ++c) {
      cells_[index(r, c)].x_m = static_cast<float>(col_x(c));
      cells_[index(r, c)].y_m = static_cast<float>(row_y(r));
    }
}

int StripGrid::row_of(double y_m) const {
  return static_cast<int>(std::lround((y_m - y0_) / spacing_)) + row_base_;
}
int StripGrid::col_of(double x_m) const {
  return static_cast<int>(std::lround((x_m - x0_) / cell_)) + col_base_;
}
double StripGrid::row_y(int row) const {
  return y0_ + (row - row_base_) * spacing_;
}
double StripGrid::col_x(int col) const {
  return x0_ + (col - col_base_) * cell_;
}

CellState StripGrid::state(int row, int col) const {
  return inside(row, col) ? cells_[index(row, col)].state : CellState::Blocked;
}

void StripGrid::cover(int row, int col, double x_m, double y_m) {
  if (!inside(row, col)) return;
  GridCell& c = cells_[index(row, col)];
  if (c.state == CellState::Covered) return;
  c.state = CellState::Covered;
  c.x_m = static_cast<float>(x_m);
  c.y_m = static_cast<float>(y_m);
}

void StripGrid::block(int row, int col) {
  if (inside(row, col) && cells_[index(row, col)].state == CellState::Unknown)
    cells_[index(row, col)].state = CellState::Blocked;
}

void StripGrid::forbid(int row, int col, int to_row, int to_col) {
  if (!inside(row, col)) return;
  cells_[index(row, col)].no_edge |= bit_towards(to_row - row, to_col - col);
  if (inside(to_row, to_col))
    cells_[index(to_row, to_col)].no_edge |= bit_towards(row - to_row, col - to_col);
}

std::optional<Frontier> StripGrid::nearest_frontier(int row, int col) const {
  if (!inside(row, col)) return std::nullopt;
  std::vector<int> parent(cells_.size(), -2);
  std::deque<int> queue{static_cast<int>(index(row, col))};
  parent[index(row, col)] = -1;
  while (!queue.empty()) {
    const int i = queue.front();
    queue.pop_front();
    const int r = i / cols_;
    const int c = i % cols_;
    const GridCell& cell = cells_[static_cast<std::size_t>(i)];
    for (const Step& s : kSteps) {
      const int nr = r + s.dr;
      const int nc = c + s.dc;
      if (!inside(nr, nc) || (cell.no_edge & s.bit) != 0) continue;
      const std::size_t ni = index(nr, nc);
      if (cells_[ni].state == CellState::Unknown) {
        Frontier f{r, c, nr, nc, {}};
        for (int k = i; parent[static_cast<std::size_t>(k)] != -1;
             k = parent[static_cast<std::size_t>(k)])
          f.path.emplace_back(k / cols_, k % cols_);
        std::reverse(f.path.begin(), f.path.end());
        return f;
      }
      if (cells_[ni].state == CellState::Covered && parent[ni] == -2) {
        parent[ni] = i;
        queue.push_back(static_cast<int>(ni));
      }
    }
  }
  return std::nullopt;
}

int StripGrid::count(CellState s) const {
  return static_cast<int>(
      std::count_if(cells_.begin(), cells_.end(), [s](const GridCell& c) { return c.state == s; }));
}

}  // namespace coverd::planner
