#include "planner/planner.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace coverd::planner {

namespace {
constexpr double kPi = std::numbers::pi;
double wrap(double a) {
  return std::remainder(a, 2.0 * kPi);
}
int sgn(int v) {
  return (v > 0) - (v < 0);
}
}  // namespace

Planner::Planner(const PlannerParams& params) : p_(params) {}

void Planner::track_pose(const Readings& in) {
  // Re-integrate the odometry's increments at the planner's corrected heading, so a heading
  // correction also bends the position integration that follows.
  const double dx = in.x_m - prev_odo_x_;
  const double dy = in.y_m - prev_odo_y_;
  const double dth = wrap(in.theta_rad - prev_odo_th_);
  const double ds = dx * std::cos(prev_odo_th_ + dth / 2) + dy * std::sin(prev_odo_th_ + dth / 2);
  const double mid = th_ + dth / 2;
  x_ += ds * std::cos(mid);
  y_ += ds * std::sin(mid);
  th_ = wrap(th_ + dth);
  prev_odo_x_ = in.x_m;
  prev_odo_y_ = in.y_m;
  prev_odo_th_ = in.theta_rad;
}

WheelSpeeds Planner::step(const Readings& in) {
  in_ = in;
  if (!started_) {
    started_ = true;
    x_ = prev_odo_x_ = in.x_m;
    y_ = prev_odo_y_ = in.y_m;
    th_ = prev_odo_th_ = in.theta_rad;
    // First back down to the wall below (if near), so the first strip hugs it; the grid is
    // anchored where that move ends.
    mode_ = Mode::Boundary;
    Action v;
    v.kind = Kind::Vertical;
    v.dir = -1;
    v.heading = -kPi / 2;
    v.hold = x_;
    v.tx = y_;
    v.ty = y_ - p_.strip_spacing_m;
    v.initial = true;
    push_turn(v.heading);
    queue_.push_back(v);
  }
  track_pose(in);
  if (done_) return {};
  for (int guard = 0; guard < 3 && queue_.empty(); ++guard) decide();
  if (queue_.empty()) {
    done_ = true;
    return {};
  }
  if (grid_ && in.time_s - progress_check_s_ >= 1.0) {
    // Watchdog: no new coverage for a long while means the current goal is unreachable in
    // practice (stuck against a corner, or odometry gone wrong): give it up and replan.
    progress_check_s_ = in.time_s;
    const int covered = grid_->count(CellState::Covered);
    if (covered != covered_at_check_) {
      covered_at_check_ = covered;
      progress_s_ = in.time_s;
    } else if (in.time_s - progress_s_ > p_.stuck_s) {
      progress_s_ = in.time_s;
      if (pending_) grid_->block(pending_->next_row, pending_->next_col);
      const auto f = grid_->nearest_frontier(row_, grid_->col_of(x_));
      if (f) grid_->block(f->next_row, f->next_col);
      queue_.clear();
      pending_.reset();
      mode_ = Mode::Travel;
      last_ = Action{};
      last_.kind = Kind::Back;  // decide(): plan a travel
      decide();
      if (queue_.empty()) {
        done_ = true;
        return {};
      }
    }
  }
  Action& a = queue_.front();
  const WheelSpeeds w = run(a);
  if (a.kind == Kind::Strip) mark_strip(a);
  if (!outcome_) return w;

  if (a.kind == Kind::Back) {
    outcome_.reset();
    queue_.erase(queue_.begin());
    return w;
  }
  last_ = a;
  last_outcome_ = *outcome_;
  outcome_.reset();
  queue_.erase(queue_.begin());
  if (last_outcome_ == Outcome::Blocked && gap_ahead() < p_.stop_gap_m - 0.001) {
    // Overshot: back off first, so the next move along the obstacle does not graze it.
    Action b;
    b.kind = Kind::Back;
    b.tx = x_;
    b.ty = y_;
    queue_.insert(queue_.begin(), b);
  }
  if (!grid_) return w;
  const int col = grid_->col_of(x_);
  if (last_.kind == Kind::Strip && last_outcome_ == Outcome::Blocked) {
    grid_->block(row_, col + last_.dir);
    correct_heading();
    const bool corner =
        side_clearance(1) - p_.radius_m < 0.01 || side_clearance(-1) - p_.radius_m < 0.01;
    landmarks_.push_back({corner ? LandmarkKind::ConcaveCorner : LandmarkKind::StripEnd,
                          x_ + last_.dir * p_.radius_m, y_});
  } else if (last_.kind == Kind::Goto) {
    if (last_outcome_ == Outcome::Blocked) {
      const int r = std::clamp(grid_->row_of(y_), std::min(last_.from_row, last_.to_row),
                               std::max(last_.from_row, last_.to_row));
      if (last_.from_row == last_.to_row) {
        grid_->forbid(r, col, r, col + last_.step_col);
      } else {
        const int dr = sgn(last_.to_row - last_.from_row);
        grid_->forbid(r == last_.to_row ? r - dr : r, col, r == last_.to_row ? r : r + dr, col);
      }
      row_ = r;
      // Whatever the map says, a frontier that keeps failing is given up.
      if (++failed_gotos_ > 20 && pending_) {
        grid_->block(pending_->next_row, pending_->next_col);
        failed_gotos_ = 0;
      }
      queue_.clear();
      pending_.reset();
    } else {
      row_ = last_.to_row;
    }
  }
  return w;
}

