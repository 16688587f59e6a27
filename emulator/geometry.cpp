#include "emulator/geometry.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace coverd::emu {

namespace {

// Points closer than this to an edge count as on it (inside_obstacle's boundary rule).
constexpr double kOnEdge2_m2 = 1e-24;  // (1e-12 m)^2

}  // namespace

WorldGeometry::WorldGeometry(const config::World& world) : world_(world) {
  const double w = world_.width_m;
  const double h = world_.height_m;
  // The arena spans [0, width] x [0, height]; walls counter-clockwise from the origin.
  const Eigen::Vector2d c0(0.0, 0.0), c1(w, 0.0), c2(w, h), c3(0.0, h);
  segments_ = {{c0, c1}, {c1, c2}, {c2, c3}, {c3, c0}};
  for (const config::Polygon& poly : world_.obstacles) {
    const std::size_t n = poly.size();
    Box box{Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()),
            Eigen::Vector2d::Constant(-std::numeric_limits<double>::infinity()), segments_.size(),
            0};
    for (std::size_t i = 0; i < n; ++i) {
      box.lo = box.lo.cwiseMin(poly[i]);
      box.hi = box.hi.cwiseMax(poly[i]);
      // A two-vertex "polygon" is a single wall piece, not two coincident edges.
      if (n == 2 && i == 1) break;
      if (n >= 2) segments_.push_back({poly[i], poly[(i + 1) % n]});
    }
    box.count = segments_.size() - box.first;
    boxes_.push_back(box);
  }
  data_.reserve(segments_.size());
  for (const Segment& s : segments_) data_.push_back(detail::make_segment_data(s.a, s.b));
}

double WorldGeometry::clearance(const Eigen::Vector2d& p) const {
  double best2 = std::numeric_limits<double>::infinity();
  for (const detail::SegmentData& s : data_) best2 = std::min(best2, detail::distance2(p, s));
  const double d = std::sqrt(best2);
  const bool outside =
      p.x() < 0.0 || p.y() < 0.0 || p.x() > world_.width_m || p.y() > world_.height_m;
  return (outside || inside_obstacle(p)) ? -d : d;
}

double WorldGeometry::ray_distance(const Eigen::Vector2d& origin, const Eigen::Vector2d& dir,
                                   double max_m) const {
  double best = max_m;
  for (const detail::SegmentData& s : data_) best = std::min(best, detail::ray_hit(origin, dir, s));
  return best;
}

bool WorldGeometry::inside_obstacle(const Eigen::Vector2d& p) const {
  for (const Box& box : boxes_) {
    if (box.count == 0 || p.x() < box.lo.x() - 1e-12 || p.y() < box.lo.y() - 1e-12 ||
        p.x() > box.hi.x() + 1e-12 || p.y() > box.hi.y() + 1e-12)
      continue;
    bool in = false;
    // Crossing-number test over the closed edge loop; either orientation works. Boundary
    // points are caught first. A single edge (two vertices) has no interior.
    for (std::size_t i = box.first; i < box.first + box.count; ++i) {
      const detail::SegmentData& s = data_[i];
      if (detail::distance2(p, s) <= kOnEdge2_m2) return true;
      const double ay = s.a.y();
      const double by = ay + s.d.y();
      if ((ay > p.y()) != (by > p.y())) {
        const double x = s.a.x() + (p.y() - ay) * s.d.x() / s.d.y();
        if (p.x() < x) in = !in;
      }
    }
    if (in && box.count >= 3) return true;
  }
  return false;
}

}  // namespace coverd::emu
