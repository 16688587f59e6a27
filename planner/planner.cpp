#include "planner/planner.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numbers>
#include <stdexcept>

#include "planner/angle.hpp"

namespace coverd::planner {

using detail::kPi;
using detail::wrap;

namespace {
int sign_of(double v) {
  return v >= 0.0 ? 1 : -1;
}
}  // namespace

Planner::Planner(const PlannerParams& params) : p_(params) {
  if (!(p_.radius_m > 0.0) || !(p_.wheel_base_m > 0.0) || !(p_.speed_unit_m_s > 0.0))
    throw std::invalid_argument("planner: robot radius, wheel base and speed unit must be > 0");
  cover_r_ = p_.radius_m - p_.cover_margin_m;
  max_spacing_ = 2.0 * cover_r_ - p_.overlap_m;
  spacing_ = max_spacing_;
  heading_cov_ = {1e-4, 0.0,
                  0.0,  p_.curvature_prior_rad_per_m * p_.curvature_prior_rad_per_m,
                  0.0,  p_.turn_scale_prior * p_.turn_scale_prior};
}

void Planner::track_pose(const Readings& in) {
  // Re-integrate the odometry's increments at the planner's own heading, so that a heading
  // correction also bends the positions that follow.
  const double dx = in.x_m - prev_odo_x_;
  const double dy = in.y_m - prev_odo_y_;
  const double dth = wrap(in.theta_rad - prev_odo_th_);
  const double ds = dx * std::cos(prev_odo_th_ + dth / 2) + dy * std::sin(prev_odo_th_ + dth / 2);
  // The learnt curvature: unequal wheels turn a path the encoders call straight.
  const double dth_true = dth * (1.0 + turn_scale_) + curvature_ * ds;
  const double mid = th_ + dth_true / 2;
  x_ += ds * std::cos(mid);
  y_ += ds * std::sin(mid);
  th_ = wrap(th_ + dth_true);
  odo_distance_ += std::abs(ds);
  distance_by_kind_[static_cast<std::size_t>(driving_)] += std::abs(ds);
  predict_heading(ds, dth);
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
    map_.emplace(x_, y_, p_.cell_m, p_.map_half_extent_m, p_.radius_m + p_.blocked_margin_m);
    progress_s_ = in.time_s;
    // First back down to the wall below, if there is one near, so the first strip hugs it.
    begin_subregion();
    push_shift(-1, y_ - p_.radius_m, 1);
    bootstrap_ = true;
  }
  track_pose(in);
  if (done_) return {};
  sense();
  watch_ir_noise();
  watch_diagonals();
  watchdog();
  for (int guard = 0; guard < 4 && queue_.empty() && !done_; ++guard) decide();
  if (queue_.empty()) {
    done_ = true;
    end_subregion();
    return {};
  }
  Action& a = queue_.front();
  const WheelSpeeds w = run(a);
  driving_ = a.kind;
  if (a.kind == Kind::Strip) watch_sides();
  if (a.kind == Kind::Strip && std::abs(wrap(a.heading - th_)) < 0.2) sample_headings(a.heading);
  if (!outcome_) return w;
  const Action finished = a;
  const Outcome outcome = *outcome_;
  outcome_.reset();
  queue_.erase(queue_.begin());
  history_.clear();
  if (finished.kind == Kind::Strip || finished.kind == Kind::Shift) {
    if (outcome == Outcome::Blocked)
      finish_front_fit(finished.kind == Kind::Strip ? std::abs(x_ - finished.tx) : 0.0);
    for (std::size_t k = 0; k < 2; ++k) {
      finish_side_fit(k);
      finish_hug_fit(k);
    }
    reset_heading_fits();
    // The next strip leaves the wall behind, if it spans the rear beams.
    rear_fit_.open = finished.kind == Kind::Shift && wall_behind_spans(finished.next_dir);
  }
  finish(finished, outcome);
  return w;
}

void Planner::watch_sides() {
  // A wall beside that disappears while sweeping: a convex corner.
  for (int k = 0; k < 2; ++k) {
    const int sign = k == 0 ? 1 : -1;
    const double clear = side_clearance(sign) - p_.radius_m;
    const bool near = clear < 0.012;
    if (side_wall_[k] && clear > 0.03)
      add_landmark(LandmarkKind::ConvexCorner, x_, y_ + sign * (p_.radius_m + 0.006),
                   EdgeKind::Strip);
    if (near) side_wall_[k] = true;
    if (clear > 0.03) side_wall_[k] = false;
  }
}

