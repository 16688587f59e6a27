#pragma once
// The emulated Khepera's body: motors, wheels, encoders, IR and ambient sensors, collisions with
// the world. Pure model: time advances only through step(); randomness from the seed only.
// Thread-bound (one owner at a time). The same model serves khepera-emu, replay mode and
// `coverd sim`, so there is one physics.

#include <array>
#include <cstdint>
#include <random>

#include "config/robot_params.hpp"
#include "config/world.hpp"
#include "emulator/geometry.hpp"
#include "emulator/ir_model.hpp"

namespace coverd::emu {

struct TruePose {
  double x_m = 0.0;
  double y_m = 0.0;
  double theta_rad = 0.0;  // counter-clockwise from +x
};

// The emulated robot's physical model beyond RobotParams. Defaults are a plausible Khepera I;
// khepera-emu's flags set them.
struct EmulatorParams {
  // Wheel acceleration in speed mode. The J profile's default acceleration, 64 units of
  // (1/256 pulse)/(10 ms)^2, is 0.2 m/s^2 at 0.08 mm a pulse.
  double accel_m_s2 = 0.2;
  // --odometry-noise: relative error of the encoders. Each wheel gets a fixed scale error drawn
  // from N(0, sigma) at start, plus a random walk of sigma * sqrt(0.01 m * travel) per step.
  // 0 turns both off. Against obstacles the wheels slip: the part of a move into the obstacle
  // is lost (the encoders count it), the part along its surface happens.
  double odometry_noise = 0.0;
  double ir_noise = 0.03;           // relative noise on each IR reading (sigma), plus a 0..6 floor
  double ir_range_m = 0.05;         // beyond this an IR sensor reads only its noise floor
  double ir_half_angle_deg = 15.0;  // half the width of the IR beam
  int ir_rays = 5;                  // rays sampled across the beam
  int ambient_dark = 500;           // ambient reading in the dark (higher = darker)
  double ambient_light = 0.0;       // 0 dark .. 1 strong light (reading falls towards 50)
  double max_step_s = 0.001;        // physics sub-step
};

// K command fields for one wheel.
struct WheelStatus {
  int on_target = 1;  // T: 1 when the position target is reached (speed mode: 0 while moving)
  int mode = 0;       // M: 0 speed mode (D, P), 1 position mode (C), as KiKS does
  int error = 0;      // E: speed mode: target - measured speed; position mode: target - position
};

class SimRobot {
 public:
  SimRobot(const config::World& world, const config::RobotParams& robot,
           const EmulatorParams& params, std::uint64_t seed);

  // --- commands, in protocol units ---
  void set_speed(int left, int right);  // D: pulses per 10 ms, clamped to -127..127
  void set_pwm(int left, int right);    // P: -255..255, open loop (255 ~ full speed)
  void set_position_target(std::int32_t left, std::int32_t right);  // C, with the J profile
  // Not a command: the body is lifted and put down at `pose`, at rest, as a hand puts the robot
  // back at its start between runs. The encoders keep their counts.
  void place(const TruePose& pose);
  void set_profile(int max_speed_left, int acc_left, int max_speed_right, int acc_right);  // J
  void set_counters(std::int32_t left, std::int32_t right);                                // G
  void reset();  // power-on: counters 0, motors stopped, default profile; the pose stays

  // --- time ---
  void step(double dt_s);  // advance the physics by dt_s, in sub-steps of max_step_s

  // --- readings ---
  std::array<std::int32_t, 2> counters() const;  // H: encoder counts, wrapping int32
  std::array<int, 2> measured_speed();           // E: pulses per 10 ms, noisy
  std::array<int, 8> proximity();                // N: 0..1023, noisy
  std::array<int, 8> ambient();                  // O: 0..1023, noisy
  std::array<WheelStatus, 2> status() const;     // K

  // --- truth, for traces, tests and metrics ---
  TruePose pose() const { return pose_; }
  double time_s() const { return time_s_; }
  bool in_contact() const { return in_contact_; }
  int contacts() const { return contacts_; }  // how many times the body came into contact
  // How many times the body was driven into a wall or an obstacle so that the wheels lost more
  // than 1 mm of travel (moves cut short less than 0.2 s apart are one episode): collisions
  // beyond touching.
  int collisions() const { return collisions_; }
  double distance_m() const { return distance_m_; }  // true distance travelled by the centre
  const WorldGeometry& geometry() const { return geometry_; }
  const config::RobotParams& robot() const { return robot_; }
  const EmulatorParams& params() const { return params_; }

 private:
  struct Wheel {
    bool position_mode = false;  // C; else speed mode (D, P)
    double target_speed = 0.0;   // units (pulses / 10 ms), speed mode
    double speed = 0.0;          // units, the motor's actual speed
    std::int32_t target = 0;     // pulses, position mode
    bool on_target = true;       // position mode: the target was reached
    int max_speed = 20;          // J: units
    int acc = 64;                // J: (1/256 pulse) / (10 ms)^2
    std::uint32_t count = 0;     // encoder, wrapping
    double frac = 0.0;           // fractional pulses not yet counted, [0, 1)
    double scale_error = 0.0;    // ground travel / wheel travel - 1 (odometry noise)
  };
  void sub_step(double dt_s);
  double motor_pulses(Wheel& w, double dt_s);            // advances speed and encoder
  double ground_travel(const Wheel& w, double wheel_m);  // metres the tyre moves the body
  void translate(const Eigen::Vector2d& t);         // collision-limited move of the centre, sliding
  double translate_once(const Eigen::Vector2d& t);  // without sliding: the fraction done

  WorldGeometry geometry_;
  config::RobotParams robot_;
  EmulatorParams params_;
  IrModel ir_;
  std::mt19937_64 motion_rng_;  // odometry noise only, so sensor polling never changes motion
  std::mt19937_64 sensor_rng_;  // IR, ambient and E noise
  std::array<Wheel, 2> wheels_{};
  double accel_units_s_ = 0.0;  // speed-mode ramp, units per second
  double clearance_ = 0.0;      // a lower bound on the centre's clearance (exact near contact)
  TruePose pose_;
  double time_s_ = 0.0;
  bool in_contact_ = false;
  int contacts_ = 0;
  int collisions_ = 0;
  double last_cut_s_ = -1.0;     // when a move was last cut short
  double episode_lost_m_ = 0.0;  // travel lost in the current episode of cut moves
  double distance_m_ = 0.0;
};

}  // namespace coverd::emu
