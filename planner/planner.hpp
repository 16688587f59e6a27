#pragma once
// The coverage planner: zigzags of strips along x, driven by the 8 IR readings and the odometry
// pose, returning wheel speeds. No I/O, no clock of its own (time comes in the readings), never
// sees the world: what it knows of the floor it has sensed itself (planner/DESIGN.md).
// Thread-bound: one owner calls step() once per control cycle.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "planner/floor_map.hpp"

namespace coverd::planner {

struct IrSensorPose {
  double x_m = 0.0;  // robot frame: x forward, y left
  double y_m = 0.0;
  double theta_deg = 0.0;  // beam direction, counter-clockwise from forward
};

// What the planner needs of the robot and of its own tuning. The robot's figures have no
// defaults here: the caller fills them from the configuration (daemon::planner_params).
struct PlannerParams {
  double radius_m = 0.0;
  double wheel_base_m = 0.0;
  double speed_unit_m_s = 0.0;  // one unit of the D command
  std::array<IrSensorPose, 8> ir_sensors{};
  // IR calibration: reading against a white wall at ir_knot_mm[i] (decreasing readings).
  std::array<double, 10> ir_knot_mm{0, 2, 4, 6, 8, 10, 15, 20, 30, 40};
  std::array<double, 10> ir_knot_value{1023, 1005, 950, 860, 740, 600, 360, 220, 80, 18};
  int ir_floor = 25;                // readings below this are noise: nothing seen
  double ir_half_angle_deg = 15.0;  // half the width of a beam
  double ir_free_m = 0.025;         // a beam that sees nothing vouches for this much free floor
  double cover_margin_m = 0.0005;   // the disc counted as covered: radius minus this
  double overlap_m = 0.0005;        // least overlap of neighbouring strips' counted discs
  double cell_m = 0.005;            // floor map cell
  double map_half_extent_m = 1.5;   // the map spans +-this around the start
  // The three gaps below hold at the reference IR noise; they shrink with quieter readings
  // (the planner measures the noise itself, see ir_noise()).
  double stop_gap_m = 0.0008;        // stop this far from what is ahead
  double turn_gap_m = 0.0008;        // back off to this before turning away from a stop
  double follow_band_m = 0.008;      // a wall beside nearer than keep gap + this is followed
  double keep_gap_m = 0.0005;        // steer away from a wall beside closer than this
  double gap_noise_ref = 0.03;       // relative IR noise (sigma) at which the gaps are as given
  double quiet_gap_share = 0.4;      // the share of each gap left with noise-free readings
  double blocked_margin_m = -0.001;  // the centre keeps radius + this from an obstacle cell
  double decel_m_s2 = 0.12;          // braking planned below the robot's acceleration
  int cruise_units = 9;
  int turn_units = 4;
  int approach_units = 3;       // while a face closes in along a diagonal beam
  double bridge_m = 0.12;       // a strip crosses covered floor this long to reach open floor
  double min_gain_m2 = 0.0006;  // travel only where the disc adds this much seen floor
  double ahead_weight = 3.0;    // travel: metres of cost per metre a goal lies ahead of the zigzag
  // Heading from walls: readings in this band are used (the curve is steep there).
  int heading_min_reading = 150;
  int heading_max_reading = 980;
  // A wall hugged beside: a side reading above hug_reading (with at most two in a row below)
  // puts it within hug_range_m all along; one fix per hug_baseline_m of travel.
  int hug_reading = 850;
  double hug_range_m = 0.008;
  double hug_baseline_m = 0.15;
  int hug_max_misses = 2;              // readings below hug_reading in a row a hug survives
  double hug_max_belief_rad = 0.15;    // a hug counts only with the belief this near the axis
  double hug_place_m = 0.02;           // the hugged wall's place is averaged over this travel
  double hug_y_gain = 0.1;             // then the believed y moves this share to it each cycle
  double heading_baseline_m = 0.04;    // a side wall's fit spans this much travel
  double rear_span_margin_m = 0.006;   // the wall behind reaches this far past the rear beams
  double rear_max_error_rad = 0.03;    // a rear fit beyond this and 3 sigmas is no wall
  double heading_steady_rad = 0.02;    // a side fit needs the heading this steady
  double heading_residual_m = 0.0008;  // rms off the fitted line: more is no straight wall
  // The heading's uncertainty grows as the robot drives and turns (encoder noise and wheel
  // slip) and each wall fit shrinks it by its own precision (a Kalman filter, heading.cpp).
  double heading_walk_rad2_per_m = 2e-4;    // variance added per metre driven
  double heading_turn_rad2_per_rad = 1e-5;  // ... per radian turned
  double max_heading_gain = 0.8;            // a fit never corrects more than this share
  double ir_noise_floor = 0.003;            // relative noise assumed of the quietest readings
  // The wheels' two systematic errors, learnt from the heading fixes in the heading's Kalman
  // filter: the curvature of a path the encoders call straight (unequal wheel sizes) and the
  // scale of turns in place (mean wheel size and wheel base; Borenstein's type B and A errors).
  double curvature_prior_rad_per_m = 0.15;  // sigma before any fix
  double turn_scale_prior = 0.005;          // sigma before any fix
  double drift_overlap = 0.5;               // extra strip overlap per metre of estimated drift
  double max_extra_overlap_m = 0.012;
  double max_curvature = 0.5;          // rad/m: wheels differing by 2.6 % at most
  double max_turn_scale = 0.05;        // turns 5 % off at most
  double shift_check_slack_m = 0.003;  // a shift stops short of obstacle cells within r - this
  double shift_beside_m = 0.004;       // ... and no farther across its line than r - this
  double blind_contact_m = 0.0005;     // a known obstacle cell this far inside the disc, at a
  double blind_from_deg = 12.0;        // bearing from the heading between these (no beam looks
  double blind_to_deg = 35.0;          // there), stops a move
  double blind_seen_m = 0.005;         // ... unless the beams see something this near ahead
  double front_match_m = 0.01;         // a diagonal's surface is the front beams' within this
  double stall_backoff_m = 0.004;      // reverse this far out of a stall before the next move
  double stall_travel_m = 0.004;       // odometry travel over which a stall is judged
  double stuck_s = 40.0;               // no new coverage this long: give the current goal up
  double corner_reach_m = 0.04;        // the start looks this far back along its row for a wall
};

struct Readings {
  double time_s = 0.0;
  double x_m = 0.0;  // odometry pose
  double y_m = 0.0;
  double theta_rad = 0.0;
  std::array<int, 8> ir{};  // proximity 0..1023, in the N reply's order
};

// The planner's belief of where the robot is: odometry re-integrated at its corrected heading.
struct Pose {
  double x_m = 0.0, y_m = 0.0, theta_rad = 0.0;
};

struct WheelSpeeds {
  int left = 0;  // units of the D command, |v| <= 127
  int right = 0;
};

// Normal: sweeping strips; Boundary: moving along a border between strips or hugging it;
// Travel: going to the nearest place with floor left to cover.
enum class Mode { Normal, Boundary, Travel };
enum class LandmarkKind { StripEnd, ConcaveCorner, ConvexCorner, Unexplored };
enum class EdgeKind { Strip, Boundary, Travel };
enum class SubregionState { Active, Covered };

// A node of the planar graph: a place the robot recognised by its IR readings (or, for
// Unexplored, a place it means to go to). Coordinates in the planner's corrected frame.
struct Landmark {
  LandmarkKind kind = LandmarkKind::StripEnd;
  double x_m = 0.0;
  double y_m = 0.0;
  bool visited = true;  // Unexplored nodes: reached yet
};

// A travel between two landmarks: the motion that joined them and its odometry length.
struct GraphEdge {
  int from = 0;
  int to = 0;
  EdgeKind kind = EdgeKind::Strip;
  double length_m = 0.0;
};

// One zigzag: the strips swept one after another without a travel in between.
struct Subregion {
  int strips = 0;
  double x_min_m = 0.0, x_max_m = 0.0, y_min_m = 0.0, y_max_m = 0.0;
  double area_m2 = 0.0;  // floor counted as covered while sweeping it
  SubregionState state = SubregionState::Active;
};

struct Snapshot {
  Mode mode = Mode::Normal;
  bool done = false;
  double x_m = 0.0, y_m = 0.0, theta_rad = 0.0;  // corrected pose
  std::string action;
  double spacing_m = 0.0;  // between neighbouring strips
  std::vector<Landmark> landmarks;
  std::vector<GraphEdge> edges;
  std::vector<Subregion> subregions;
  double covered_m2 = 0.0, obstacle_m2 = 0.0;  // from the planner's own map
  int stalls = 0;           // moves ended because the wheels slipped against something
  int heading_fixes = 0;    // heading corrections against walls
  double curvature = 0.0;   // learnt, rad per metre driven
  double turn_scale = 0.0;  // learnt: turns in place are 1 + this times what odometry says
  double ir_noise = 0.0;    // measured relative IR noise (sigma); the reference until measured
  // Where the centre's odometry distance went: strips, shifts between them, travel, and the
  // rest (backing off, turning in place).
  double strip_m = 0.0, shift_m = 0.0, travel_m = 0.0, other_m = 0.0;
  double driven_m() const { return strip_m + shift_m + travel_m + other_m; }  // all of it
};

class Planner {
 public:
  // Throws std::invalid_argument when the robot's figures are missing or not positive.
  explicit Planner(const PlannerParams& params);

