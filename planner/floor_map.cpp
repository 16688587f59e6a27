#include "planner/floor_map.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace coverd::planner {

FloorMap::FloorMap(double x0_m, double y0_m, double cell_m, double half_extent_m,
                   double blocked_radius_m)
    : cell_(cell_m), blocked_radius_(blocked_radius_m) {
  if (!(cell_m > 0.0) || !(half_extent_m > cell_m) || !(blocked_radius_m >= 0.0))
    throw std::invalid_argument("FloorMap: cell, extent and radius must be positive");
  n_ = static_cast<int>(std::ceil(2.0 * half_extent_m / cell_m));
  x0_ = x0_m - n_ * cell_m / 2.0;
  y0_ = y0_m - n_ * cell_m / 2.0;
  cells_.assign(static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_), 0);
  const int k = static_cast<int>(std::ceil(blocked_radius_m / cell_m));
  for (int dj = -k; dj <= k; ++dj)
    for (int di = -k; di <= k; ++di)
      if (std::hypot(di, dj) * cell_m <= blocked_radius_m) blocked_stamp_.emplace_back(di, dj);
}

int FloorMap::col(double x_m) const {
  return static_cast<int>(std::floor((x_m - x0_) / cell_));
}

int FloorMap::row(double y_m) const {
  return static_cast<int>(std::floor((y_m - y0_) / cell_));
}

int FloorMap::cover_disc(double x_m, double y_m, double radius_m) {
  int added = 0;
  const int j0 = std::max(0, row(y_m - radius_m)), j1 = std::min(n_ - 1, row(y_m + radius_m));
  const double r2 = radius_m * radius_m;
  for (int j = j0; j <= j1; ++j) {
    const double dy = y_of(j) - y_m;
    const double half = std::sqrt(std::max(0.0, r2 - dy * dy));
    // Cells whose centre lies within the disc.
    const int i0 = std::max(0, static_cast<int>(std::ceil((x_m - half - x0_) / cell_ - 0.5)));
    const int i1 = std::min(n_ - 1, static_cast<int>(std::floor((x_m + half - x0_) / cell_ - 0.5)));
    std::uint8_t* row_cells = &cells_[index(0, j)];
    for (int i = i0; i <= i1; ++i) {
      added += (row_cells[i] & kCovered) ? 0 : 1;
      row_cells[i] |= kCovered;
      if (row_cells[i] & kObstacle) {
        row_cells[i] &= static_cast<std::uint8_t>(~kObstacle);
        cleared_.emplace_back(i, j);
      }
    }
  }
  if (!cleared_.empty()) rebuild_blocked_near();
  return added;
}

void FloorMap::rebuild_blocked_near() {
  // Obstacle cells the disc has swept were misplaced reflections: redo Blocked around them
  // from the obstacle cells that remain.
  const int k = static_cast<int>(blocked_stamp_.empty() ? 0 : std::ceil(blocked_radius_ / cell_));
  for (const auto& [ci, cj] : cleared_) {
    for (const auto& [di, dj] : blocked_stamp_) {
      const int i = ci + di, j = cj + dj;
      if (!inside(i, j)) continue;
      bool blocked = false;
      for (int dj2 = -k; dj2 <= k && !blocked; ++dj2)
        for (int di2 = -k; di2 <= k && !blocked; ++di2)
          if (has(i + di2, j + dj2, kObstacle) && inside(i + di2, j + dj2) &&
              std::hypot(di2, dj2) * cell_ <= blocked_radius_)
            blocked = true;
      auto& c = cells_[index(i, j)];
      c = blocked ? (c | kBlocked) : (c & static_cast<std::uint8_t>(~kBlocked));
    }
  }
  cleared_.clear();
}

void FloorMap::mark_visited(double x_m, double y_m) {
  const int i = col(x_m), j = row(y_m);
  if (inside(i, j)) cells_[index(i, j)] |= kVisited;
}

void FloorMap::forget_visited(double x_m, double y_m, double radius_m) {
  for (int j = row(y_m - radius_m); j <= row(y_m + radius_m); ++j)
    for (int i = col(x_m - radius_m); i <= col(x_m + radius_m); ++i)
      if (inside(i, j) && std::hypot(x_of(i) - x_m, y_of(j) - y_m) <= radius_m)
        cells_[index(i, j)] &= static_cast<std::uint8_t>(~kVisited);
}

void FloorMap::mark_obstacle(double x_m, double y_m) {
  const int i = col(x_m), j = row(y_m);
  if (!inside(i, j) || (cells_[index(i, j)] & kObstacle)) return;
  cells_[index(i, j)] |= kObstacle;
  for (const auto& [di, dj] : blocked_stamp_)
    if (inside(i + di, j + dj)) cells_[index(i + di, j + dj)] |= kBlocked;
}