void Planner::finish(const Action& a, Outcome outcome) {
  if (a.kind == Kind::Turn || a.kind == Kind::Back) return;
  last_ = a;
  last_outcome_ = outcome;
  if (outcome == Outcome::Blocked) {
    // Back off before turning: the turn and the move along the obstacle must not graze it.
    Action b;
    b.kind = Kind::Back;
    b.target = stalled_ ? p_.stall_backoff_m : turn_gap() - stop_gap();
    stalled_ = false;
    b.tx = x_;
    b.ty = y_;
    queue_.insert(queue_.begin(), b);
  }
  switch (a.kind) {
    case Kind::Strip: {
      last_dir_ = a.dir;
      last_strip_x0_ = a.tx;
      if (!subregions_.empty()) {
        Subregion& s = subregions_.back();
        s.strips += 1;
        s.x_min_m = std::min({s.x_min_m, x_, a.tx});
        s.x_max_m = std::max({s.x_max_m, x_, a.tx});
        s.y_min_m = std::min(s.y_min_m, y_);
        s.y_max_m = std::max(s.y_max_m, y_);
      }
      if (outcome == Outcome::Blocked) {
        const bool corner =
            side_clearance(1) - p_.radius_m < 0.01 || side_clearance(-1) - p_.radius_m < 0.01;
        add_landmark(corner ? LandmarkKind::ConcaveCorner : LandmarkKind::StripEnd,
                     x_ + a.dir * p_.radius_m, y_, EdgeKind::Strip);
      }
      return;
    }
    case Kind::Goto:
      if (outcome == Outcome::Blocked) {
        // Replan around what stopped it. Where the centre has been counts as passable however
        // near an obstacle; ahead of here that no longer holds (the pose may have drifted since:
        // with 10 mm of error a passage 14 mm wider than the robot is shut), so the next plan
        // keeps clear of what the map now holds there.
        queue_.clear();
        ++failed_plans_;
        map_->forget_visited(x_ + std::cos(th_) * p_.radius_m, y_ + std::sin(th_) * p_.radius_m,
                             p_.radius_m);
      }
      return;
    default:
      return;
  }
}

void Planner::decide() {
  switch (last_.kind) {
    case Kind::Strip:
      after_strip(last_dir_);
      return;
    case Kind::Shift:
      after_shift(last_);
      return;
    case Kind::Goto:
      if (last_outcome_ == Outcome::Reached) {
        at_target();
      } else {
        plan_travel();
      }
      return;
    default:
      plan_travel();
      return;
  }
}

bool Planner::shift_failed_near(double x, double y, int v) const {
  return std::any_of(failed_shifts_.begin(), failed_shifts_.end(), [&](const FailedShift& f) {
    return f.v == v && std::abs(f.x - x) < 0.02 && std::abs(f.y - y) < 0.01;
  });
}

void Planner::after_strip(int dir) {
  // Zigzag: the next strip beside this one if it adds floor near here, first on the side the
  // zigzag came from (floor left behind it, such as the far side of an obstacle that the
  // sweep has just passed, is cheapest to take now), then on the side it is going; otherwise
  // travel.
  if (to_corner_) {  // out of the start's corner: the first strip, back along the same row
    to_corner_ = false;
    push_strip(-dir);
    return;
  }
  const FloorMap& m = *map_;
  for (const int v : {-vdir_, vdir_}) {
    if (shift_failed_near(x_, y_, v)) continue;
    const double y_next = y_ + v * spacing_;
    const double x_a = x_ + dir * cover_r_, x_b = x_ - dir * 0.08;
    const double y_a = y_ + v * (cover_r_ + 0.5 * m.cell()), y_b = y_next + v * cover_r_;
    // Only beside where this strip swept: beside an obstacle's face the next band lies inside
    // the obstacle (never seen, so not known as obstacle) and is not floor.
    const int open = m.open_beyond(x_a, x_b, y_a, y_b, y_);
    const double box_cells = std::abs((x_a - x_b) * (y_b - y_a)) / (m.cell() * m.cell());
    if (open < std::max(6.0, (v == vdir_ ? 0.1 : 0.25) * box_cells)) continue;
    // A shift the map cuts short here, where a full one has room farther back along the
    // strip: an obstacle's face across the end, not a wall across the whole band. The strip
    // in the band is better placed from travel there than squeezed in beside this one.
    if (std::abs(shift_room(x_, v, y_next) - y_) < 0.3 * spacing_ && room_back(dir, v, y_next))
      continue;
    vdir_ = v;
    const double skip = covered_beside(v);
    push_shift(v, y_next + v * skip, -dir, skip);
    return;
  }
  plan_travel();
}