  WheelSpeeds step(const Readings& in);
  bool done() const { return done_; }
  Mode mode() const { return mode_; }
  Snapshot snapshot() const;
  Pose pose() const { return {x_, y_, th_}; }
  const FloorMap* map() const { return map_ ? &*map_ : nullptr; }

 private:
  enum class Kind { Turn, Strip, Shift, Goto, Back };
  enum class Outcome { Reached, Blocked, Nothing };  // Nothing: no new floor ahead
  struct Action {
    Kind kind = Kind::Turn;
    double heading = 0.0;       // Turn; Strip and Shift: the axis heading
    int dir = 1;                // Strip: +1 towards +x; Shift: +1 towards +y
    double hold = 0.0;          // Strip: y held; Shift: x held
    double target = 0.0;        // Shift: y to reach; Back: how far; Strip: at most (0: no limit)
    double start = 0.0;         // Shift: y where it began
    double tx = 0.0, ty = 0.0;  // Goto target; Back: where it began
    int next_dir = 1;           // Shift: the strip that follows
    // Shift: the farthest y it may be carried on to a wall across, and the strip after it may
    // follow a wall beside to, with no gap to the floor covered behind.
    double limit = 0.0;
    // Strip: beyond `reach` (towards reach_dir; 0: no limit) a gap would open to the floor
    // covered behind; the hold, following a wall beside, stops there.
    int reach_dir = 0;
    double reach = 0.0;
    bool aligned = false;  // Goto: heading settled on the target
    bool hug = false;      // Shift: carried on to a wall across, it ends against it
    int turn_way = 0;      // Turn, Goto: the way a turn of over a quarter goes, once begun
  };