void FloorMap::mark_seen(double x0_m, double y0_m, double x1_m, double y1_m) {
  const double len = std::hypot(x1_m - x0_m, y1_m - y0_m);
  const int steps = static_cast<int>(std::ceil(len / (cell_ * 0.7)));
  for (int s = 0; s <= steps; ++s) {
    const double f = steps == 0 ? 0.0 : static_cast<double>(s) / steps;
    const int i = col(x0_m + f * (x1_m - x0_m)), j = row(y0_m + f * (y1_m - y0_m));
    if (inside(i, j)) cells_[index(i, j)] |= kSeen;
  }
}

int FloorMap::open_runs(int across0, int across1, int from, int to, bool along_y, int swept) const {
  // Open cells of each line (a column when along_y, else a row) from `from` towards `to`,
  // up to its first obstacle cell; with swept >= 0, only lines covered at that index.
  const int step = to >= from ? 1 : -1;
  int n = 0;
  for (int c = across0; c <= across1; ++c) {
    if (swept >= 0 && !has(along_y ? c : swept, along_y ? swept : c, kCovered)) continue;
    for (int k = from;; k += step) {
      const int i = along_y ? c : k, j = along_y ? k : c;
      if (has(i, j, kObstacle)) break;
      if (open_floor(i, j)) ++n;
      if (k == to) break;
    }
  }
  return n;
}

int FloorMap::open_beyond(double x0_m, double x1_m, double y_from_m, double y_to_m,
                          std::optional<double> swept_y_m) const {
  const int i0 = std::max(0, col(std::min(x0_m, x1_m))),
            i1 = std::min(n_ - 1, col(std::max(x0_m, x1_m)));
  const int swept = swept_y_m ? std::clamp(row(*swept_y_m), 0, n_ - 1) : -1;
  return open_runs(i0, i1, row(y_from_m), row(y_to_m), true, swept);
}

int FloorMap::open_beyond_x(double x_from_m, double x_to_m, double y0_m, double y1_m) const {
  const int j0 = std::max(0, row(std::min(y0_m, y1_m))),
            j1 = std::min(n_ - 1, row(std::max(y0_m, y1_m)));
  return open_runs(j0, j1, col(x_from_m), col(x_to_m), false);
}

std::optional<double> FloorMap::first_open_row(double x0_m, double x1_m, double y_from_m,
                                               double y_to_m, int min_cells) const {
  const int i0 = std::max(0, col(std::min(x0_m, x1_m))),
            i1 = std::min(n_ - 1, col(std::max(x0_m, x1_m)));
  const int from = row(y_from_m), to = row(y_to_m), step = to >= from ? 1 : -1;
  std::vector<bool> closed(static_cast<std::size_t>(std::max(0, i1 - i0 + 1)), false);
  for (int j = from;; j += step) {
    int n = 0;
    for (int i = i0; i <= i1; ++i) {
      const auto c = static_cast<std::size_t>(i - i0);
      if (closed[c]) continue;
      if (has(i, j, kObstacle)) {
        closed[c] = true;
      } else if (open_floor(i, j)) {
        ++n;
      }
    }
    if (n >= min_cells) return y_of(j);
    if (j == to) return std::nullopt;
  }
}

int FloorMap::gain_at(double x_m, double y_m, double radius_m) const {
  const int j0 = std::max(0, row(y_m - radius_m)), j1 = std::min(n_ - 1, row(y_m + radius_m));
  const double r2 = radius_m * radius_m;
  int n = 0;
  for (int j = j0; j <= j1; ++j) {
    const double dy = y_of(j) - y_m;
    const double half = std::sqrt(std::max(0.0, r2 - dy * dy));
    const int i0 = std::max(0, static_cast<int>(std::ceil((x_m - half - x0_) / cell_ - 0.5)));
    const int i1 = std::min(n_ - 1, static_cast<int>(std::floor((x_m + half - x0_) / cell_ - 0.5)));
    const std::uint8_t* row_cells = &cells_[index(0, j)];
    for (int i = i0; i <= i1; ++i)
      if ((row_cells[i] & (kCovered | kObstacle | kAbandoned)) == 0 && (row_cells[i] & kSeen)) ++n;
  }
  return n;
}

bool FloorMap::obstacle_within(double x_m, double y_m, double radius_m, double max_dx_m) const {
  return any_obstacle_within(x_m, y_m, radius_m,
                             [max_dx_m](double dx, double) { return std::abs(dx) <= max_dx_m; });
}

int FloorMap::count(std::uint8_t flag) const {
  return static_cast<int>(std::count_if(cells_.begin(), cells_.end(),
                                        [flag](std::uint8_t c) { return (c & flag) != 0; }));
}

}  // namespace coverd::planner