double Planner::covered_beside(int v) const {
  // Floor already covered beside this strip along all of it (a strip swept there before): the
  // next strip goes that much farther, its band beside the covered edge with the usual
  // overlap, instead of sweeping the covered band again.
  const FloorMap& m = *map_;
  const double edge = y_ + v * (cover_r_ + 0.5 * m.cell());
  const auto open = m.first_open_row(last_strip_x0_, x_, edge, edge + v * max_spacing_, 2);
  if (!open) return 0.0;
  // The last covered cell's centre: the covered floor reaches at least that far.
  const double covered_to = *open - v * m.cell();
  const double extra = (covered_to - edge) * v;
  return extra > m.cell() ? extra : 0.0;
}

void Planner::after_shift(const Action& shift) {
  const double moved = std::abs(y_ - shift.start);
  if (bootstrap_ || last_outcome_ == Outcome::Reached || shift.hug || moved >= 0.003) {
    if (bootstrap_ && wall_behind_near(shift.next_dir)) {
      // Into the corner first, if the beams have seen a wall near behind the first strip: that
      // corner's floor is otherwise left to a travel at the end (6 cm^2 where the robot starts
      // 8 mm off it). Not without one: the strip back would stop at the floor just swept.
      bootstrap_ = false;
      to_corner_ = true;
      push_strip(-shift.next_dir);
      queue_.back().target = p_.corner_reach_m;
      return;
    }
    const int reach_dir = bootstrap_ ? 0 : shift.dir;  // the first has no strip before it
    bootstrap_ = false;
    // The strip may follow a wall beside no farther than the shift's limit (a spacing from the
    // strip before), or than where the shift ended if that is farther (it hugged a wall ahead).
    push_strip(shift.next_dir, reach_dir, (y_ - shift.limit) * shift.dir > 0.0 ? y_ : shift.limit);
    // Stopped by something across the move: hold the strip a little off it, never into it
    // (a corner it stopped at may be out of every beam's sight).
    if (last_outcome_ == Outcome::Blocked) queue_.back().hold -= shift.dir * keep_gap();
    return;
  }
  failed_shifts_.push_back({x_, y_, shift.dir});
  // Stopped at once by a face across the move, the robot may already stand where a strip adds
  // floor: the sliver under a block's face that the map took, unseen, to reach farther.
  const FloorMap& m = *map_;
  const double x_far = x_ + shift.next_dir * (cover_r_ + 0.1);
  const double y0 = y_ - cover_r_ + 0.5 * m.cell(), y1 = y_ + cover_r_ - 0.5 * m.cell();
  const double box = 0.1 * (y1 - y0) / (m.cell() * m.cell());
  if (m.open_beyond_x(x_ + shift.next_dir * cover_r_, x_far, y0, y1) >= 0.25 * box) {
    push_strip(shift.next_dir);
    return;
  }
  after_strip(-shift.next_dir);
}

