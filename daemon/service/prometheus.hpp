#pragma once
// The Prometheus text exposition format (version 0.0.4), written by hand: families with
// # HELP and # TYPE, samples with escaped label values, histograms with cumulative buckets,
// _sum and _count. Pure; no I/O.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace coverd::daemon {

// A histogram of durations in seconds with fixed upper bounds. observe() is a few compares.
class Histogram {
 public:
  explicit Histogram(std::vector<double> upper_bounds);
  void observe(double value);
  const std::vector<double>& bounds() const { return bounds_; }
  // Non-cumulative: counts()[i] observations in (bounds[i-1], bounds[i]]; one more at the end
  // for those above the last bound.
  const std::vector<std::uint64_t>& counts() const { return counts_; }
  double sum() const { return sum_; }
  std::uint64_t count() const { return count_; }

 private:
  std::vector<double> bounds_;
  std::vector<std::uint64_t> counts_;
  double sum_ = 0.0;
  std::uint64_t count_ = 0;
};

using Labels = std::vector<std::pair<std::string_view, std::string>>;

class Exposition {
 public:
  // A family header; `type` is "gauge", "counter" or "histogram".
  void family(std::string_view name, std::string_view type, std::string_view help);
  void sample(std::string_view name, double value, const Labels& labels = {});
  // The family header and every sample of a histogram.
  void histogram(std::string_view name, std::string_view help, const Histogram& h);
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

// A number as the format writes it: +Inf, -Inf, NaN, integers without a fraction, else the
// shortest form that reads back to the same double.
std::string prometheus_number(double value);

}  // namespace coverd::daemon
