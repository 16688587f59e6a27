#pragma once
// The coverage planner: boustrophedon strips along x, driven by IR readings and the odometry
// pose, returning wheel speeds. No I/O, no clock of its own (time comes in the readings), never
// sees the world. Thread-bound: one owner calls step() once per control cycle.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "planner/strip_grid.hpp"

namespace coverd::planner {

struct IrSensorPose {
  double x_m = 0.0;  // robot frame: x forward, y left
  double y_m = 0.0;
  double theta_deg = 0.0;  // beam direction, counter-clockwise from forward
};

// What the planner needs of the robot and of its own tuning. Defaults: the Khepera I of the paper
// (the same figures as config::RobotParams, mirrored so the planner depends only on its inputs).
struct PlannerParams {
  double radius_m = 0.0265;
  double wheel_base_m = 0.053;
  double speed_unit_m_s = 0.008;  // one unit of the D command
  std::array<IrSensorPose, 8> ir_sensors{{{0.010, 0.024, 90.0},
                                          {0.019, 0.017, 45.0},
                                          {0.025, 0.006, 0.0},
                                          {0.025, -0.006, 0.0},
                                          {0.019, -0.017, -45.0},
                                          {0.010, -0.024, -90.0},
                                          {-0.024, -0.010, 180.0},
                                          {-0.024, 0.010, 180.0}}};
  // IR calibration: reading against a white wall at ir_knot_mm[i] (decreasing readings).
  std::array<double, 10> ir_knot_mm{0, 2, 4, 6, 8, 10, 15, 20, 30, 40};
  std::array<double, 10> ir_knot_value{1023, 1005, 950, 860, 740, 600, 360, 220, 80, 18};
  int ir_floor = 25;               // readings below this are noise: nothing seen
  double strip_spacing_m = 0.049;  // <= diameter: overlap between strips
  double cell_m = 0.01;            // grid cell along x
  double map_half_extent_m = 2.0;  // the grid spans +-this around the start
  double stop_gap_m = 0.0025;      // stop this far from what is ahead
  double keep_gap_m = 0.002;       // steer away from a wall beside closer than this
  double hug_gap_m = 0.004;        // a wall this close beside: the next strip is blocked
  double decel_m_s2 = 0.12;        // braking planned below the robot's acceleration
  int cruise_units = 12;
  int turn_units = 4;
  double stuck_s = 20.0;  // no new coverage this long: give the current goal up
  // Share of the heading error, measured against a wall across the strip, applied at the stop.
  double heading_gain = 0.7;
};

struct Readings {
  double time_s = 0.0;
  double x_m = 0.0;  // odometry pose
  double y_m = 0.0;
  double theta_rad = 0.0;
  std::array<int, 8> ir{};  // proximity 0..1023, in the N reply's order
};

struct WheelSpeeds {
  int left = 0;  // units of the D command, |v| <= 127
  int right = 0;
};

enum class Mode { Normal, Boundary, Travel };
enum class LandmarkKind { StripEnd, ConcaveCorner, ConvexCorner };
enum class SubregionState { Unfinished, Covered };

struct Landmark {
  LandmarkKind kind = LandmarkKind::StripEnd;
  double x_m = 0.0;  // corrected odometry frame
  double y_m = 0.0;
};

// Boustrophedon cells: runs of strips whose covered intervals continue one another.
struct Subregion {
  int first_row = 0;
  int last_row = 0;
  double x_min_m = 0.0;
  double x_max_m = 0.0;
  SubregionState state = SubregionState::Unfinished;
};

struct Snapshot {
  Mode mode = Mode::Normal;
  bool done = false;
  double x_m = 0.0, y_m = 0.0, theta_rad = 0.0;  // corrected pose
  std::string action;
  std::vector<Landmark> landmarks;
  std::vector<Subregion> subregions;
  int covered_cells = 0, blocked_cells = 0;
};

class Planner {
 public:
  explicit Planner(const PlannerParams& params = {});

  WheelSpeeds step(const Readings& in);
  bool done() const { return done_; }
  Mode mode() const { return mode_; }
  Snapshot snapshot() const;
  const StripGrid& grid() const { return *grid_; }

 private:
  enum class Kind { Turn, Strip, Vertical, Goto, Back };
  enum class Outcome { Reached, Blocked, Stopped };
  struct Action {
    Kind kind = Kind::Turn;
    double heading = 0.0;  // Turn; Strip and Vertical: the axis heading
    double tx = 0.0;       // Goto target; Vertical target y in ty
    double ty = 0.0;
    int dir = 1;          // Strip: +1 towards +x, -1 towards -x; Vertical: +1 towards +y
    bool hug = false;     // Strip along a wall beside (the wall's disappearance ends it)
    bool travel = false;  // part of a Travel path
    double hold = 0.0;    // Strip: y held; Vertical: x held
    double end_x = 0.0;   // hug: where to stop once the wall has gone
    bool wall_gone = false;
    bool initial = false;  // Vertical: the first move, before the grid exists
    bool aligned = false;
    bool started =
        false;         // Goto: the held coordinate is set  // Goto: heading settled on the target
    int side = 1;      // hug: the wall's side (+1 towards +y)
    int next_dir = 1;  // Vertical: the strip's direction once the row is entered
    int from_row = 0, to_row = 0, step_col = 0;  // Vertical and Goto: grid transit
  };

  double ir_distance(int sensor) const;   // metres from the sensor, or a large value
  double gap_ahead() const;               // free travel of the disc straight ahead
  double side_clearance(int sign) const;  // wall distance from the centre towards +-y
  double gap_behind() const;
  double wall_push() const;
  WheelSpeeds drive(double v_m_s, double omega);
  WheelSpeeds run(Action& a);  // also sets outcome_ when the action ends
  void mark_strip(Action& a);
  void sample_heading(double axis);
  void correct_heading();
  void arrive(const Frontier& f);
  void track_pose(const Readings& in);
  void decide();
  void enter_row(int row, int dir);
  void push_turn(double heading);
  void begin_strip(int dir, bool hug, int side);
  void plan_travel();

  PlannerParams p_;
  std::optional<StripGrid> grid_;
  Readings in_;
  double x_ = 0.0, y_ = 0.0, th_ = 0.0;  // corrected pose
  double heading_offset_ = 0.0;
  std::vector<Action> queue_;  // front is current
  std::optional<Outcome> outcome_;
  Action last_;
  Outcome last_outcome_ = Outcome::Reached;
  std::optional<Frontier> pending_;
  Mode mode_ = Mode::Normal;
  bool done_ = false;
  bool started_ = false;
  int row_ = 0;
  int last_dir_ = -1;
  double prev_odo_x_ = 0.0, prev_odo_y_ = 0.0, prev_odo_th_ = 0.0;
  std::vector<Landmark> landmarks_;
  double residual_l_ = 0.0, residual_r_ = 0.0;  // sigma-delta of the integer wheel units
  int settle_ = 0;
  int failed_gotos_ = 0;
  std::array<int, 4> last_frontier_{};
  double plan_x_ = 0.0, plan_y_ = 0.0;
  int repeats_ = 0;
  int covered_at_plan_ = -1;
  int stale_plans_ = 0;
  double progress_check_s_ = 0.0, progress_s_ = 0.0;
  int covered_at_check_ = -1;
  double heading_err_sum_ = 0.0;
  int heading_samples_ = 0;
};

}  // namespace coverd::planner