void Planner::at_target() {
  // Place a strip over the open floor of the column through the robot: beside the covered floor
  // (with the usual overlap) or, where the open interval is narrower than a strip, centred on it.
  const FloorMap& m = *map_;
  const double cell = m.cell();
  // Open floor along the strip to come, up to what stops it: beyond a wall is no floor.
  const auto open_along = [&](int dir, double y) {
    return m.open_beyond_x(x_, x_ + dir * 0.1, y - cover_r_, y + cover_r_);
  };
  // The column a little way along the strip to come: the robot's own arrival has swept the
  // column it stands in.
  const int guess = open_along(1, y_) >= open_along(-1, y_) ? 1 : -1;
  const int i = m.col(x_ + guess * 0.05);
  const double reach = cover_r_ + max_spacing_;
  const int j_lo = m.row(y_ - reach), j_hi = m.row(y_ + reach);
  int best_a = 0, best_b = -1;
  double best_dist = 1e9;
  for (int j = j_lo; j <= j_hi; ++j) {
    if (!m.open_floor(i, j)) continue;
    if (j == j_lo)  // the whole interval, also below the window
      while (j > j_lo - 200 && m.open_floor(i, j - 1)) --j;
    int e = j;
    while (e + 1 <= j_hi + 200 && m.open_floor(i, e + 1)) ++e;
    const double a = m.y_of(j) - 0.5 * cell, b = m.y_of(e) + 0.5 * cell;
    const double dist = y_ < a ? a - y_ : (y_ > b ? y_ - b : 0.0);
    if (e - j + 1 >= 2 && dist < best_dist) {
      best_dist = dist;
      best_a = j;
      best_b = e;
    }
    j = e;
  }
  double y_s = y_;
  int limit = 0;          // the side the strip's band may not move to: a gap would open behind it
  int away = 0;           // the side away from covered floor at the interval's edge, if it is
  double farthest = 0.0;  // ... and the farthest the strip may go that way without a gap
  if (best_b >= best_a) {
    const double a = m.y_of(best_a) - 0.5 * cell, b = m.y_of(best_b) + 0.5 * cell;
    // Start beside the edge nearer the robot (it came over the covered floor there) and
    // zigzag away from it.
    const bool from_below = std::abs(y_ - a) <= std::abs(y_ - b);
    const int edge_row = from_below ? best_a - 1 : best_b + 1;
    if (m.inside(i, edge_row) && (m.at(i, edge_row) & FloorMap::kCovered) != 0) {
      away = from_below ? 1 : -1;
      farthest = from_below ? a - p_.overlap_m + cover_r_ : b + p_.overlap_m - cover_r_;
    }
    if (b - a <= 2.0 * cover_r_) {
      y_s = 0.5 * (a + b);
    } else if (from_below) {
      y_s = a - p_.overlap_m + cover_r_;
      vdir_ = limit = 1;
    } else {
      y_s = b + p_.overlap_m - cover_r_;
      vdir_ = limit = -1;
    }
    y_s = std::clamp(y_s, y_ - reach, y_ + reach);
  }
  const int plus = open_along(1, y_s), minus = open_along(-1, y_s);
  const int dir = plus == minus ? -last_dir_ : (plus > minus ? 1 : -1);
  begin_subregion();
  if (std::abs(y_s - y_) > 0.002) {
    push_shift(sign_of(y_s - y_), y_s, dir);
    // Carried on to a wall across, or following one beside, the strip keeps no gap behind.
    if (away == queue_.back().dir)
      queue_.back().limit = away * std::max(away * farthest, away * y_s);
  } else {
    // Placed against the covered floor behind it: it follows no wall beside away from it.
    push_strip(dir, limit, y_s);
  }
}