  // Sensing (motion.cpp).
  double ir_distance(int sensor) const;       // metres from the sensor, or a large value
  double gap_ahead(double skew = 0.0) const;  // free travel of the disc straight ahead
  bool blind_contact() const;                 // on a known corner between the beams
  double side_clearance(int sign) const;      // wall distance from the centre towards +-y
  double side_wall_offset(int sensor) const;  // lateral distance of what sensor 0 or 5 sees
  double wall_push() const;
  void keep_off_sides(double& hold, double pos, double plus_wall, double minus_wall) const;
  void sense();  // the readings into the floor map
  void watch_diagonals();
  void reset_heading_fits();
  void sample_headings(double axis);
  void finish_side_fit(std::size_t k);
  void finish_front_fit(double strip_length);
  void finish_rear_fit();
  bool wall_behind_spans(int dir) const;        // obstacle cells behind a strip along dir, across
  void predict_heading(double ds, double dth);  // the filter's covariance, one odometry step
  void apply_heading_fix(double error, double variance);
  double ir_sigma(int sensor) const;  // sigma (m) of ir_distance() at the current reading
  bool stalled();                     // the wheels slip against something: the move must end
  void watch_ir_noise();
  double stop_gap() const { return gap_scale_ * p_.stop_gap_m; }
  double turn_gap() const { return gap_scale_ * p_.turn_gap_m; }
  double keep_gap() const { return gap_scale_ * p_.keep_gap_m; }
  // Motion (motion.cpp).
  WheelSpeeds drive(double v_m_s, double omega);
  WheelSpeeds rotate(double err);
  WheelSpeeds run(Action& a);            // sets outcome_ when the action ends
  double open_run_ahead(int dir) const;  // metres of the strip ahead that still add floor

