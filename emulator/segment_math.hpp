#pragma once
// Point/segment and ray/segment primitives shared by WorldGeometry and the IR model. Internal to
// the emulator. Segments are stored as origin + direction with the inverse squared length
// precomputed, so the hot loops (clearance per physics sub-step, 40 rays per N reply) do no
// divisions beyond the one per ray hit.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

namespace coverd::emu::detail {

inline double cross(const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
  return u.x() * v.y() - u.y() * v.x();
}

struct SegmentData {
  Eigen::Vector2d a;  // first end
  Eigen::Vector2d d;  // second end minus first end
  double inv_len2;    // 1 / |d|^2, or 0 for a degenerate (point) segment
  double len;         // |d|
};

inline SegmentData make_segment_data(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d d = b - a;
  const double len2 = d.squaredNorm();
  return {a, d, len2 > 0.0 ? 1.0 / len2 : 0.0, std::sqrt(len2)};
}

inline double distance2(const Eigen::Vector2d& p, const SegmentData& s) {
  const Eigen::Vector2d ap = p - s.a;
  const double t = std::clamp(ap.dot(s.d) * s.inv_len2, 0.0, 1.0);
  return (ap - t * s.d).squaredNorm();
}

// Distance along the unit vector u from o to segment s, or +infinity when the ray misses it.
// A ray lying along the segment hits at its nearer end (0 when o is on the segment).
inline double ray_hit(const Eigen::Vector2d& o, const Eigen::Vector2d& u, const SegmentData& s) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const Eigen::Vector2d ao = s.a - o;
  const double denom = cross(u, s.d);
  if (std::abs(denom) > 1e-12 * s.len) {
    const double t = cross(ao, s.d) / denom;
    const double f = cross(ao, u) / denom;
    return (t >= 0.0 && f >= 0.0 && f <= 1.0) ? t : kInf;
  }
  // Parallel: a hit only when collinear (within a nanometre).
  if (std::abs(cross(ao, u)) > 1e-9) return kInf;
  const double ta = ao.dot(u);
  const double tb = (ao + s.d).dot(u);
  if (ta < 0.0 && tb < 0.0) return kInf;
  if ((ta <= 0.0) != (tb <= 0.0) || ta == 0.0 || tb == 0.0) return 0.0;
  return std::min(ta, tb);
}

}  // namespace coverd::emu::detail
