// The planner's inspectable state. Subregions are derived from the grid on demand: runs of
// covered intervals in consecutive strips that continue one another one-to-one (the cells of a
// boustrophedon decomposition); a split or a merge starts a new subregion.
#include <algorithm>

#include "planner/planner.hpp"

namespace coverd::planner {

namespace {
struct Interval {
  int row, c0, c1;
  int region = -1;
};

std::vector<Interval> row_intervals(const StripGrid& g, int row) {
  std::vector<Interval> out;
  for (int c = 0; c < g.cols(); ++c) {
    if (g.state(row, c) != CellState::Covered) continue;
    int e = c;
    while (e + 1 < g.cols() && g.state(row, e + 1) == CellState::Covered) ++e;
    out.push_back({row, c, e});
    c = e;
  }
  return out;
}

bool overlaps(const Interval& a, const Interval& b) {
  return a.c0 <= b.c1 && b.c0 <= a.c1;
}

bool open_edge(const StripGrid& g, const Interval& iv) {
  for (int c = iv.c0 - 1; c <= iv.c1 + 1; ++c) {
    if (g.state(iv.row, c) == CellState::Unknown) return true;
    if (c < iv.c0 || c > iv.c1) continue;
    if (g.state(iv.row + 1, c) == CellState::Unknown) return true;
    if (g.state(iv.row - 1, c) == CellState::Unknown) return true;
  }
  return false;
}
}  // namespace

Snapshot Planner::snapshot() const {
  Snapshot s;
  s.mode = mode_;
  s.done = done_;
  s.x_m = x_;
  s.y_m = y_;
  s.theta_rad = th_;
  static constexpr const char* kNames[] = {"turn", "strip", "vertical", "goto", "back"};
  if (!queue_.empty()) s.action = kNames[static_cast<int>(queue_.front().kind)];
  s.landmarks = landmarks_;
  if (!grid_) return s;
  const StripGrid& g = *grid_;
  s.covered_cells = g.count(CellState::Covered);
  s.blocked_cells = g.count(CellState::Blocked);

  std::vector<Interval> prev;
  for (int r = 0; r < g.rows(); ++r) {
    std::vector<Interval> cur = row_intervals(g, r);
    for (Interval& iv : cur) {
      int links = 0;
      const Interval* below = nullptr;
      for (const Interval& p : prev)
        if (overlaps(p, iv)) {
          ++links;
          below = &p;
        }
      int below_links = 0;
      if (below)
        for (const Interval& q : cur) below_links += overlaps(*below, q) ? 1 : 0;
      if (links == 1 && below_links == 1) {
        iv.region = below->region;
        Subregion& sr = s.subregions[static_cast<std::size_t>(iv.region)];
        sr.last_row = r;
        sr.x_min_m = std::min(sr.x_min_m, g.col_x(iv.c0));
        sr.x_max_m = std::max(sr.x_max_m, g.col_x(iv.c1));
      } else {
        iv.region = static_cast<int>(s.subregions.size());
        s.subregions.push_back({r, r, g.col_x(iv.c0), g.col_x(iv.c1), SubregionState::Covered});
      }
      if (open_edge(g, iv))
        s.subregions[static_cast<std::size_t>(iv.region)].state = SubregionState::Unfinished;
    }
    prev = std::move(cur);
  }
  return s;
}

}  // namespace coverd::planner
