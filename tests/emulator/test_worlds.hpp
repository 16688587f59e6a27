#pragma once
// Hand-built worlds and helpers shared by the emulator tests (no config loading).

#include <cmath>
#include <cstdint>
#include <numbers>

#include "config/world.hpp"
#include "emulator/sim_robot.hpp"
#include "khepera/codec.hpp"

namespace coverd::emu::test {

inline config::Polygon rect(double x, double y, double w, double h) {
  return {{x, y}, {x + w, y}, {x + w, y + h}, {x, y + h}};
}

// The 75 x 75 cm tray with the robot at (x, y, theta) and the given obstacles.
inline config::World tray(double x, double y, double theta_deg,
                          std::vector<config::Polygon> obstacles = {}) {
  config::World w;
  w.name = "test";
  w.width_m = 0.75;
  w.height_m = 0.75;
  w.obstacles = std::move(obstacles);
  w.start = {x, y, theta_deg};
  return w;
}

// Noise-free sensors and odometry, for exact checks.
inline EmulatorParams quiet() {
  EmulatorParams p;
  p.ir_noise = 0.0;
  p.odometry_noise = 0.0;
  return p;
}

inline double deg(double d) {
  return d * std::numbers::pi / 180.0;
}

// Dead reckoning from H deltas as khepera-protocol.md recommends (midpoint heading).
struct Odometry {
  explicit Odometry(const SimRobot& r)
      : x(r.pose().x_m), y(r.pose().y_m), theta(r.pose().theta_rad), last(r.counters()) {}
  void update(const SimRobot& r) {
    const auto now = r.counters();
    const double k = r.robot().mm_per_pulse / 1000.0;
    const double dl = khepera::counter_delta(last[0], now[0]) * k;
    const double dr = khepera::counter_delta(last[1], now[1]) * k;
    last = now;
    const double ds = 0.5 * (dl + dr);
    const double dth = (dr - dl) / r.robot().wheel_base_m;
    x += ds * std::cos(theta + 0.5 * dth);
    y += ds * std::sin(theta + 0.5 * dth);
    theta += dth;
  }
  double error(const SimRobot& r) const { return std::hypot(x - r.pose().x_m, y - r.pose().y_m); }
  double x, y, theta;
  std::array<std::int32_t, 2> last;
};

}  // namespace coverd::emu::test