void Planner::sample_heading(double axis) {
  // Approaching a wall across the strip (the tray is rectilinear): the two front sensors'
  // distances differ by their lateral spacing times the heading error. Sampled in the curve's
  // steep part, averaged over the approach against IR noise.
  const int r2 = in_.ir[2], r3 = in_.ir[3];
  if (r2 < 150 || r3 < 150 || r2 > 700 || r3 > 700) return;
  const double lateral = p_.ir_sensors[2].y_m - p_.ir_sensors[3].y_m;
  const double delta = (ir_distance(2) - ir_distance(3)) / lateral;
  if (std::abs(delta) > 0.15) return;
  heading_err_sum_ += wrap(axis + delta - th_);
  ++heading_samples_;
}

void Planner::correct_heading() {
  if (heading_samples_ >= 4)
    th_ = wrap(th_ + p_.heading_gain * heading_err_sum_ / heading_samples_);
  heading_err_sum_ = 0.0;
  heading_samples_ = 0;
}

void Planner::mark_strip(Action& a) {
  const int col = grid_->col_of(x_);
  sample_heading(a.heading);
  if (!a.hug) {
    grid_->cover(row_, col, x_, y_);
  } else {
    const double reach = std::abs(grid_->row_y(row_) - a.hold) + p_.radius_m + 0.003;
    const bool present = side_clearance(a.side) < reach;
    if (present && !a.wall_gone) grid_->cover(row_, col, x_, y_);
    if (!present && !a.wall_gone) {
      a.wall_gone = true;
      a.end_x = x_ + a.dir * (p_.radius_m + 0.004);
      landmarks_.push_back({LandmarkKind::ConvexCorner, x_, y_ + a.side * reach});
    }
  }
  for (const int sign : {1, -1})
    if (side_clearance(sign) - p_.radius_m < p_.hug_gap_m) grid_->block(row_ + sign, col);
  if (gap_behind() < p_.stop_gap_m + 0.004) grid_->block(row_, col - a.dir);
}

void Planner::push_turn(double heading) {
  Action t;
  t.kind = Kind::Turn;
  t.heading = heading;
  queue_.push_back(t);
}

void Planner::begin_strip(int dir, bool hug, int side) {
  heading_err_sum_ = 0.0;
  heading_samples_ = 0;
  mode_ = hug ? Mode::Boundary : Mode::Normal;
  Action s;
  s.kind = Kind::Strip;
  s.heading = dir > 0 ? 0.0 : kPi;
  s.dir = dir;
  s.hug = hug;
  s.side = side;
  s.hold = y_;
  push_turn(s.heading);
  queue_.push_back(s);
}

void Planner::enter_row(int row, int dir) {
  const double ty = grid_->row_y(row);
  if (std::abs(ty - y_) < 0.002) {
    row_ = row;
    begin_strip(dir, false, 1);
    return;
  }
  mode_ = Mode::Boundary;
  Action v;
  v.kind = Kind::Vertical;
  v.dir = ty > y_ ? 1 : -1;
  v.heading = v.dir * kPi / 2;
  v.hold = x_;
  v.tx = y_;  // where the move started
  v.ty = ty;
  v.from_row = row_;
  v.to_row = row;
  v.next_dir = dir;
  push_turn(v.heading);
  queue_.push_back(v);
}

void Planner::arrive(const Frontier& f) {
  row_ = f.row;
  failed_gotos_ = 0;
  if (f.next_row == f.row) {
    enter_row(f.row, sgn(f.next_col - f.col));
    return;
  }
  const bool plus = grid_->state(f.next_row, f.next_col + 1) == CellState::Unknown;
  const bool minus = grid_->state(f.next_row, f.next_col - 1) == CellState::Unknown;
  const int dir = plus == minus ? -last_dir_ : (plus ? 1 : -1);
  enter_row(f.next_row, dir);
}

