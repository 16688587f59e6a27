// The planner's motion primitives: sensing the free distance ahead and beside, and the
// controllers of the four action kinds. Decisions live in planner.cpp.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "planner/angle.hpp"
#include "planner/planner.hpp"

namespace coverd::planner {

using detail::deg;
using detail::held_turn;
using detail::kPi;
using detail::wrap;

namespace {
constexpr double kNone = 1e9;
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

double Planner::ir_sigma(int sensor) const {
  // The distance's noise: the reading's (measured relative noise, at least the floor, plus
  // half a unit of rounding) times how many metres one unit means on the calibration curve.
  const double v = in_.ir[static_cast<std::size_t>(sensor)];
  const auto& mm = p_.ir_knot_mm;
  const auto& val = p_.ir_knot_value;
  std::size_t i = 0;
  while (i + 2 < val.size() && v < val[i + 1]) ++i;
  const double metres_per_unit = (mm[i + 1] - mm[i]) / (val[i] - val[i + 1]) / 1000.0;
  const double rel = std::max(ir_noise_ >= 0.0 ? ir_noise_ : p_.gap_noise_ref, p_.ir_noise_floor);
  return (rel * v + 0.5) * metres_per_unit;
}

double Planner::gap_ahead(double skew) const {
  // The reflection may come from anywhere across the beam (half-angle ir_half_angle_deg): each
  // forward sensor's reading is tried along its axis and its two edges. On a front beam's axis,
  // a surface inside the swept band is taken as a face square to the axis the move holds (the
  // tray is rectilinear); elsewhere as a corner point, which the disc meets sqrt(r^2 - y^2)
  // before its centre does. The heading may be `skew` off that axis while it steers back to its
  // line: the disc then meets the face along the face's normal, not straight ahead (at 7
  // degrees a front beam's reading put the face 0.7 mm too far, and a shift ran into a block).
  // A point no nearer the axis than the wall a side sensor sees is that wall, not an obstacle.
  const double r = p_.radius_m;
  const double cos_skew = std::cos(skew), sin_skew = std::sin(skew);
  const double left_wall = side_wall_offset(0), right_wall = side_wall_offset(5);
  double gap = kNone;
  // How far ahead the front beams see a surface, on their axes: a diagonal beam's surface is the
  // same one only if it lies no nearer than that (less front_match_m). Nearer, the front beams
  // look past it (the side face of a block the strip is about to pass, which the front beam
  // on that side sees only faintly, farther on), and the diagonal beam is taken at its word.
  // Only where both front beams see a surface: one alone sees an edge (the corner of a face
  // across the band's side), and a beam the edge lights in part reads it farther than it is
  // (ideal five blocks ran onto a block's corner that a diagonal beam saw 8 mm nearer).
  double front_ahead = kNone;
  int front_seeing = 0;
  for (const int i : {2, 3}) {
    const double d = ir_distance(i);
    if (d >= kNone) continue;
    ++front_seeing;
    const IrSensorPose& s = p_.ir_sensors[static_cast<std::size_t>(i)];
    front_ahead = std::min(front_ahead, s.x_m + d * std::cos(deg(s.theta_deg)));
  }
  if (front_seeing < 2) front_ahead = kNone;
  for (int i = 1; i <= 4; ++i) {
    const double d = ir_distance(i);
    if (d >= kNone) continue;
    const IrSensorPose& s = p_.ir_sensors[static_cast<std::size_t>(i)];
    // Along a wall beside, the diagonal beam on that side sees the same wall: not an obstacle
    // ahead unless it reads far nearer than that wall along the beam would be.
    const bool diagonal = i == 1 || i == 4;
    const double wall = i == 1 ? left_wall : right_wall;
    if (diagonal && wall < r + p_.follow_band_m + keep_gap()) {
      const double along = (wall - std::abs(s.y_m)) / std::sin(deg(std::abs(s.theta_deg)));
      if (d >= 0.5 * along) continue;
    }
    for (const double spread : {0.0, -1.0, 1.0}) {
      const double a = deg(s.theta_deg + spread * p_.ir_half_angle_deg);
      const double px = s.x_m + d * std::cos(a);
      const double py = s.y_m + d * std::sin(a);
      if (px <= 0.0 || std::abs(py) >= r) continue;
      if (py > 0.0 ? py >= left_wall - 0.001 : -py >= right_wall - 0.001) continue;
      // Where a front beam sees the surface too, it measures the face square on; a diagonal
      // beam's wide cone reads a face nearer than it is. Alone, a diagonal beam is taken at
      // its word: a corner that may reach into the band where no front beam looks.
      const bool front_sees = front_ahead < px + p_.front_match_m;
      const bool face = spread == 0.0 && (i == 2 || i == 3 || !front_sees);
      gap = std::min(gap, face ? (px * cos_skew - py * sin_skew - r) / cos_skew
                               : px - std::sqrt(r * r - py * py));
    }
  }
  return gap;
}

bool Planner::blind_contact() const {
  // An obstacle cell the map knows (from an earlier pass), ahead and to a side between the
  // front and the diagonal beams where no beam looks, that the believed disc reaches: the body
  // is on a corner the IR cannot see. Driving on, the wheels slip and the body slides round
  // it while the odometry counts on (ideal five blocks: 14 mm of error at one corner, 28 mm
  // by the end of the run).
  const FloorMap& m = *map_;
  const double r = p_.radius_m - p_.blind_contact_m;
  const double c = std::cos(th_), s = std::sin(th_);
  return m.any_obstacle_within(x_, y_, r, [&](double dx, double dy) {
    const double ahead = dx * c + dy * s, across = std::abs(-dx * s + dy * c);
    if (ahead <= 0.0) return false;
    const double bearing = std::atan2(across, ahead);
    return bearing >= deg(p_.blind_from_deg) && bearing <= deg(p_.blind_to_deg);
  });
}

double Planner::side_wall_offset(int sensor) const {
  const double d = ir_distance(sensor);
  if (d >= kNone) return kNone;
  return std::abs(p_.ir_sensors[static_cast<std::size_t>(sensor)].y_m) + d;
}

double Planner::side_clearance(int sign) const {
  // Valid along a strip: sensor 0 looks left, so towards +y when heading +x.
  const bool heading_plus_x = std::cos(th_) > 0.0;
  const int sensor = (sign > 0) == heading_plus_x ? 0 : 5;
  const double d = ir_distance(sensor);
  if (d >= kNone) return kNone;
  return std::abs(p_.ir_sensors[static_cast<std::size_t>(sensor)].y_m) + d;
}

double Planner::wall_push() const {
  // Steer away from a wall beside that is closer than the keep distance (radians to add).
  const double keep = keep_gap();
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

void Planner::keep_off_sides(double& hold, double pos, double plus_wall, double minus_wall) const {
  // A wall beside is followed at the keep gap: never closer (against it the body would stall
  // while the encoders count on), and not much farther, so the floor along it is swept.
  const double keep = p_.radius_m + keep_gap();
  const double follow = keep + p_.follow_band_m;
  if (plus_wall < follow && plus_wall <= minus_wall) hold = pos - (keep - plus_wall);
  if (minus_wall < follow && minus_wall < plus_wall) hold = pos + (keep - minus_wall);
}

WheelSpeeds Planner::rotate(double err) {
  const double max_w = p_.turn_units * p_.speed_unit_m_s * 2.0 / p_.wheel_base_m;
  if (std::abs(err) < 0.02) {  // pivot on one wheel: finer steps
    const int u = err > 0 ? 1 : -1;
    return err > 0 ? WheelSpeeds{0, u} : WheelSpeeds{-u, 0};
  }
  return drive(0.0, std::clamp(3.0 * err, -max_w, max_w));
}

void Planner::sense() {
  // Before the disc sweeps the map (it clears the obstacle cells it covers, taken for misplaced
  // reflections). Where the beams see something near ahead, they stop the move themselves.
  blind_contact_ = gap_ahead() > p_.blind_seen_m && blind_contact();
  covered_cells_ += map_->cover_disc(x_, y_, cover_r_);
  map_->mark_visited(x_, y_);
  const double c = std::cos(th_), s = std::sin(th_);
  for (int i = 0; i < 8; ++i) {
    const IrSensorPose& sp = p_.ir_sensors[static_cast<std::size_t>(i)];
    const double ox = x_ + c * sp.x_m - s * sp.y_m;
    const double oy = y_ + s * sp.x_m + c * sp.y_m;
    const double a = th_ + deg(sp.theta_deg);
    const double d = ir_distance(i);
    const double free = std::min(d, p_.ir_free_m);
    map_->mark_seen(ox, oy, ox + free * std::cos(a), oy + free * std::sin(a));
    if (d < p_.ir_free_m) map_->mark_obstacle(ox + d * std::cos(a), oy + d * std::sin(a));
  }
}

void Planner::watch_ir_noise() {
  // The margins kept from walls follow the readings' noise, which the planner measures: the
  // second difference of three consecutive readings cancels the slow change as the robot moves
  // and leaves sqrt(6) times the noise. The median over the last samples (relative to the
  // reading, in the part of the curve where something is near) is robust to the few cycles
  // where the signal itself bends, as at a corner.
  constexpr std::size_t kSamples = 256;
  constexpr int kLow = 300, kHigh = 1000;  // below: too far to matter; above: saturating
  for (std::size_t i = 0; i < 8; ++i) {
    auto& prev = ir_prev_[i];
    const int r0 = in_.ir[i], r1 = prev[0], r2 = prev[1];
    if (r0 >= kLow && r1 >= kLow && r2 >= kLow && r0 <= kHigh && r1 <= kHigh && r2 <= kHigh) {
      const float e = static_cast<float>(std::abs(r0 - 2 * r1 + r2)) / static_cast<float>(r1);
      if (noise_samples_.size() < kSamples) {
        noise_samples_.push_back(e);
      } else {
        noise_samples_[noise_next_] = e;
      }
      noise_next_ = (noise_next_ + 1) % kSamples;
      if (noise_next_ % 32 == 0 && noise_samples_.size() >= 64) {
        std::vector<float> sorted = noise_samples_;
        const auto mid = sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2);
        std::nth_element(sorted.begin(), mid, sorted.end());
        // median |N(0, s)| = 0.6745 s; the second difference's sigma is sqrt(6) x the noise
        ir_noise_ = *mid / (0.6745 * std::sqrt(6.0));
        const double share = std::min(1.0, ir_noise_ / p_.gap_noise_ref);
        gap_scale_ = p_.quiet_gap_share + (1.0 - p_.quiet_gap_share) * share;
      }
    }
    prev = {r0, r1};
  }
}

void Planner::watch_diagonals() {
  // A surface square to the motion comes closer along a diagonal beam about 1.4 times as fast
  // as the robot moves; a wall beside stays where it is. Such a face may reach into the swept
  // band at a corner the front beams cannot see: slow down until it is known.
  for (std::size_t k = 0; k < 2; ++k) {
    const double d = ir_distance(k == 0 ? 1 : 4);
    Diagonal& g = diagonal_[k];
    if (d >= kNone) {
      g = Diagonal{};
      continue;
    }
    if (g.d >= kNone) {
      g.d = d;
      g.s = odo_distance_;
      g.closing = d < 0.012;  // appeared close: a corner entering the beam
      continue;
    }
    const double travelled = odo_distance_ - g.s;
    if (travelled < 0.002) continue;
    g.closing = (g.d - d) / travelled > 0.8;
    g.d = d;
    g.s = odo_distance_;
  }
}

bool Planner::stalled() {
  // Against an obstacle the wheels slip: the encoders count on, the body stays. Seen from the
  // IR: something close ahead that does not come closer while the odometry says the robot
  // moves towards it. (The pose is left as it is: undoing the travel after a false alarm costs
  // more than the few millimetres a true stall leaves.)
  Sample now{odo_distance_, {}};
  for (int i = 1; i <= 4; ++i) now.d[static_cast<std::size_t>(i - 1)] = ir_distance(i);
  history_.push_back(now);
  if (history_.size() > 60) history_.erase(history_.begin());
  const Sample* old = nullptr;
  for (auto it = history_.rbegin(); it != history_.rend(); ++it)
    if (now.s - it->s >= p_.stall_travel_m) {
      old = &*it;
      break;
    }
  if (!old) return false;
  const double travelled = now.s - old->s;
  bool stuck = false;
  for (std::size_t k = 0; k < 4; ++k) {
    const bool front = k == 1 || k == 2;
    // Partly lit beams (an edge) read low, so "close" is generous.
    const double near = front ? 0.02 : 0.017;
    if (!(now.d[k] < near && old->d[k] < near)) continue;
    // A diagonal beam sees a wall beside at a constant distance: that is no stall.
    if (!front && side_wall_offset(k == 0 ? 0 : 5) < kNone) continue;
    if (old->d[k] - now.d[k] < 0.15 * travelled) stuck = true;
  }
  if (!stuck) return false;
  history_.clear();
  ++stalls_;
  stalled_ = true;
  return true;
}

double Planner::open_run_ahead(int dir) const {
  // How far the strip can go on adding floor: columns ahead of the disc, across its band,
  // until three in a row are all covered or known obstacle - unless open floor lies beyond
  // them on the same line within bridge_m: driving over a covered patch costs less than
  // coming back for what lies behind it.
  const FloorMap& m = *map_;
  const double cell = m.cell();
  const int j0 = m.row(y_ - cover_r_ + 0.5 * cell), j1 = m.row(y_ + cover_r_ - 0.5 * cell);
  const int i_front = m.col(x_ + dir * cover_r_);
  const int band = j1 - j0 + 1;
  const int reach = static_cast<int>(std::ceil(p_.bridge_m / cell));
  int empty_run = 0, stop_k = -1;
  for (int k = 0; k < reach; ++k) {
    const int i = i_front + dir * k;
    int open = 0, obstacle = 0;
    for (int j = j0; j <= j1; ++j) {
      open += m.open_floor(i, j) ? 1 : 0;
      obstacle += m.has(i, j, FloorMap::kObstacle) ? 1 : 0;
    }
    if (stop_k >= 0) {
      if (obstacle > 0) break;  // something across the line: no bridge
      if (3 * open >= band) return 1.0;
      continue;
    }
    empty_run = open == 0 ? empty_run + 1 : 0;
    if (empty_run == 3) stop_k = k;
  }
  if (stop_k < 0) return 1.0;
  // Measured from the disc's front, not from its cell: counted in whole cells, the run stayed a
  // cell long while the front crossed that cell and then fell to nothing, and the robot, still
  // at speed, coasted 7 mm on (into the corner of a block on ideal five blocks).
  const double into_cell = dir * (x_ + dir * cover_r_ - m.x_of(i_front)) + 0.5 * cell;
  return std::max(0.0, (stop_k - 2) * cell - into_cell);
}

WheelSpeeds Planner::run(Action& a) {
  const double a_max = p_.decel_m_s2;
  const double cruise = p_.cruise_units * p_.speed_unit_m_s;
  const auto brake = [a_max](double dist) { return std::sqrt(2.0 * a_max * std::max(0.0, dist)); };

  switch (a.kind) {
    case Kind::Turn: {
      const double e = held_turn(wrap(a.heading - th_), a.turn_way);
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
    case Kind::Shift: {
      const bool strip = a.kind == Kind::Strip;
      const double e = wrap(a.heading - th_);
      if (std::abs(e) > 0.2) return rotate(e);
      const double gap = gap_ahead(-e);
      if (gap <= stop_gap() || stalled() || blind_contact_) {
        outcome_ = Outcome::Blocked;
        return {};
      }
      double v = std::min(cruise, brake(gap - stop_gap()));
      if (diagonal_[0].closing || diagonal_[1].closing)
        v = std::min(v, p_.approach_units * p_.speed_unit_m_s);
      double off = 0.0;
      if (strip) {
        keep_off_sides(a.hold, y_, side_clearance(1), side_clearance(-1));
        // A wall beside that recedes (a corner passing) is not followed so far that a gap
        // opens to the strip before.
        if (a.reach_dir != 0 && (a.hold - a.reach) * a.reach_dir > 0.0) a.hold = a.reach;
        off = -a.dir * (y_ - a.hold);
        double open = open_run_ahead(a.dir);
        if (a.target > 0.0) open = std::min(open, a.target - std::abs(x_ - a.tx));
        if (open <= 0.0005) {
          outcome_ = Outcome::Nothing;
          return {};
        }
        v = std::min(v, brake(open));
      } else {
        // Close enough to a wall across the move that one more strip reaches it: go all the way
        // (the last strip of a zigzag hugs the wall instead of leaving a sliver).
        if (gap < 1.0) {
          const double hug = y_ + a.dir * (gap - stop_gap());
          // Not past the shift's limit, a spacing from the strip before (the first move, down to
          // a wall, has none).
          const bool within = bootstrap_ || (hug - a.limit) * a.dir <= 1e-9;
          // It then ends against the wall (Blocked), so the robot backs off before turning:
          // ended as reached, half a millimetre short, it coasted on into the wall and turned
          // there, its wheels pushing.
          if (within && (hug - a.target) * a.dir > 0.0) {
            a.target = hug + a.dir * 0.001;
            a.hug = true;
          }
        }
        const double remaining = (a.target - y_) * a.dir;
        if (remaining < 0.0005) {
          outcome_ = Outcome::Reached;
          return {};
        }
        v = std::min(v, brake(remaining));
        // As for strips: heading +y, sensor 5 (right) looks towards +x.
        keep_off_sides(a.hold, x_, side_wall_offset(a.dir > 0 ? 5 : 0),
                       side_wall_offset(a.dir > 0 ? 0 : 5));
        off = a.dir * (x_ - a.hold);
      }
      const double want = a.heading + std::clamp(25.0 * off + wall_push(), -0.3, 0.3);
      return drive(v, 4.0 * wrap(want - th_));
    }
    case Kind::Back: {
      // Reverse straight out of a close stop (tx, ty: where it began) to the turn gap.
      if (std::hypot(x_ - a.tx, y_ - a.ty) >= a.target) {
        outcome_ = Outcome::Reached;
        return {};
      }
      return drive(-2.0 * p_.speed_unit_m_s, 0.0);
    }
    case Kind::Goto: {
      const double dx = a.tx - x_;
      const double dy = a.ty - y_;
      const double dist = std::hypot(dx, dy);
      if (dist < 0.002) {
        outcome_ = Outcome::Reached;
        return {};
      }
      const double e = held_turn(wrap(std::atan2(dy, dx) - th_), a.turn_way);
      if (dist < 0.01 && std::abs(e) > 1.2) {  // close and behind: good enough
        outcome_ = Outcome::Reached;
        return {};
      }
      if (std::abs(e) > (dist < 0.01 ? 0.3 : (a.aligned ? 0.12 : 0.03))) {
        a.aligned = false;
        return rotate(e);
      }
      a.aligned = true;
      const double gap = gap_ahead();
      if (gap <= stop_gap() || stalled() || blind_contact_) {
        outcome_ = Outcome::Blocked;
        return {};
      }
      double v = std::min({cruise, brake(gap - stop_gap()), brake(dist)});
      if (diagonal_[0].closing || diagonal_[1].closing)
        v = std::min(v, p_.approach_units * p_.speed_unit_m_s);
      return drive(v, 4.0 * (e + wall_push()));
    }
  }
  return {};
}

}  // namespace coverd::planner
