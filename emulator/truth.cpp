#include "emulator/truth.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

#include "emulator/geometry.hpp"
#include "metrics/equations.hpp"
#include "metrics/reachable.hpp"

namespace coverd::emu {

TruthMap::TruthMap(const config::World& world, double robot_radius_m, double cell_m)
    : radius_m_(robot_radius_m), grid_(world.width_m, world.height_m, cell_m) {
  if (!std::isfinite(robot_radius_m) || !(robot_radius_m > 0.0))
    throw std::invalid_argument("TruthMap: robot radius must be finite and > 0");
  const WorldGeometry geometry(world);
  const int cols = grid_.cols();
  const int rows = grid_.rows();
  std::vector<double> clearance(grid_.total_cells());
  std::vector<std::uint8_t> blocked(grid_.total_cells());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const std::size_t i = grid_.index(c, r);
      clearance[i] = geometry.clearance(grid_.centre_m(c, r));
      blocked[i] = clearance[i] <= 0.0 ? 1 : 0;
    }
  grid_.set_blocked(blocked);
  const int start_col = static_cast<int>(std::floor(world.start.x_m / cell_m));
  const int start_row = static_cast<int>(std::floor(world.start.y_m / cell_m));
  reachable_ =
      metrics::reachable_cells({cols, rows, cell_m, clearance}, radius_m_, start_col, start_row);
  grid_.set_region(reachable_);
  // What lies beside each reachable cell along the axes, for the missed floor's breakdown: two
  // passes along each row and each column give the distance to the nearest blocked cell or wall.
  near_.assign(grid_.total_cells(), 0);
  const int reach = std::max(1, static_cast<int>(std::lround(radius_m_ / cell_m)));
  const auto mark_line = [&](int n, auto cell_index, std::uint8_t bit) {
    int since = 0;  // cells since the last blocked one (the wall before the first)
    std::vector<int> before(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) {
      since = blocked[cell_index(k)] != 0 ? 0 : since + 1;
      before[static_cast<std::size_t>(k)] = since;
    }
    since = 0;
    for (int k = n - 1; k >= 0; --k) {
      const std::size_t i = cell_index(k);
      since = blocked[i] != 0 ? 0 : since + 1;
      if (std::min(since, before[static_cast<std::size_t>(k)]) <= reach) near_[i] |= bit;
    }
  };
  for (int r = 0; r < rows; ++r) {
    const auto along_row = [&](int c) { return grid_.index(c, r); };
    mark_line(cols, along_row, 1);
  }
  for (int c = 0; c < cols; ++c) {
    const auto along_column = [&](int r) { return grid_.index(c, r); };
    mark_line(rows, along_column, 2);
  }
}

void TruthMap::add_pose(double x_m, double y_m) {
  if (!std::isfinite(x_m) || !std::isfinite(y_m)) return;
  const Eigen::Vector2d p(x_m, y_m);
  grid_.sweep_disc(has_pose_ ? last_m_ : p, p, radius_m_);
  last_m_ = p;
  has_pose_ = true;
}

TruthSummary TruthMap::summary() const {
  TruthSummary s;
  s.total_cells = grid_.total_cells();
  s.obstacle_cells = grid_.blocked_cells();
  s.covered_cells = grid_.covered_cells();
  s.reachable_cells = grid_.region_cells();
  s.covered_reachable_cells = grid_.covered_in_region();
  s.cell_area_m2 = grid_.cell_area_m2();
  s.floor_area_m2 = static_cast<double>(s.total_cells - s.obstacle_cells) * s.cell_area_m2;
  s.reachable_area_m2 = static_cast<double>(s.reachable_cells) * s.cell_area_m2;
  s.coverage_percent = metrics::coverage_percent(static_cast<double>(s.total_cells),
                                                 static_cast<double>(s.obstacle_cells),
                                                 static_cast<double>(s.covered_cells));
  s.reachable_coverage_percent = s.reachable_cells == 0
                                     ? std::nan("")
                                     : 100.0 * static_cast<double>(s.covered_reachable_cells) /
                                           static_cast<double>(s.reachable_cells);
  s.repeated_share = grid_.repeated_share();
  std::array<std::size_t, 4> missed{};  // by near_: open, across x, across y, both
  const auto states = grid_.states();
  for (std::size_t i = 0; i < states.size(); ++i)
    if (reachable_[i] != 0 && states[i] == metrics::CellState::free) ++missed[near_[i]];
  s.missed.open_m2 = static_cast<double>(missed[0]) * s.cell_area_m2;
  s.missed.across_x_m2 = static_cast<double>(missed[1]) * s.cell_area_m2;
  s.missed.across_y_m2 = static_cast<double>(missed[2]) * s.cell_area_m2;
  s.missed.corner_m2 = static_cast<double>(missed[3]) * s.cell_area_m2;
  return s;
}

}  // namespace coverd::emu
