#pragma once
// Distance queries on a world: the arena walls and obstacle edges as segments. Immutable after
// construction, so thread-safe for readers. Used by the emulator's physics and IR model, and by
// anything else that needs the true geometry (sim truth, renderer).

#include <Eigen/Core>
#include <vector>

#include "config/world.hpp"
#include "emulator/segment_math.hpp"

namespace coverd::emu {

struct Segment {
  Eigen::Vector2d a;
  Eigen::Vector2d b;
};

class WorldGeometry {
 public:
  explicit WorldGeometry(const config::World& world);

  // Signed clearance of point p: the distance to the nearest wall or obstacle edge, negated when
  // p is inside an obstacle or outside the arena.
  double clearance(const Eigen::Vector2d& p) const;
  // True when a disc of radius r centred at c overlaps no obstacle and stays in the arena.
  bool disc_fits(const Eigen::Vector2d& c, double r) const { return clearance(c) >= r; }
  // Distance along the unit direction `dir` from `origin` to the first wall or obstacle edge,
  // or max_m when nothing is hit within max_m.
  double ray_distance(const Eigen::Vector2d& origin, const Eigen::Vector2d& dir,
                      double max_m) const;
  // True when p lies inside an obstacle polygon (on the boundary counts as inside).
  bool inside_obstacle(const Eigen::Vector2d& p) const;

  const std::vector<Segment>& segments() const { return segments_; }
  const config::World& world() const { return world_; }

 private:
  struct Box {  // an obstacle's bounding box and its edges in data_
    Eigen::Vector2d lo;
    Eigen::Vector2d hi;
    std::size_t first = 0;
    std::size_t count = 0;
  };

  config::World world_;
  std::vector<Segment> segments_;          // 4 walls first, then every obstacle edge
  std::vector<detail::SegmentData> data_;  // segments_ in query form, same order
  std::vector<Box> boxes_;                 // one per world_.obstacles[i]
};

}  // namespace coverd::emu
