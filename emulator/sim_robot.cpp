#include "emulator/sim_robot.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "khepera/codec.hpp"

namespace coverd::emu {

namespace {

constexpr int kMaxSpeed = 127;          // D range, units
constexpr int kMaxPwm = 255;            // P range
constexpr int kDefaultProfileMax = 20;  // J defaults (khepera-protocol.md section 3)
constexpr int kDefaultProfileAcc = 64;
constexpr double kContactMargin_m = 0.0005;  // in_contact() within this of touching
constexpr double kContactTol_m = 1e-7;
constexpr double kCollisionSlip_m = 0.001;  // wheel travel lost in one episode: a collision // how
                                            // close a blocked move stops to contact
constexpr double kPulsesPerUnitS = 100.0;   // one unit is one pulse per 10 ms

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Adds `pulses` (signed, fractional) to a wrapping counter; whole pulses move the counter,
// the rest stays in frac so that nothing drifts over long runs.
void count_pulses(std::uint32_t& count, double& frac, double pulses) {
  const double total = frac + pulses;
  const double whole = std::floor(total);
  count += static_cast<std::uint32_t>(static_cast<std::int64_t>(whole));  // modular
  frac = total - whole;
}

}  // namespace

SimRobot::SimRobot(const config::World& world, const config::RobotParams& robot,
                   const EmulatorParams& params, std::uint64_t seed)
    : geometry_(world),
      robot_(robot),
      params_(params),
      ir_(geometry_, robot_, params.ir_range_m, params.ir_half_angle_deg, params.ir_rays),
      motion_rng_(seed),
      sensor_rng_(splitmix64(seed)),
      pose_{world.start.x_m, world.start.y_m, world.start.theta_rad()} {
  if (!(params_.max_step_s > 0.0)) params_.max_step_s = 0.001;
  accel_units_s_ = params_.accel_m_s2 / robot_.speed_unit_m_s();
  std::normal_distribution<double> unit(0.0, 1.0);
  for (Wheel& w : wheels_) w.scale_error = params_.odometry_noise * unit(motion_rng_);
  clearance_ = geometry_.clearance({pose_.x_m, pose_.y_m});
  in_contact_ = clearance_ < robot_.radius_m() + kContactMargin_m;
}

void SimRobot::place(const TruePose& pose) {
  pose_ = pose;
  for (Wheel& w : wheels_) {
    w.position_mode = false;
    w.target_speed = 0.0;
    w.speed = 0.0;
  }
  clearance_ = geometry_.clearance({pose_.x_m, pose_.y_m});
  in_contact_ = clearance_ < robot_.radius_m() + kContactMargin_m;
}

void SimRobot::set_speed(int left, int right) {
  const int v[2] = {left, right};
  for (int i = 0; i < 2; ++i) {
    wheels_[i].position_mode = false;
    wheels_[i].target_speed = std::clamp(v[i], -kMaxSpeed, kMaxSpeed);
  }
}

void SimRobot::set_pwm(int left, int right) {
  const int v[2] = {left, right};
  for (int i = 0; i < 2; ++i) {
    wheels_[i].position_mode = false;
    wheels_[i].target_speed = std::clamp(v[i], -kMaxPwm, kMaxPwm) / double(kMaxPwm) * kMaxSpeed;
  }
}

void SimRobot::set_position_target(std::int32_t left, std::int32_t right) {
  const std::int32_t t[2] = {left, right};
  for (int i = 0; i < 2; ++i) {
    Wheel& w = wheels_[i];
    w.position_mode = true;
    w.target = t[i];
    w.on_target = w.speed == 0.0 && w.frac == 0.0 && static_cast<std::int32_t>(w.count) == t[i];
  }
}

void SimRobot::set_profile(int max_speed_left, int acc_left, int max_speed_right, int acc_right) {
  // Clamped rather than refused: a zero speed or acceleration would stall position mode.
  wheels_[0].max_speed = std::clamp(max_speed_left, 1, kMaxSpeed);
  wheels_[0].acc = std::clamp(acc_left, 1, 255);
  wheels_[1].max_speed = std::clamp(max_speed_right, 1, kMaxSpeed);
  wheels_[1].acc = std::clamp(acc_right, 1, 255);
}

void SimRobot::set_counters(std::int32_t left, std::int32_t right) {
  wheels_[0].count = static_cast<std::uint32_t>(left);
  wheels_[1].count = static_cast<std::uint32_t>(right);
  for (Wheel& w : wheels_) {
    w.frac = 0.0;
    if (w.position_mode)
      w.on_target = w.speed == 0.0 && static_cast<std::int32_t>(w.count) == w.target;
  }
}

void SimRobot::reset() {
  for (Wheel& w : wheels_) {
    const double scale_error = w.scale_error;  // a property of the tyres, not of the ROM
    w = Wheel{};
    w.scale_error = scale_error;
    w.max_speed = kDefaultProfileMax;
    w.acc = kDefaultProfileAcc;
  }
}

void SimRobot::step(double dt_s) {
  if (!(dt_s > 0.0)) return;
  // The 1e-9 keeps 0.01 / 0.001 at 10 sub-steps despite rounding.
  const int n = std::max(1, static_cast<int>(std::ceil(dt_s / params_.max_step_s - 1e-9)));
  const double h = dt_s / n;
  for (int i = 0; i < n; ++i) sub_step(h);
  time_s_ += dt_s;
}

double SimRobot::motor_pulses(Wheel& w, double dt_s) {
  if (!w.position_mode) {
    const double dv = accel_units_s_ * dt_s;
    const double v0 = w.speed;
    w.speed = v0 + std::clamp(w.target_speed - v0, -dv, dv);
    const double pulses = 0.5 * (v0 + w.speed) * kPulsesPerUnitS * dt_s;
    count_pulses(w.count, w.frac, pulses);
    return pulses;
  }
  if (w.on_target) {
    w.speed = 0.0;
    return 0.0;
  }
  // Trapezoid in pulses and pulses/s, worked in the direction of the target: accelerate at a,
  // cruise at vmax, and brake so that the state after each sub-step lies on or under the
  // stopping curve v = sqrt(2 a remaining). That bound, solved for the discrete step
  // (v1^2 = 2 a (rem - (v0 + v1) h / 2)), brakes at exactly a and arrives at rest.
  const double remaining =
      static_cast<double>(khepera::counter_delta(static_cast<std::int32_t>(w.count), w.target)) -
      w.frac;
  const double dir = remaining >= 0.0 ? 1.0 : -1.0;
  const double rem = std::abs(remaining);
  const double a = w.acc / 256.0 * 1e4;  // (1/256 pulse)/(10 ms)^2 -> pulses/s^2
  const double ah = a * dt_s;
  const double vmax = w.max_speed * kPulsesPerUnitS;
  const double v0 = dir * w.speed * kPulsesPerUnitS;  // > 0 towards the target
  const double disc = ah * ah - 4.0 * (ah * v0 - 2.0 * a * rem);
  // No admissible speed (disc < 0): too fast to stop in time, brake as hard as allowed.
  const double v_stop = disc >= 0.0 ? std::max(0.0, 0.5 * (-ah + std::sqrt(disc))) : 0.0;
  const double v1 = std::max(v0 - ah, std::min({vmax, v0 + ah, v_stop}));
  const double pulses = 0.5 * (v0 + v1) * dt_s;
  // Arriving (nearly) at rest: stop exactly on the target. Arriving too fast (C issued while
  // driving towards it): overshoot and come back, as a position loop would.
  if (pulses >= rem - 1e-9 && std::abs(v1) <= 2.0 * ah) {
    w.count = static_cast<std::uint32_t>(w.target);
    w.frac = 0.0;
    w.speed = 0.0;
    w.on_target = true;
    return remaining;
  }
  w.speed = dir * v1 / kPulsesPerUnitS;
  count_pulses(w.count, w.frac, dir * pulses);
  return dir * pulses;
}

double SimRobot::ground_travel(const Wheel& w, double wheel_m) {
  // Odometry noise acts between tyre and floor: the encoders count the motor exactly (so C
  // stops exactly on its target) and the body moves a little more or less than they say.
  const double sigma = params_.odometry_noise;
  if (!(sigma > 0.0) || wheel_m == 0.0) return wheel_m;
  std::normal_distribution<double> unit(0.0, 1.0);
  return wheel_m * (1.0 + w.scale_error) +
         sigma * std::sqrt(0.01 * std::abs(wheel_m)) * unit(motion_rng_);
}

void SimRobot::sub_step(double dt_s) {
  const double m_per_pulse = robot_.mm_per_pulse / 1000.0;
  const double left = ground_travel(wheels_[0], motor_pulses(wheels_[0], dt_s) * m_per_pulse);
  const double right = ground_travel(wheels_[1], motor_pulses(wheels_[1], dt_s) * m_per_pulse);
  const double ds = 0.5 * (left + right);
  const double dtheta = (right - left) / robot_.wheel_base_m;
  const double mid = pose_.theta_rad + 0.5 * dtheta;
  if (ds != 0.0) translate({ds * std::cos(mid), ds * std::sin(mid)});
  // Rotation always applies: a disc turning about its centre cannot collide.
  pose_.theta_rad = std::remainder(pose_.theta_rad + dtheta, 2.0 * std::numbers::pi);
}

void SimRobot::translate(const Eigen::Vector2d& t) {
  // The body slides along what it touches: the part of the move into the obstacle is lost (the
  // wheels slip, the encoders count on), the part along its surface happens. Pushed square
  // on, the body stays where it is.
  Eigen::Vector2d move = t;
  const Eigen::Vector2d start(pose_.x_m, pose_.y_m);
  bool cut = false;
  for (int pass = 0; pass < 2; ++pass) {
    const double f = translate_once(move);
    if (f < 1.0) cut = true;
    if (f >= 1.0 || pass == 1) break;
    const Eigen::Vector2d rest = (1.0 - f) * move;
    const Eigen::Vector2d p(pose_.x_m, pose_.y_m);
    constexpr double h = 1e-6;
    Eigen::Vector2d n(geometry_.clearance(p + Eigen::Vector2d(h, 0)) -
                          geometry_.clearance(p - Eigen::Vector2d(h, 0)),
                      geometry_.clearance(p + Eigen::Vector2d(0, h)) -
                          geometry_.clearance(p - Eigen::Vector2d(0, h)));
    if (!(n.norm() > 0.0)) break;
    n.normalize();
    const double into = rest.dot(n);
    if (into >= 0.0) break;
    move = rest - into * n;  // along the surface
    if (move.norm() < 1e-9) break;
  }
  const bool touching = clearance_ < robot_.radius_m() + kContactMargin_m;
  if (touching && !in_contact_) ++contacts_;
  in_contact_ = touching;
  // A collision is an episode of cut moves (cuts less than 0.2 s apart, as when sliding along a
  // wall, are one) in which the wheels lost more than 1 mm: beyond touching.
  if (cut) {
    if (time_s_ - last_cut_s_ > 0.2) episode_lost_m_ = 0.0;
    const double before = episode_lost_m_;
    episode_lost_m_ += t.norm() - (Eigen::Vector2d(pose_.x_m, pose_.y_m) - start).norm();
    if (before < kCollisionSlip_m && episode_lost_m_ >= kCollisionSlip_m) ++collisions_;
    last_cut_s_ = time_s_;
  }
}

double SimRobot::translate_once(const Eigen::Vector2d& t) {
  const double r = robot_.radius_m();
  const double contact = r + kContactMargin_m;
  const double len = t.norm();
  const Eigen::Vector2d p(pose_.x_m, pose_.y_m);
  Eigen::Vector2d q = p + t;
  double f = 1.0;
  if (clearance_ - len >= contact) {
    // Clearance is 1-Lipschitz: far from everything, no query is needed.
    clearance_ -= len;
  } else {
    double cq = geometry_.clearance(q);
    if (cq < r) {
      const double c0 = geometry_.clearance(p);
      if (c0 < r - 1e-9) {
        // Started overlapping (a bad start pose): allow only moves that do not go deeper.
        if (cq < c0) {
          q = p;
          cq = c0;
          f = 0.0;
        }
      } else {
        // Largest safe fraction by bisection; lo starts at the Lipschitz bound.
        double lo = std::max(0.0, (c0 - r - 1e-12) / len);
        double hi = 1.0;
        const Eigen::Vector2d probe = p + (lo + kContactTol_m / len) * t;
        if (c0 - r < kContactTol_m && geometry_.clearance(probe) < r) hi = lo;  // pushing
        while ((hi - lo) * len > kContactTol_m) {
          const double mid = 0.5 * (lo + hi);
          const double c = geometry_.clearance(p + mid * t);
          (c >= r ? lo : hi) = mid;
        }
        f = lo;
        q = p + f * t;
        cq = f > 0.0 ? geometry_.clearance(q) : c0;
      }
    }
    clearance_ = cq;
  }
  pose_.x_m = q.x();
  pose_.y_m = q.y();
  distance_m_ += f * len;
  return f;
}

std::array<std::int32_t, 2> SimRobot::counters() const {
  return {static_cast<std::int32_t>(wheels_[0].count), static_cast<std::int32_t>(wheels_[1].count)};
}

std::array<int, 2> SimRobot::measured_speed() {
  std::uniform_int_distribution<int> jitter(-1, 1);
  std::array<int, 2> out{};
  for (int i = 0; i < 2; ++i) {
    const double v = wheels_[i].speed;
    out[i] = static_cast<int>(std::lround(v));
    if (v != 0.0) out[i] += jitter(sensor_rng_);  // the E reading is noisy while moving
  }
  return out;
}

std::array<int, 8> SimRobot::proximity() {
  const std::array<double, 8> ideal = ir_.readings(pose_.x_m, pose_.y_m, pose_.theta_rad);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> floor_noise(0, 6);
  std::array<int, 8> out{};
  for (int i = 0; i < 8; ++i) {
    const double noisy = ideal[i] * (1.0 + params_.ir_noise * unit(sensor_rng_));
    // Michel's simulator: readings under 7 are a random 0..6; max() keeps the curve monotone.
    const double v = std::max(noisy, static_cast<double>(floor_noise(sensor_rng_)));
    out[i] = static_cast<int>(std::clamp(std::lround(v), 0L, 1023L));
  }
  return out;
}

std::array<int, 8> SimRobot::ambient() {
  constexpr double kBright = 50.0;  // reading under strong light
  const double light = std::clamp(params_.ambient_light, 0.0, 1.0);
  const double base = params_.ambient_dark + (kBright - params_.ambient_dark) * light;
  std::uniform_real_distribution<double> noise(-0.05, 0.05);  // +-5 %, as Michel's simulator
  std::array<int, 8> out{};
  for (int& v : out)
    v = static_cast<int>(std::clamp(std::lround(base * (1.0 + noise(sensor_rng_))), 0L, 1023L));
  return out;
}

std::array<WheelStatus, 2> SimRobot::status() const {
  std::array<WheelStatus, 2> out{};
  for (int i = 0; i < 2; ++i) {
    const Wheel& w = wheels_[i];
    if (w.position_mode) {
      out[i].mode = 1;
      out[i].on_target = w.on_target ? 1 : 0;
      out[i].error = khepera::counter_delta(static_cast<std::int32_t>(w.count), w.target);
    } else {
      out[i].mode = 0;
      out[i].on_target = (w.speed == 0.0 && w.target_speed == 0.0) ? 1 : 0;
      out[i].error = static_cast<int>(std::lround(w.target_speed - w.speed));
    }
  }
  return out;
}

}  // namespace coverd::emu