  // Decisions (planner.cpp).
  void track_pose(const Readings& in);
  void decide();
  void finish(const Action& a, Outcome outcome);
  void watch_sides();
  void after_strip(int dir);
  void after_shift(const Action& shift);
  double covered_beside(int v) const;  // covered floor beyond this strip's band towards v
  void at_target();
  void plan_travel();
  void watchdog();
  bool shift_failed_near(double x, double y, int v) const;
  void push_turn(double heading);
  void push_strip(int dir, int reach_dir = 0, double reach = 0.0);
  void push_shift(int v, double target_y, int next_dir, double skip = 0.0);
  double shift_room(double x, int v, double target_y) const;  // where a shift at x must stop
  bool room_back(int dir, int v, double y_next) const;        // a full shift along the strip behind
  bool wall_behind_near(int dir) const;  // a wall on the row behind a strip along dir
  void add_landmark(LandmarkKind kind, double x, double y, EdgeKind via);
  void begin_subregion();
  void end_subregion();

  PlannerParams p_;
  double cover_r_ = 0.0;      // radius of the disc counted as covered
  double spacing_ = 0.0;      // between neighbouring strips
  double max_spacing_ = 0.0;  // the most that still leaves no gap
  std::optional<FloorMap> map_;
  Readings in_;
  double x_ = 0.0, y_ = 0.0, th_ = 0.0;  // corrected pose
  double prev_odo_x_ = 0.0, prev_odo_y_ = 0.0, prev_odo_th_ = 0.0;
  double odo_distance_ = 0.0;
  std::array<double, 5> distance_by_kind_{};  // odo_distance_ by the Kind that drove it
  Kind driving_ = Kind::Turn;                 // the action behind the last wheel command
  std::vector<Action> queue_;                 // front is current
  std::optional<Outcome> outcome_;
  Mode mode_ = Mode::Normal;
  bool done_ = false;
  bool started_ = false;
  bool bootstrap_ = false;  // the first move, down to a wall below
  bool to_corner_ = false;  // the second: back along the row to a wall there, if near
  Action last_;             // the last strip, shift or travel leg that ended
  Outcome last_outcome_ = Outcome::Reached;
  std::array<bool, 2> side_wall_{};  // a wall beside (+y, -y) during the current strip
  int vdir_ = 1;                     // the current zigzag's direction across the strips
  int sweep_dir_ = 1;                // the whole sweep's direction across the strips
  int last_dir_ = 1;
  double last_strip_x0_ = 0.0;  // where the last strip began (after a failed shift, last_ is that)
  double residual_l_ = 0.0, residual_r_ = 0.0;  // sigma-delta of the integer wheel units
  int settle_ = 0;
  struct Diagonal {
    double d = 1e9;  // last distance seen by sensor 1 or 4
    double s = 0.0;  // odometry distance then
    bool closing = false;
  };
  std::array<Diagonal, 2> diagonal_{};
  struct Sample {
    double s;                 // odometry distance
    std::array<double, 4> d;  // sensors 1..4
  };
  std::vector<Sample> history_;  // recent poses while driving forwards, for stalls
  bool blind_contact_ = false;   // this cycle, before the disc swept the map
  int stalls_ = 0;
  bool stalled_ = false;  // the action just ended on a stall
  // IR noise, measured (motion.cpp): second differences of steady readings.
  std::array<std::array<int, 2>, 8> ir_prev_{};  // the two readings before, per sensor
  std::vector<float> noise_samples_;             // |second difference| / reading, a ring
  std::size_t noise_next_ = 0;
  double ir_noise_ = -1.0;  // sigma, relative; < 0 until measured
  double gap_scale_ = 1.0;
  // Heading from walls (heading.cpp).
  // Running sums for a least-squares line v(u).
  struct LineSums {
    int n = 0;
    double su = 0.0, sv = 0.0, suu = 0.0, suv = 0.0, svv = 0.0;
    void add(double u, double v) {
      ++n;
      su += u;
      sv += v;
      suu += u * u;
      suv += u * v;
      svv += v * v;
    }
    double mean_u() const { return su / n; }
    double mean_v() const { return sv / n; }
    double var_u() const { return suu / n - mean_u() * mean_u(); }
    double cov() const { return suv / n - mean_u() * mean_v(); }
    // What the line leaves unexplained (mean square), given its slope.
    double residual(double slope) const { return svv / n - mean_v() * mean_v() - slope * cov(); }
  };
  struct WallFit {
    double t0 = 0.0, sbelief = 0.0;
    LineSums line;               // the wall's offset against travel
    double ss2 = 0.0;            // sum of the readings' distance variances
    double lo = 1e9, hi = -1e9;  // belief heading range
  };
  // A wall hugged beside (its reading near saturation, its distance within a few millimetres
  // all along): the true heading is the axis's and the distance across stays, whatever the
  // believed pose did meanwhile.
  struct HugFit {
    int misses = 0;
    bool holding = false;  // the believed y follows the wall at wall_y while the hug lasts
    double wall_y = 0.0, wall_sum = 0.0;
    int wall_n = 0;
    double s0 = 0.0;
    LineSums line;  // the believed heading against travel
  };
  std::array<HugFit, 2> hug_fit_{};
  void sample_hug(std::size_t k, int sensor, double axis, double belief);
  void finish_hug_fit(std::size_t k);
  void apply_cross_fix(double measured_y);  // the believed y, from a hugged wall
  struct FrontFit {
    int n = 0;
    double sw = 0.0, sphi = 0.0, sbelief = 0.0;  // weights (1 / variance), weighted sums
  };
  // One angle from two sensors `lateral` apart (a, b), weighted by its precision.
  void add_angle_sample(FrontFit& fit, double phi, double lateral, int a, int b, double belief);
  std::array<WallFit, 2> side_fit_{};
  FrontFit front_fit_{};
  struct RearFit {
    bool open = false;  // the strip began at a wall behind
    FrontFit fit;
  };
  RearFit rear_fit_{};
  struct PendingFix {
    double error = 0.0, variance = 0.0;
  };
  std::array<std::optional<PendingFix>, 2> pending_side_{};  // a side fit awaiting the next
  std::array<int, 2> run_fits_{};
  // The heading and the wheels' two systematic errors, one Kalman filter (heading.cpp):
  double curvature_ = 0.0;   // rad per metre driven, learnt
  double turn_scale_ = 0.0;  // turns in place are 1 + this times what odometry says, learnt
  // Covariance of (heading, curvature, turn scale), upper triangle: 00 01 02 11 12 22.
  std::array<double, 6> heading_cov_{};
  double drift_m_ = 0.0;  // typical sideways drift of a strip, from the fits at its end
  int heading_fixes_ = 0;
  struct FailedShift {
    double x, y;
    int v;
  };
  std::vector<FailedShift> failed_shifts_;
  std::optional<std::pair<double, double>> target_;  // travel goal
  int target_landmark_ = -1;
  std::vector<int> search_parent_, search_dist_;  // plan_travel's buffers, reused
  int failed_plans_ = 0;
  double progress_s_ = 0.0;
  int covered_cells_at_progress_ = -1;
  int covered_cells_ = 0;
  std::vector<Landmark> landmarks_;
  std::vector<GraphEdge> edges_;
  std::vector<Subregion> subregions_;
  double edge_start_distance_ = 0.0;
  int subregion_cells0_ = 0;
};

}  // namespace coverd::planner
