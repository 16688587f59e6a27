#include "metrics/coverage_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace coverd::metrics {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A closed interval of x on one row, in cell units (cell centres at integers).
struct Span {
  double lo = kInf;
  double hi = -kInf;
  bool empty() const { return !(lo <= hi); }
};

Span hull(Span a, Span b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  return {std::min(a.lo, b.lo), std::max(a.hi, b.hi)};
}

Span disc_span(const Eigen::Vector2d& c, double r, double y) {
  const double dy = y - c.y();
  const double h2 = r * r - dy * dy;
  if (h2 < 0.0) return {};
  const double h = std::sqrt(h2);
  return {c.x() - h, c.x() + h};
}

// The rectangle of a stadium from p to q (cell units), row by row: points whose projection
// on p -> q falls within the segment and whose distance from its line is at most r. Each
// condition bounds x - p.x to an interval linear in dy = y - p.y; the slopes are set up once.
class RectRows {
 public:
  RectRows(const Eigen::Vector2d& p, const Eigen::Vector2d& q, double r) : p_(p) {
    const Eigen::Vector2d v = q - p;
    const double len = v.norm();
    if (len == 0.0) return;
    const Eigen::Vector2d u = v / len;
    // along = t u.x + dy u.y in [0, len]; across = t u.y - dy u.x in [-r, r].
    along_ = band(u.x(), u.y(), 0.0, len);
    across_ = band(u.y(), -u.x(), -r, r);
    valid_ = true;
  }

  Span at(double y) const {
    if (!valid_) return {};
    const double dy = y - p_.y();
    const Span a = along_.at(dy, p_.x());
    const Span b = across_.at(dy, p_.x());
    const Span both{std::max(a.lo, b.lo), std::min(a.hi, b.hi)};
    return both.empty() ? Span{} : both;
  }

 private:
  // lo <= alpha t + beta dy <= hi.
  struct Band {
    bool flat = false;  // alpha == 0: all t or none, by dy
    double beta = 0.0, lo = 0.0, hi = 0.0;
    double slope = 0.0, t_lo = 0.0, t_hi = 0.0;  // t in [t_lo, t_hi] - slope dy
    Span at(double dy, double x0) const {
      if (flat) {
        const double v = beta * dy;
        return (v >= lo && v <= hi) ? Span{-kInf, kInf} : Span{};
      }
      const double shift = x0 - slope * dy;
      return {shift + t_lo, shift + t_hi};
    }
  };
  static Band band(double alpha, double beta, double lo, double hi) {
    Band b;
    b.beta = beta;
    b.lo = lo;
    b.hi = hi;
    if (std::abs(alpha) < 1e-12) {
      b.flat = true;
      return b;
    }
    b.slope = beta / alpha;
    b.t_lo = std::min(lo / alpha, hi / alpha);
    b.t_hi = std::max(lo / alpha, hi / alpha);
    return b;
  }

  Eigen::Vector2d p_;
  Band along_, across_;
  bool valid_ = false;
};

std::size_t count_nonzero(std::span<const std::uint8_t> mask) {
  return static_cast<std::size_t>(
      std::count_if(mask.begin(), mask.end(), [](auto m) { return m != 0; }));
}

}  // namespace

CoverageGrid::CoverageGrid(double width_m, double height_m, double cell_m) : cell_m_(cell_m) {
  if (!std::isfinite(width_m) || !std::isfinite(height_m) || !std::isfinite(cell_m) ||
      !(width_m > 0.0) || !(height_m > 0.0) || !(cell_m > 0.0))
    throw std::invalid_argument("CoverageGrid: width, height and cell size must be finite and > 0");
  // The tolerance keeps 0.75 / 0.001 at 750 cells despite rounding.
  const double c = std::ceil(width_m / cell_m - 1e-9);
  const double r = std::ceil(height_m / cell_m - 1e-9);
  if (c * r > 1e9) throw std::invalid_argument("CoverageGrid: more than 1e9 cells");
  cols_ = std::max(1, static_cast<int>(c));
  rows_ = std::max(1, static_cast<int>(r));
  states_.assign(static_cast<std::size_t>(cols_) * static_cast<std::size_t>(rows_),
                 CellState::free);
}