void Planner::plan_travel() {
  auto f = grid_->nearest_frontier(row_, grid_->col_of(x_));
  // The same frontier again without moving: it cannot be reached from here; give it up.
  for (int guard = 0; f && guard < 100; ++guard) {
    const std::array<int, 4> key{f->row, f->col, f->next_row, f->next_col};
    const bool same = key == last_frontier_ && std::hypot(x_ - plan_x_, y_ - plan_y_) < 0.005;
    repeats_ = same ? repeats_ + 1 : 0;
    last_frontier_ = key;
    plan_x_ = x_;
    plan_y_ = y_;
    if (repeats_ < 3) break;
    grid_->forbid(f->row, f->col, f->next_row, f->next_col);
    grid_->block(f->next_row, f->next_col);
    repeats_ = 0;
    f = grid_->nearest_frontier(row_, grid_->col_of(x_));
  }
  // Plans that never add coverage: give their frontiers up one by one (termination).
  const int covered = grid_->count(CellState::Covered);
  stale_plans_ = covered == covered_at_plan_ ? stale_plans_ + 1 : 0;
  covered_at_plan_ = covered;
  while (f && stale_plans_ > 12) {
    grid_->forbid(f->row, f->col, f->next_row, f->next_col);
    grid_->block(f->next_row, f->next_col);
    stale_plans_ -= 2;
    f = grid_->nearest_frontier(row_, grid_->col_of(x_));
  }
  if (!f) return;
  if (f->path.empty()) {
    arrive(*f);
    return;
  }
  mode_ = Mode::Travel;
  pending_ = f;
  std::pair<int, int> prev{row_, grid_->col_of(x_)};
  std::pair<int, int> seg_start = prev;
  for (std::size_t i = 0; i < f->path.size(); ++i) {
    const auto cur = f->path[i];
    const bool last = i + 1 == f->path.size();
    const auto next = last ? cur : f->path[i + 1];
    const bool turn = last || (next.first - cur.first != cur.first - prev.first) ||
                      (next.second - cur.second != cur.second - prev.second);
    if (turn) {
      Action g;
      g.kind = Kind::Goto;
      g.travel = true;
      g.tx = grid_->at(cur.first, cur.second).x_m;
      g.ty = grid_->at(cur.first, cur.second).y_m;
      g.from_row = seg_start.first;
      g.to_row = cur.first;
      g.step_col = sgn(cur.second - seg_start.second);
      queue_.push_back(g);
      seg_start = cur;
    }
    prev = cur;
  }
}

void Planner::decide() {
  if (!grid_) {
    grid_.emplace(x_, y_, p_.strip_spacing_m, p_.cell_m, p_.map_half_extent_m);
    row_ = grid_->row_of(y_);
    begin_strip(1, false, 1);
    return;
  }
  const int col = grid_->col_of(x_);
  switch (last_.kind) {
    case Kind::Strip:
      last_dir_ = last_.dir;
      if (last_.hug && last_.wall_gone) {
        enter_row(row_, last_.dir);
        return;
      }
      if (grid_->state(row_ + 1, col) == CellState::Unknown) {
        enter_row(row_ + 1, -last_.dir);
        return;
      }
      plan_travel();
      return;
    case Kind::Vertical: {
      if (last_outcome_ == Outcome::Reached) {
        row_ = last_.to_row;
        begin_strip(last_.next_dir, false, 1);
        return;
      }
      const double moved = std::abs(y_ - last_.tx);
      if (moved >= 0.003) {
        row_ = last_.to_row;
        begin_strip(last_.next_dir, true, last_.dir);
        return;
      }
      if (last_.from_row != last_.to_row) {
        grid_->block(last_.to_row, col);
      } else {
        grid_->cover(row_, col, x_, y_);  // as close to the row as this column allows
        begin_strip(last_.next_dir, true, last_.dir);
        return;
      }
      row_ = last_.from_row;
      plan_travel();
      return;
    }
    case Kind::Goto:
      if (last_outcome_ == Outcome::Reached && pending_ && queue_.empty()) {
        const Frontier f = *pending_;
        pending_.reset();
        arrive(f);
        return;
      }
      plan_travel();
      return;
    case Kind::Turn:
    case Kind::Back:
      plan_travel();
      return;
  }
}

}  // namespace coverd::planner
