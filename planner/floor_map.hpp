#pragma once
// The planner's memory of the floor, in its own (corrected odometry) frame: a square grid of
// small cells around the start, each with what the robot's own sensing says of it. Built from
// the estimated pose and the IR readings only; the planner never sees the world.
//
//   Covered   the robot's disc has swept it (the estimated pose, a little inside the true disc)
//   Seen      an IR beam crossed it without a reflection: free floor
//   Obstacle  an IR beam was reflected there (until the robot's own disc sweeps it: then the
//             reflection was misplaced)
//   Visited   the robot's centre passed over it
// and, in the robot's configuration space, Blocked: a cell where the robot's centre cannot be
// (an obstacle cell lies within one radius and a margin). Plain value type, thread-bound.

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

namespace coverd::planner {

class FloorMap {
 public:
  static constexpr std::uint8_t kCovered = 1, kSeen = 2, kObstacle = 4, kBlocked = 8,
                                kAbandoned = 16, kVisited = 32;

  // Cells of cell_m spanning +-half_extent_m around (x0, y0). Throws std::invalid_argument on
  // non-positive sizes. blocked_radius_m: how far from an obstacle cell the centre cannot be.
  FloorMap(double x0_m, double y0_m, double cell_m, double half_extent_m, double blocked_radius_m);

  int size() const { return n_; }
  double cell() const { return cell_; }
  bool inside(int i, int j) const { return i >= 0 && j >= 0 && i < n_ && j < n_; }
  int col(double x_m) const;
  int row(double y_m) const;
  double x_of(int i) const { return x0_ + (i + 0.5) * cell_; }
  double y_of(int j) const { return y0_ + (j + 0.5) * cell_; }
  // Flags of a cell; outside the map everything is Obstacle and Blocked.
  std::uint8_t at(int i, int j) const {
    return inside(i, j) ? cells_[index(i, j)] : std::uint8_t(kObstacle | kBlocked);
  }
  bool has(int i, int j, std::uint8_t flag) const { return (at(i, j) & flag) != 0; }

  // Marks the cells whose centre lies within the disc; returns how many were new.
  int cover_disc(double x_m, double y_m, double radius_m);
  void mark_obstacle(double x_m, double y_m);
  void mark_visited(double x_m, double y_m);
  // Clears Visited within radius_m of (x, y).
  void forget_visited(double x_m, double y_m, double radius_m);
  // An IR beam from (x0, y0) that crossed free floor up to (x1, y1).
  void mark_seen(double x0_m, double y0_m, double x1_m, double y1_m);
  void abandon(int i, int j) {
    if (inside(i, j)) cells_[index(i, j)] |= kAbandoned;
  }

  // Floor still worth sweeping: not covered, not an obstacle, not given up.
  bool open_floor(int i, int j) const {
    return (at(i, j) & (kCovered | kObstacle | kAbandoned)) == 0;
  }
  // Open floor cells of the columns between x0 and x1, counted from y_from towards y_to and
  // stopping in each column at the first obstacle cell (what lies behind it is not floor to
  // count on). Unknown cells count: they may be floor.
  // With swept_y_m, only the columns whose cell at that y is covered count.
  int open_beyond(double x0_m, double x1_m, double y_from_m, double y_to_m,
                  std::optional<double> swept_y_m = std::nullopt) const;
  // The same along rows: open floor cells of the rows between y0 and y1, counted from x_from
  // towards x_to, stopping in each row at the first obstacle cell.
  int open_beyond_x(double x_from_m, double x_to_m, double y0_m, double y1_m) const;
  // The first row from y_from towards y_to (the y of its centre) holding at least min_cells
  // open floor cells among the columns between x0 and x1, a column counting up to its first
  // obstacle cell; nullopt if no row does.
  std::optional<double> first_open_row(double x0_m, double x1_m, double y_from_m, double y_to_m,
                                       int min_cells) const;
  // Open, seen floor cells within radius_m of (x, y): what a disc there would add.
  int gain_at(double x_m, double y_m, double radius_m) const;
  // An obstacle cell within radius_m of (x, y), and at most max_dx_m from it in x.
  bool obstacle_within(double x_m, double y_m, double radius_m, double max_dx_m = 1e9) const;
  // An obstacle cell within radius_m of (x, y) whose offset (dx, dy) from there satisfies
  // pred(dx, dy).
  template <class Pred>
  bool any_obstacle_within(double x_m, double y_m, double radius_m, Pred pred) const {
    for (int j = row(y_m - radius_m); j <= row(y_m + radius_m); ++j)
      for (int i = col(x_m - radius_m); i <= col(x_m + radius_m); ++i) {
        if (!inside(i, j) || !has(i, j, kObstacle)) continue;
        const double dx = x_of(i) - x_m, dy = y_of(j) - y_m;
        if (dx * dx + dy * dy <= radius_m * radius_m && pred(dx, dy)) return true;
      }
    return false;
  }
  int count(std::uint8_t flag) const;

 private:
  std::size_t index(int i, int j) const {
    return static_cast<std::size_t>(j) * static_cast<std::size_t>(n_) + static_cast<std::size_t>(i);
  }
  double x0_, y0_, cell_;
  int n_;
  double blocked_radius_;
  std::vector<std::pair<int, int>> blocked_stamp_;  // cell offsets within blocked_radius
  std::vector<std::uint8_t> cells_;
  std::vector<std::pair<int, int>> cleared_;  // obstacle cells swept in this call
  void rebuild_blocked_near();
  int open_runs(int across0, int across1, int from, int to, bool along_y, int swept = -1) const;
};

}  // namespace coverd::planner
