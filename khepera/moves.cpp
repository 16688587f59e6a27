#include "khepera/moves.hpp"

#include <cmath>
#include <numbers>

namespace coverd::khepera {
namespace {

// One cycle: read the encoders (and IR), update odometry. Returns an error or the stop verdict.
asio::awaitable<std::error_code> sense(Driver& driver, Odometry& odometry,
                                       const MoveOptions& options, bool& stop) {
  auto enc = co_await driver.read_encoders();
  if (!enc) co_return enc.error;
  odometry.update(enc.value.counts, enc.value.discontinuity);
  std::array<int, 8> ir{};
  const std::array<int, 8>* ir_ptr = nullptr;
  if (options.read_ir) {
    auto prox = co_await driver.read_proximity();
    if (!prox) co_return prox.error;
    ir = prox.value;
    ir_ptr = &ir;
  }
  if (options.on_cycle) options.on_cycle(odometry, ir_ptr);
  stop = options.stop_when && options.stop_when(odometry, ir_ptr);
  co_return std::error_code{};
}

// Wheel speed (units) that still lets the robot stop within `remaining_m`.
int profile_units(double remaining_m, const MoveOptions& options) {
  const double v = std::sqrt(2.0 * options.decel_m_s2 * std::max(remaining_m, 0.0));
  const int units = static_cast<int>(std::lround(v / options.speed_unit_m_s));
  return std::clamp(units, 1, options.speed_units);
}

asio::awaitable<std::error_code> stop_and_settle(Driver& driver, Odometry& odometry,
                                                 const MoveOptions& options) {
  if (auto ec = co_await driver.set_speed(0, 0)) co_return ec;
  // Keep integrating until the wheels are still, so the odometry holds the whole move.
  std::array<std::int32_t, 2> last{};
  int still = 0;
  for (int i = 0; i < 500 && still < 3; ++i) {
    auto enc = co_await driver.read_encoders();
    if (!enc) co_return enc.error;
    odometry.update(enc.value.counts, enc.value.discontinuity);
    still = enc.value.counts == last ? still + 1 : 0;
    last = enc.value.counts;
    if (options.on_cycle) options.on_cycle(odometry, nullptr);
  }
  co_return std::error_code{};
}

}  // namespace

asio::awaitable<std::error_code> drive_straight(Driver& driver, Odometry& odometry,
                                                double distance_m, const MoveOptions& options) {
  const Eigen::Vector2d start = odometry.pose().position_m;
  const double sign = distance_m < 0 ? -1.0 : 1.0;
  std::error_code ec;
  double done = 0.0;
  for (;;) {
    bool stop = false;
    if ((ec = co_await sense(driver, odometry, options, stop))) break;
    const double step = (odometry.pose().position_m - start).norm() - done;
    done += step;
    // The robot goes on for about one more cycle (the next command's round trip) before a
    // speed or a stop reaches it: the move counts that cycle's travel as done already.
    const double remaining = std::abs(distance_m) - done - std::max(step, 0.0);
    if (stop || remaining <= 0.0) break;
    const int units = static_cast<int>(sign) * profile_units(remaining, options);
    if ((ec = co_await driver.set_speed(units, units))) break;
  }
  const auto stop_ec = co_await stop_and_settle(driver, odometry, options);
  co_return ec ? ec : stop_ec;
}

asio::awaitable<std::error_code> turn_in_place(Driver& driver, Odometry& odometry, double angle_rad,
                                               const MoveOptions& options) {
  const double sign = angle_rad < 0 ? -1.0 : 1.0;
  double turned = 0.0;  // towards angle_rad
  double last_theta = odometry.pose().theta_rad;
  std::error_code ec;
  for (;;) {
    bool stop = false;
    if ((ec = co_await sense(driver, odometry, options, stop))) break;
    const double step =
        sign * std::remainder(odometry.pose().theta_rad - last_theta, 2.0 * std::numbers::pi);
    turned += step;
    last_theta = odometry.pose().theta_rad;
    // As in drive_straight: one more cycle's turn is on its way before a command arrives.
    const double remaining_arc =
        (std::abs(angle_rad) - turned - std::max(step, 0.0)) * options.wheel_base_m / 2;
    if (stop || remaining_arc <= 0.0) break;
    const int units = static_cast<int>(sign) * profile_units(remaining_arc, options);
    if ((ec = co_await driver.set_speed(-units, units))) break;
  }
  const auto stop_ec = co_await stop_and_settle(driver, odometry, options);
  co_return ec ? ec : stop_ec;
}

}  // namespace coverd::khepera