void CoverageGrid::set_blocked(std::span<const std::uint8_t> mask) {
  if (mask.size() != states_.size())
    throw std::invalid_argument("CoverageGrid::set_blocked: mask size differs from the grid");
  if (swept_) throw std::logic_error("CoverageGrid::set_blocked: after a sweep");
  for (std::size_t i = 0; i < mask.size(); ++i)
    states_[i] = mask[i] != 0 ? CellState::blocked : CellState::free;
  blocked_ = count_nonzero(mask);
}

void CoverageGrid::set_region(std::span<const std::uint8_t> mask) {
  if (mask.size() != states_.size())
    throw std::invalid_argument("CoverageGrid::set_region: mask size differs from the grid");
  region_.assign(mask.begin(), mask.end());
  region_count_ = count_nonzero(mask);
  covered_region_ = 0;
  for (std::size_t i = 0; i < mask.size(); ++i)
    if (mask[i] != 0 && (states_[i] == CellState::covered || states_[i] == CellState::repeated))
      ++covered_region_;
}

double CoverageGrid::repeated_share() const {
  return covered_ == 0 ? 0.0 : static_cast<double>(repeated_) / static_cast<double>(covered_);
}

void CoverageGrid::sweep_disc(const Eigen::Vector2d& from_m, const Eigen::Vector2d& to_m,
                              double radius_m) {
  if (!from_m.allFinite() || !to_m.allFinite() || !std::isfinite(radius_m) || radius_m < 0.0) {
    has_last_ = false;
    return;
  }
  swept_ = true;
  const bool continues = has_last_ && from_m == last_to_m_ && radius_m == last_radius_m_;
  last_to_m_ = to_m;
  last_radius_m_ = radius_m;
  has_last_ = true;

  const double s = 1.0 / cell_m_;
  const Eigen::Vector2d a = (from_m * s).array() - 0.5;
  const Eigen::Vector2d b = (to_m * s).array() - 0.5;
  const double r = radius_m * s;
  // The rectangle from a canonical end, so both directions mark the same cells.
  const bool a_first = a.x() < b.x() || (a.x() == b.x() && a.y() <= b.y());
  const RectRows rect(a_first ? a : b, a_first ? b : a, r);

  const double y_lo = std::max(0.0, std::ceil(std::min(a.y(), b.y()) - r));
  const double y_hi = std::min(rows_ - 1.0, std::floor(std::max(a.y(), b.y()) + r));
  for (double y = y_lo; y <= y_hi; y += 1.0) {
    const int row = static_cast<int>(y);
    const Span start = disc_span(a, r, y);
    const Span all = hull(hull(start, disc_span(b, r, y)), rect.at(y));
    if (all.empty()) continue;
    if (!continues || start.empty()) {
      enter(row, all.lo, all.hi);
    } else {
      // Cells under the disc at the start were touched by the previous sweep and never left.
      enter(row, all.lo, std::ceil(start.lo) - 1.0);
      enter(row, std::floor(start.hi) + 1.0, all.hi);
    }
  }
}

void CoverageGrid::enter(int row, double x_lo, double x_hi) {
  const double lo = std::max(0.0, std::ceil(x_lo));
  const double hi = std::min(cols_ - 1.0, std::floor(x_hi));
  if (!(lo <= hi)) return;
  const std::size_t first = index(static_cast<int>(lo), row);
  const std::size_t last = index(static_cast<int>(hi), row);
  for (std::size_t i = first; i <= last; ++i) {
    CellState& c = states_[i];
    if (c == CellState::free) {
      c = CellState::covered;
      ++covered_;
      if (!region_.empty() && region_[i] != 0) ++covered_region_;
    } else if (c == CellState::covered) {
      c = CellState::repeated;
      ++repeated_;
    }
  }
}

}  // namespace coverd::metrics