void Planner::plan_travel() {
  end_subregion();
  FloorMap& m = *map_;
  const int n = m.size();
  const int si = m.col(x_), sj = m.row(y_);
  const double min_gain = p_.min_gain_m2 / (m.cell() * m.cell());
  // Blocked cells right around the robot are passable: it stands there, close to a wall.
  const int escape = 2;
  const auto passable = [&m, si, sj](int i, int j) {
    const std::uint8_t f = m.at(i, j);
    const bool near_start = std::abs(i - si) <= escape && std::abs(j - sj) <= escape;
    // Where the centre has been, it can go again.
    if (f & FloorMap::kVisited) return true;
    return (near_start || (f & FloorMap::kBlocked) == 0) && (f & FloorMap::kCovered) != 0;
  };
  // Breadth-first over covered floor the centre can be on, nearest first: travel never cuts
  // through floor still to sweep (its swath would break that floor up into odd pieces).
  // The search's buffers are kept between plans (the map is a few hundred thousand cells).
  std::vector<int>& parent = search_parent_;
  std::vector<int>& dist = search_dist_;
  parent.assign(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), -1);
  dist.assign(parent.size(), 0);
  const auto key = [n](int i, int j) { return j * n + i; };
  std::deque<int> open;
  open.push_back(key(si, sj));
  parent[static_cast<std::size_t>(key(si, sj))] = key(si, sj);
  // Every place that still adds floor is a candidate; the nearest wins, but floor ahead of the
  // sweep (the overall direction across the strips, +y from the start) counts as farther: what
  // the sweep has left behind is cheapest to take now, what lies ahead will be met on the way.
  int found = -1;
  double best = 1e18;
  while (!open.empty()) {
    const int k = open.front();
    open.pop_front();
    const int i = k % n, j = k / n;
    const double d = dist[static_cast<std::size_t>(k)] * m.cell();
    if (d >= best) break;
    if (m.gain_at(m.x_of(i), m.y_of(j), cover_r_) >= min_gain) {
      const double ahead = std::max(0.0, sweep_dir_ * (m.y_of(j) - y_));
      const double score = d + p_.ahead_weight * ahead;
      if (score < best) {
        best = score;
        found = k;
      }
    }
    static constexpr int kDi[4] = {1, -1, 0, 0}, kDj[4] = {0, 0, 1, -1};
    for (int e = 0; e < 4; ++e) {
      const int ni = i + kDi[e], nj = j + kDj[e];
      if (!m.inside(ni, nj) || !passable(ni, nj)) continue;
      auto& p = parent[static_cast<std::size_t>(key(ni, nj))];
      if (p >= 0) continue;
      p = k;
      dist[static_cast<std::size_t>(key(ni, nj))] = dist[static_cast<std::size_t>(k)] + 1;
      open.push_back(key(ni, nj));
    }
  }
  if (found < 0) return;  // nothing left: done
  std::vector<std::pair<double, double>> path;
  for (int k = found; k != key(si, sj); k = parent[static_cast<std::size_t>(k)])
    path.emplace_back(m.x_of(k % n), m.y_of(k / n));
  std::reverse(path.begin(), path.end());
  target_ = path.empty() ? std::make_pair(x_, y_) : path.back();
  add_landmark(LandmarkKind::Unexplored, target_->first, target_->second, EdgeKind::Travel);
  landmarks_.back().visited = false;
  target_landmark_ = static_cast<int>(landmarks_.size()) - 1;
  if (path.empty()) {
    last_.kind = Kind::Goto;
    last_outcome_ = Outcome::Reached;
    at_target();
    return;
  }
  // Straight legs: from each waypoint, the farthest later one in line of sight.
  const auto clear_line = [&](double x0, double y0, double x1, double y1) {
    const double len = std::hypot(x1 - x0, y1 - y0);
    const int steps = static_cast<int>(std::ceil(len / (0.5 * m.cell())));
    for (int s = 1; s <= steps; ++s) {
      const double f = static_cast<double>(s) / steps;
      if (!passable(m.col(x0 + f * (x1 - x0)), m.row(y0 + f * (y1 - y0)))) return false;
    }
    return true;
  };
  mode_ = Mode::Travel;
  double cx = x_, cy = y_;
  std::size_t k = 0;
  while (k < path.size()) {
    std::size_t far = k;
    for (std::size_t q = path.size(); q-- > k;) {
      if (clear_line(cx, cy, path[q].first, path[q].second)) {
        far = q;
        break;
      }
    }
    Action g;
    g.kind = Kind::Goto;
    g.tx = path[far].first;
    g.ty = path[far].second;
    queue_.push_back(g);
    cx = g.tx;
    cy = g.ty;
    k = far + 1;
  }
}

void Planner::watchdog() {
  if (covered_cells_ != covered_cells_at_progress_) {
    covered_cells_at_progress_ = covered_cells_;
    progress_s_ = in_.time_s;
    failed_plans_ = 0;
    return;
  }
  if (in_.time_s - progress_s_ < p_.stuck_s && failed_plans_ < 12) return;
  // No new floor for a long while, or travel that keeps failing: give the goal up.
  progress_s_ = in_.time_s;
  failed_plans_ = 0;
  const double gx = target_ ? target_->first : x_, gy = target_ ? target_->second : y_;
  FloorMap& m = *map_;
  const int k = static_cast<int>(std::ceil(cover_r_ / m.cell()));
  for (int dj = -k; dj <= k; ++dj)
    for (int di = -k; di <= k; ++di) m.abandon(m.col(gx) + di, m.row(gy) + dj);
  queue_.clear();
  last_.kind = Kind::Back;  // decide(): travel
  plan_travel();
}

void Planner::push_turn(double heading) {
  Action t;
  t.kind = Kind::Turn;
  t.heading = heading;
  queue_.push_back(t);
}

