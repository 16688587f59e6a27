#include "metrics/reachable.hpp"

#include <limits>
#include <stdexcept>

namespace coverd::metrics {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A disc touching a wall (clearance == radius, both round numbers) is in configuration space
// despite rounding.
constexpr double kTie_m = 1e-9;

// Lower envelope of the parabolas (x - q)^2 + f(q) over finite f (Felzenszwalb and
// Huttenlocher, "Distance transforms of sampled functions", 2012), in place on n samples
// `stride` apart; `f` is a scratch copy, v and z the envelope.
struct Envelope {
  std::vector<double> f;
  std::vector<int> v;
  std::vector<double> z;
  explicit Envelope(int n) : f(n), v(n), z(n + 1) {}

  void run(double* data, int n, std::size_t stride) {
    for (int q = 0; q < n; ++q) f[q] = data[q * stride];
    int k = -1;
    for (int q = 0; q < n; ++q) {
      if (f[q] == kInf) continue;
      double s = -kInf;
      while (k >= 0) {
        const int p = v[k];
        s = ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p));
        if (s > z[k]) break;
        --k;
      }
      ++k;
      v[k] = q;
      z[k] = k == 0 ? -kInf : s;
      z[k + 1] = kInf;
    }
    if (k < 0) return;  // all infinite: data is already
    k = 0;
    for (int q = 0; q < n; ++q) {
      while (z[k + 1] < q) ++k;
      const double d = q - v[k];
      data[q * stride] = d * d + f[v[k]];
    }
  }
};

// The 8-connected configuration-space piece around the start, written into `power` as
// -(c_q / cell)^2 (every other cell stays infinite).
void fill_component(const ClearanceRaster& g, double radius_m, int col, int row,
                    std::vector<double>& power) {
  const auto at = [&](int c, int r) { return static_cast<std::size_t>(r) * g.cols + c; };
  const double inv_cell = 1.0 / g.cell_m;
  std::vector<std::size_t> stack;
  const auto visit = [&](int c, int r) {
    if (c < 0 || r < 0 || c >= g.cols || r >= g.rows) return;
    const std::size_t i = at(c, r);
    if (power[i] != kInf || g.clearance_m[i] < radius_m - kTie_m) return;
    const double cl = g.clearance_m[i] * inv_cell;
    power[i] = -cl * cl;
    stack.push_back(i);
  };
  for (int dr = -1; dr <= 1 && stack.empty(); ++dr)
    for (int dc = -1; dc <= 1 && stack.empty(); ++dc) visit(col + dc, row + dr);
  while (!stack.empty()) {
    const std::size_t i = stack.back();
    stack.pop_back();
    const int c = static_cast<int>(i % g.cols);
    const int r = static_cast<int>(i / g.cols);
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) visit(c + dc, r + dr);
  }
}

}  // namespace

std::vector<std::uint8_t> reachable_cells(const ClearanceRaster& g, double radius_m, int start_col,
                                          int start_row) {
  if (g.cols <= 0 || g.rows <= 0 || !(g.cell_m > 0.0) ||
      g.clearance_m.size() != static_cast<std::size_t>(g.cols) * g.rows)
    throw std::invalid_argument("reachable_cells: clearance raster does not match its size");
  // In cell units: the power distance min_q |p - q|^2 - c_q^2; reachable where it is <= 0.
  const std::size_t n = g.clearance_m.size();
  std::vector<double> power(n, kInf);
  fill_component(g, radius_m, start_col, start_row, power);
  Envelope envelope(std::max(g.cols, g.rows));
  const auto stride = static_cast<std::size_t>(g.cols);
  for (int c = 0; c < g.cols; ++c) envelope.run(&power[c], g.rows, stride);
  for (int r = 0; r < g.rows; ++r) envelope.run(&power[r * stride], g.cols, 1);

  std::vector<std::uint8_t> out(n, 0);
  for (std::size_t i = 0; i < n; ++i) out[i] = (g.clearance_m[i] > 0.0 && power[i] <= 0.0) ? 1 : 0;
  return out;
}

}  // namespace coverd::metrics
