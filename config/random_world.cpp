#include "config/random_world.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace coverd::config {
namespace {

struct Box {
  double x0, y0, x1, y1;
};

double box_gap(const Box& a, const Box& b) {
  const double dx = std::max({0.0, a.x0 - b.x1, b.x0 - a.x1});
  const double dy = std::max({0.0, a.y0 - b.y1, b.y0 - a.y1});
  return std::hypot(dx, dy);
}

double point_gap(double x, double y, const Box& b) {
  return std::hypot(std::max({0.0, b.x0 - x, x - b.x1}), std::max({0.0, b.y0 - y, y - b.y1}));
}

// Uniform in [lo, hi) from the engine's raw 32 bits.
double uniform(std::mt19937& g, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(g()) / 4294967296.0);
}

}  // namespace

World random_tray(unsigned seed, const RandomTrayOptions& o) {
  World w;
  w.name = "generated-" + std::to_string(seed);
  w.width_m = w.height_m = o.side_m;
  w.start = {0.035, 0.035, 0.0};
  std::mt19937 g(seed);
  const int span = std::max(0, o.max_blocks - o.min_blocks) + 1;
  const int n = o.min_blocks + static_cast<int>(g() % static_cast<unsigned>(span));
  std::vector<Box> boxes;
  for (int attempt = 0; attempt < 10000 && static_cast<int>(boxes.size()) < n; ++attempt) {
    const double bw = uniform(g, o.min_block_m, o.max_block_m);
    const double bh = uniform(g, o.min_block_m, o.max_block_m);
    double x = uniform(g, o.spacing_m, o.side_m - o.spacing_m - bw);
    double y = uniform(g, o.spacing_m, o.side_m - o.spacing_m - bh);
    // No draw when no block goes against a wall, so that such layouts do not depend on it.
    if (o.wall_share > 0.0 && uniform(g, 0.0, 1.0) < o.wall_share) {
      switch (g() % 4U) {
        case 0:
          x = 0.0;
          break;
        case 1:
          x = o.side_m - bw;
          break;
        case 2:
          y = 0.0;
          break;
        default:
          y = o.side_m - bh;
          break;
      }
    }
    const Box b{x, y, x + bw, y + bh};
    if (point_gap(w.start.x_m, w.start.y_m, b) < o.start_clear_m) continue;
    if (std::any_of(boxes.begin(), boxes.end(),
                    [&](const Box& other) { return box_gap(b, other) < o.spacing_m; }))
      continue;
    boxes.push_back(b);
  }
  for (const Box& b : boxes)
    w.obstacles.push_back({{b.x0, b.y0}, {b.x1, b.y0}, {b.x1, b.y1}, {b.x0, b.y1}});
  return w;
}

}  // namespace coverd::config
