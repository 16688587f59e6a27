#include "emulator/ir_model.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace coverd::emu {

namespace {

// Reading against a white wall at d mm for the Khepera I's 50 mm range (scaled linearly to
// another configured range). Shaped after the published figures: saturated near contact, about
// 500 at 11-12 mm, about 100 at 27 mm, nothing left at 50 mm (khepera-protocol.md section 4:
// Webots 1023 -> 0 over 5 cm, KiKS ~50 mm range, the K-II white-paper curve's shape).
constexpr std::array<double, 15> kKnotMm{0, 2, 4, 6, 8, 10, 12, 15, 20, 25, 30, 35, 40, 45, 50};
constexpr std::array<double, 15> kKnotValue{1023, 1005, 950, 860, 740, 600, 490, 360,
                                            220,  135,  80,  42,  18,  5,   0};
constexpr double kKnotRangeMm = 50.0;

// Monotone cubic (Fritsch-Carlson) through the knots, flat at both ends: smooth, and never
// rising with distance.
double knot_curve(double mm) {
  constexpr std::size_t n = kKnotMm.size();
  if (mm <= kKnotMm.front()) return kKnotValue.front();
  if (mm >= kKnotMm.back()) return kKnotValue.back();
  std::array<double, n - 1> delta{};
  for (std::size_t i = 0; i + 1 < n; ++i)
    delta[i] = (kKnotValue[i + 1] - kKnotValue[i]) / (kKnotMm[i + 1] - kKnotMm[i]);
  std::array<double, n> m{};  // end slopes stay 0
  for (std::size_t i = 1; i + 1 < n; ++i) {
    if (delta[i - 1] * delta[i] <= 0.0) continue;
    const double h0 = kKnotMm[i] - kKnotMm[i - 1];
    const double h1 = kKnotMm[i + 1] - kKnotMm[i];
    const double w1 = 2.0 * h1 + h0;
    const double w2 = h1 + 2.0 * h0;
    m[i] = (w1 + w2) / (w1 / delta[i - 1] + w2 / delta[i]);
  }
  std::size_t i = 0;
  while (mm > kKnotMm[i + 1]) ++i;
  const double h = kKnotMm[i + 1] - kKnotMm[i];
  const double t = (mm - kKnotMm[i]) / h;
  const double t2 = t * t;
  const double t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * kKnotValue[i] + (t3 - 2 * t2 + t) * h * m[i] +
         (-2 * t3 + 3 * t2) * kKnotValue[i + 1] + (t3 - t2) * h * m[i + 1];
}

}  // namespace

IrModel::IrModel(const WorldGeometry& geometry, const config::RobotParams& robot, double range_m,
                 double half_angle_deg, int rays)
    : range_m_(range_m > 0.0 ? range_m : 0.05) {
  for (const Segment& s : geometry.segments())
    segments_.push_back(detail::make_segment_data(s.a, s.b));
  near_.reserve(segments_.size());

  const std::size_t n = static_cast<std::size_t>(std::max(1, rays));
  const double half = std::abs(half_angle_deg) * std::numbers::pi / 180.0;
  weights_.resize(n);
  rays_.resize(8 * n);
  double total = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double frac = n == 1 ? 0.0 : -1.0 + 2.0 * static_cast<double>(k) / (n - 1);
    // Cosine-like beam: the edge rays count half as much as the centre ray.
    weights_[k] = std::cos(frac * std::numbers::pi / 3.0);
    total += weights_[k];
  }
  for (double& w : weights_) w /= total;

  for (std::size_t i = 0; i < 8; ++i) {
    const config::IrSensorPose& s = robot.ir_sensors[i];
    origins_[i] = Eigen::Vector2d(s.x_m, s.y_m);
    reach_m_ = std::max(reach_m_, origins_[i].norm());
    const double base = s.theta_deg * std::numbers::pi / 180.0;
    for (std::size_t k = 0; k < n; ++k) {
      const double frac = n == 1 ? 0.0 : -1.0 + 2.0 * static_cast<double>(k) / (n - 1);
      const double a = base + frac * half;
      rays_[i * n + k] = Eigen::Vector2d(std::cos(a), std::sin(a));
    }
  }

  const double scale = kKnotRangeMm / (range_m_ * 1000.0);  // configured mm -> curve mm
  for (std::size_t i = 0; i <= kLutSize; ++i) {
    const double d_mm = range_m_ * 1000.0 * static_cast<double>(i) / kLutSize;
    lut_[i] = knot_curve(d_mm * scale);
  }
}

double IrModel::response(double d_m) const {
  if (!(d_m < range_m_)) return 0.0;
  const double x = std::max(0.0, d_m) / range_m_ * kLutSize;
  const std::size_t i = static_cast<std::size_t>(x);
  const double f = x - static_cast<double>(i);
  return lut_[i] + f * (lut_[i + 1] - lut_[i]);
}

std::array<double, 8> IrModel::readings(double x_m, double y_m, double theta_rad) {
  const Eigen::Vector2d c(x_m, y_m);
  // A ray starts within reach_m_ of the centre and is at most range_m_ long, so farther
  // segments cannot be hit.
  const double reach = reach_m_ + range_m_ + 1e-9;
  near_.clear();
  for (std::size_t j = 0; j < segments_.size(); ++j)
    if (detail::distance2(c, segments_[j]) <= reach * reach) near_.push_back(j);

  const double cs = std::cos(theta_rad);
  const double sn = std::sin(theta_rad);
  const auto rotate = [cs, sn](const Eigen::Vector2d& v) {
    return Eigen::Vector2d(cs * v.x() - sn * v.y(), sn * v.x() + cs * v.y());
  };
  const std::size_t n = weights_.size();
  std::array<double, 8> out{};
  for (std::size_t i = 0; i < 8; ++i) {
    const Eigen::Vector2d o = c + rotate(origins_[i]);
    double sum = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Vector2d u = rotate(rays_[i * n + k]);
      double d = range_m_;
      for (const std::size_t j : near_) d = std::min(d, detail::ray_hit(o, u, segments_[j]));
      sum += weights_[k] * response(d);
    }
    out[i] = sum;
  }
  return out;
}

}  // namespace coverd::emu
