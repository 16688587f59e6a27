// The planner's motion primitives: sensing the free distance ahead and beside, and the
// controllers of the four action kinds. Decisions live in planner.cpp.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "planner/planner.hpp"

namespace coverd::planner {

namespace {
constexpr double kPi = std::numbers::pi;
constexpr double kNone = 1e9;
double wrap(double a) {
  return std::remainder(a, 2.0 * kPi);
}
double deg(double d) {
  return d * kPi / 180.0;
}
}  // namespace

double Planner::ir_distance(int sensor) const {
  const double v = in_.ir[static_cast<std::size_t>(sensor)];
  if (v < p_.ir_floor) return kNone;
  const auto& mm = p_.ir_knot_mm;
  const auto& val = p_.ir_knot_value;
  if (v >= val.front()) return 0.0;
  for (std::size_t i = 0; i + 1 < val.size(); ++i) {
    if (v >= val[i + 1]) {
      const double f = (val[i] - v) / (val[i] - val[i + 1]);
      return (mm[i] + f * (mm[i + 1] - mm[i])) / 1000.0;
    }
  }
  return mm.back() / 1000.0;
}

double Planner::gap_ahead() const {
  const double r = p_.radius_m;
  double gap = kNone;
  for (int i = 1; i <= 4; ++i) {
    const double d = ir_distance(i);
    if (d >= kNone) continue;
    const IrSensorPose& s = p_.ir_sensors[static_cast<std::size_t>(i)];
    const double px = s.x_m + d * std::cos(deg(s.theta_deg));
    const double py = s.y_m + d * std::sin(deg(s.theta_deg));
    // In a rectilinear tray a surface inside the swept band faces the motion: take it as
    // spanning the band, which also catches a corner the beam only sees beside it.
    if (px <= 0.0 || std::abs(py) > r - 0.0005) continue;
    gap = std::min(gap, px - r);
  }
  return gap;
}

double Planner::side_clearance(int sign) const {
  // Valid along a strip: sensor 0 looks left, so towards +y when heading +x.
  const bool heading_plus_x = std::cos(th_) > 0.0;
  const int sensor = (sign > 0) == heading_plus_x ? 0 : 5;
  const double d = ir_distance(sensor);
  if (d >= kNone) return kNone;
  return std::abs(p_.ir_sensors[static_cast<std::size_t>(sensor)].y_m) + d;
}

double Planner::gap_behind() const {
  double gap = kNone;
  for (int i = 6; i <= 7; ++i) {
    const double d = ir_distance(i);
    if (d >= kNone) continue;
    const IrSensorPose& s = p_.ir_sensors[static_cast<std::size_t>(i)];
    const double r = p_.radius_m;
    gap = std::min(gap, std::abs(s.x_m) + d - std::sqrt(std::max(0.0, r * r - s.y_m * s.y_m)));
  }
  return gap;
}

double Planner::wall_push() const {
  // Steer away from a wall beside that is closer than the keep distance (radians to add).
  const double keep = p_.keep_gap_m;
  const auto clearance = [this](int sensor) {
    const double d = ir_distance(sensor);
    return d >= kNone
               ? kNone
               : std::abs(p_.ir_sensors[static_cast<std::size_t>(sensor)].y_m) + d - p_.radius_m;
  };
  const double left = std::max(0.0, keep - clearance(0));
  const double right = std::max(0.0, keep - clearance(5));
  return std::clamp(40.0 * (right - left), -0.15, 0.15);
}

WheelSpeeds Planner::drive(double v_m_s, double omega) {
  // Sigma-delta over the integer units, so small steering corrections average out right.
  const double half = omega * p_.wheel_base_m / 2.0;
  const auto units = [this](double m_s, double& residual) {
    const double u = m_s / p_.speed_unit_m_s + residual;
    const long out = std::clamp(std::lround(u), -127L, 127L);
    residual = std::clamp(u - static_cast<double>(out), -1.0, 1.0);
    return static_cast<int>(out);
  };
  if (v_m_s == 0.0 && omega == 0.0) residual_l_ = residual_r_ = 0.0;
  return {units(v_m_s - half, residual_l_), units(v_m_s + half, residual_r_)};
}

WheelSpeeds Planner::run(Action& a) {
  const double a_max = p_.decel_m_s2;
  const double cruise = p_.cruise_units * p_.speed_unit_m_s;
  const auto rotate = [this](double err) {
    const double max_w = p_.turn_units * p_.speed_unit_m_s * 2.0 / p_.wheel_base_m;
    if (std::abs(err) < 0.02) {  // pivot on one wheel: finer steps
      const int u = err > 0 ? 1 : -1;
      return err > 0 ? WheelSpeeds{0, u} : WheelSpeeds{-u, 0};
    }
    return drive(0.0, std::clamp(3.0 * err, -max_w, max_w));
  };
  const auto brake = [a_max](double dist) { return std::sqrt(2.0 * a_max * std::max(0.0, dist)); };

  switch (a.kind) {
    case Kind::Turn: {
      const double e = wrap(a.heading - th_);
      if (std::abs(e) < 0.004) {
        if (++settle_ >= 3) {  // let the wheels stop, so the next action starts straight
          settle_ = 0;
          outcome_ = Outcome::Reached;
        }
        return {};
      }
      settle_ = 0;
      return rotate(e);
    }
    case Kind::Strip:
    case Kind::Vertical: {
      const bool strip = a.kind == Kind::Strip;
      const double e = wrap(a.heading - th_);
      if (std::abs(e) > 0.2) return rotate(e);
      const double gap = gap_ahead();
      if (gap <= p_.stop_gap_m) {
        outcome_ = Outcome::Blocked;
        return {};
      }
      double v = std::min(cruise, brake(gap - p_.stop_gap_m));
      double off = 0.0;
      if (strip) {
        off = -a.dir * (y_ - a.hold);
        const int col = grid_->col_of(x_);
        for (int k = 1; k <= 4; ++k) {
          if (grid_->state(row_, col + a.dir * k) == CellState::Unknown) continue;
          const double edge = grid_->col_x(col + a.dir * k) - a.dir * p_.cell_m * 0.5;
          const double dist = (edge - x_) * a.dir;
          if (k == 1 && dist < 0.002) {
            outcome_ = Outcome::Stopped;
            return {};
          }
          v = std::min(v, brake(dist));
          break;
        }
        if (a.hug && a.wall_gone && (x_ - a.end_x) * a.dir >= 0.0) {
          outcome_ = Outcome::Stopped;
          return {};
        }
      } else {
        const double remaining = (a.ty - y_) * a.dir;
        if (remaining < 0.0005) {
          outcome_ = Outcome::Reached;
          return {};
        }
        v = std::min(v, brake(remaining));
        off = a.dir * (x_ - a.hold);
      }
      const double want = a.heading + std::clamp(12.0 * off + wall_push(), -0.3, 0.3);
      return drive(v, 4.0 * wrap(want - th_));
    }
    case Kind::Back: {
      // Reverse straight out of a too-close stop (tx, ty: where it began).
      if (gap_ahead() >= p_.stop_gap_m + 0.0005 || std::hypot(x_ - a.tx, y_ - a.ty) > 0.004 ||
          gap_behind() < p_.stop_gap_m) {
        outcome_ = Outcome::Reached;
        return {};
      }
      return drive(-2.0 * p_.speed_unit_m_s, 0.0);
    }
    case Kind::Goto: {
      if (!a.started) {  // drive along an axis: the gap estimate assumes it
        a.started = true;
        if (a.from_row != a.to_row)
          a.tx = x_;
        else
          a.ty = y_;
      }
      const double dx = a.tx - x_;
      const double dy = a.ty - y_;
      const double dist = std::hypot(dx, dy);
      if (dist < 0.002) {
        outcome_ = Outcome::Reached;
        return {};
      }
      const double e = wrap(std::atan2(dy, dx) - th_);
      if (dist < 0.01 && std::abs(e) > 1.2) {  // close and behind: good enough
        outcome_ = Outcome::Reached;
        return {};
      }
      // Drive only well aligned: the gap estimate assumes the heading is along an axis.
      if (std::abs(e) > (dist < 0.01 ? 0.3 : (a.aligned ? 0.12 : 0.03))) {
        a.aligned = false;
        return rotate(e);
      }
      a.aligned = true;
      const double gap = gap_ahead();
      if (gap <= p_.stop_gap_m) {
        outcome_ = Outcome::Blocked;
        return {};
      }
      const double v = std::min({cruise, brake(gap - p_.stop_gap_m), brake(dist)});
      return drive(v, 4.0 * (e + wall_push()));
    }
  }
  return {};
}

}  // namespace coverd::planner
