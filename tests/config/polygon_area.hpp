#pragma once
// The shoelace formula, for the world tests: positive for a counter-clockwise polygon.

#include <cstddef>

#include "config/world.hpp"

namespace coverd::config::test_geometry {

inline double signed_area(const Polygon& p) {
  double sum = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& a = p[i];
    const auto& b = p[(i + 1) % p.size()];
    sum += a.x() * b.y() - b.x() * a.y();
  }
  return sum / 2.0;
}

}  // namespace coverd::config::test_geometry