void Planner::push_strip(int dir, int reach_dir, double reach) {
  mode_ = Mode::Normal;
  side_wall_ = {false, false};
  Action s;
  s.kind = Kind::Strip;
  s.heading = dir > 0 ? 0.0 : kPi;
  s.dir = dir;
  s.hold = y_;
  s.tx = x_;
  s.reach_dir = reach_dir;
  s.reach = reach;
  push_turn(s.heading);
  queue_.push_back(s);
}

bool Planner::wall_behind_near(int dir) const {
  // Obstacle cells on the row behind a strip along dir, within corner_reach_m of the disc.
  const FloorMap& m = *map_;
  const double near = x_ - dir * p_.radius_m, far = near - dir * p_.corner_reach_m;
  for (int i = m.col(std::min(near, far)); i <= m.col(std::max(near, far)); ++i)
    for (int j = m.row(y_ - 0.5 * p_.radius_m); j <= m.row(y_ + 0.5 * p_.radius_m); ++j)
      if (m.has(i, j, FloorMap::kObstacle)) return true;
  return false;
}

bool Planner::room_back(int dir, int v, double y_next) const {
  // Somewhere along the strip just swept (up to 30 cm back), a shift to y_next has room.
  const double swept = std::abs(x_ - last_strip_x0_);
  for (double d = 2.0 * p_.radius_m; d <= std::min(swept, 0.3); d += 0.01)
    if (std::abs(shift_room(x_ - dir * d, v, y_next) - y_next) < 0.5 * map_->cell()) return true;
  return false;
}

double Planner::shift_room(double x, int v, double target_y) const {
  // Never into floor the map already knows the centre cannot reach (an obstacle seen within a
  // radius): the move would end against it, maybe at a corner no beam sees.
  const FloorMap& m = *map_;
  const double step = 0.5 * m.cell();
  const double clear = p_.radius_m - p_.shift_check_slack_m;
  // Cells farther across than r - shift_beside_m are a wall beside, slid along: a cell holds
  // its wall up to half a cell inside the free side, and IR noise scatters it more (cells of
  // the wall beside clipped shifts along it to a few millimetres).
  const double beside = p_.radius_m - p_.shift_beside_m;
  for (double y = y_ + v * 2.0 * m.cell(); (target_y - y) * v > 0.0; y += v * step)
    if (m.obstacle_within(x, y, clear, beside)) return y - v * step;
  return target_y;
}

void Planner::push_shift(int v, double target_y, int next_dir, double skip) {
  target_y = shift_room(x_, v, target_y);
  mode_ = Mode::Boundary;
  Action s;
  s.kind = Kind::Shift;
  s.heading = v * kPi / 2;
  s.dir = v;
  s.hold = x_;
  s.start = y_;
  s.target = target_y;
  // A skip ends at the last covered cell's centre: the floor is covered up to half a cell farther.
  s.limit = y_ + v * (max_spacing_ + (skip > 0.0 ? skip + 0.5 * map_->cell() : 0.0));
  s.next_dir = next_dir;
  push_turn(s.heading);
  queue_.push_back(s);
}

void Planner::add_landmark(LandmarkKind kind, double x, double y, EdgeKind via) {
  if (!landmarks_.empty()) {
    const int from = static_cast<int>(landmarks_.size()) - 1;
    edges_.push_back({from, from + 1, via, odo_distance_ - edge_start_distance_});
  }
  landmarks_.push_back({kind, x, y, true});
  edge_start_distance_ = odo_distance_;
}

void Planner::begin_subregion() {
  if (target_landmark_ >= 0) landmarks_[static_cast<std::size_t>(target_landmark_)].visited = true;
  target_landmark_ = -1;
  end_subregion();
  Subregion s;
  s.x_min_m = s.x_max_m = x_;
  s.y_min_m = s.y_max_m = y_;
  subregions_.push_back(s);
  subregion_cells0_ = covered_cells_;
}

void Planner::end_subregion() {
  if (subregions_.empty() || subregions_.back().state == SubregionState::Covered) return;
  Subregion& s = subregions_.back();
  s.state = SubregionState::Covered;
  s.area_m2 = (covered_cells_ - subregion_cells0_) * p_.cell_m * p_.cell_m;
  if (s.strips == 0) subregions_.pop_back();
}

}  // namespace coverd::planner
