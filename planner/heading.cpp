// Heading drift correction against the walls of a rectilinear tray. Three measurements, each
// the true heading relative to an axis-aligned wall, compared with what the planner believed
// over the same stretch:
//   - a wall beside, along a straight move: the side sensor's distance against travel (a long
//     baseline, so a precise angle);
//   - a wall ahead, while approaching it: the two front sensors' distance difference;
//   - the end wall behind, as a strip leaves it after a U-turn: the two rear sensors;
// and, learnt from them in the same Kalman filter as the heading, the wheels' two systematic
// errors: the curvature that unequal wheels give a path the encoders call straight (rad per
// metre) and the scale of every turn in place, both added back to the heading as it moves.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "planner/angle.hpp"
#include "planner/planner.hpp"

namespace coverd::planner {

using detail::kPi;
using detail::wrap;

void Planner::reset_heading_fits() {
  side_fit_ = {};
  hug_fit_ = {};
  front_fit_ = {};
  rear_fit_ = {};
  pending_side_ = {};
  run_fits_ = {};
}

void Planner::sample_headings(double axis) {
  // Sides: sensor 0 looks left, sensor 5 right; turning the robot by +phi (counter-clockwise)
  // brings a wall on the left nearer as it moves and one on the right farther.
  const double belief = wrap(th_ - axis);
  for (std::size_t k = 0; k < 2; ++k) {
    const int sensor = k == 0 ? 0 : 5;
    const int reading = in_.ir[static_cast<std::size_t>(sensor)];
    sample_hug(k, sensor, axis, belief);
    WallFit& f = side_fit_[k];
    if (reading < p_.heading_min_reading || reading > p_.heading_max_reading) {
      // The wall ended or came too near: a corner, not a straight wall. The fit just before
      // it may have seen the corner coming: it is dropped.
      f = WallFit{};
      pending_side_[k].reset();
      run_fits_[k] = 0;
      continue;
    }
    const double t = odo_distance_;
    const double d = side_wall_offset(sensor);
    if (f.line.n == 0) f.t0 = t;
    const double u = t - f.t0;
    f.line.add(u, d);
    const double sigma = ir_sigma(sensor);
    f.ss2 += sigma * sigma;
    f.sbelief += belief;
    f.lo = std::min(f.lo, belief);
    f.hi = std::max(f.hi, belief);
    if (u >= p_.heading_baseline_m) {
      finish_side_fit(k);
      f = WallFit{};
    }
  }
  // Ahead: the left front sensor (2) is farther from a wall square to the axis when turned by
  // +phi: d2 - d3 = lateral spacing x tan(phi).
  // A wall, not an obstacle's edge: the diagonal beams see it too, at like distances.
  const int r2 = in_.ir[2], r3 = in_.ir[3];
  const double d1 = ir_distance(1), d4 = ir_distance(4);
  // Met at an angle (a heading gone far off), the diagonal on the side turned away reads
  // farther: the wall still spans both beams, and the angle says which one.
  if (d1 < 0.035 && d4 < 0.035 && r2 >= p_.heading_min_reading && r3 >= p_.heading_min_reading &&
      r2 <= p_.heading_max_reading && r3 <= p_.heading_max_reading) {
    const double lateral = p_.ir_sensors[2].y_m - p_.ir_sensors[3].y_m;
    const double phi = std::atan((ir_distance(2) - ir_distance(3)) / lateral);
    const bool square = std::abs(d1 - d4) < 0.008;
    const bool oblique = std::abs(phi) >= 0.1 && std::abs(phi) < 0.4 && (d1 - d4) * phi > 0.0;
    if ((square && std::abs(phi) < 0.2) || oblique)
      add_angle_sample(front_fit_, phi, lateral, 2, 3, belief);
  }
  // Behind, as the strip leaves the end wall it started from (the turn onto the strip is where
  // wheels of the wrong mean size put the heading off): turned by +phi, the left rear sensor
  // (7) comes nearer a wall square behind, the right one (6) goes farther.
  const int r6 = in_.ir[6], r7 = in_.ir[7];
  if (rear_fit_.open && r6 >= p_.heading_min_reading && r7 >= p_.heading_min_reading &&
      r6 <= p_.heading_max_reading && r7 <= p_.heading_max_reading) {
    const double lateral = p_.ir_sensors[7].y_m - p_.ir_sensors[6].y_m;
    const double diff = ir_distance(6) - ir_distance(7);
    const double phi = std::atan(diff / lateral);
    if (std::abs(diff) < 0.005 && std::abs(phi) < 0.2)
      add_angle_sample(rear_fit_.fit, phi, lateral, 6, 7, belief);
  } else if (rear_fit_.open && rear_fit_.fit.n > 0 &&
             (r6 < p_.heading_min_reading || r7 < p_.heading_min_reading)) {
    // The wall behind fell out of the steep part of the curve: done. (Readings above the band,
    // as the turn onto the strip settles beside the wall, are skipped, not an end.)
    finish_rear_fit();
  }
}

void Planner::add_angle_sample(FrontFit& fit, double phi, double lateral, int a, int b,
                               double belief) {
  // Near saturation a reading says little about the distance: such samples weigh little.
  const double sa = ir_sigma(a), sb = ir_sigma(b);
  const double w = lateral * lateral / (sa * sa + sb * sb);
  ++fit.n;
  fit.sw += w;
  fit.sphi += w * phi;
  fit.sbelief += w * belief;
}

bool Planner::wall_behind_spans(int dir) const {
  // The rear fit needs a wall across both rear beams, with a margin: the corner of a face the
  // shift went along, in one beam and not the other, reads as an angle (7 degrees off, on a
  // block touching the side wall) and bends the whole strip.
  const FloorMap& m = *map_;
  const double reach = std::max(std::abs(p_.ir_sensors[6].y_m), std::abs(p_.ir_sensors[7].y_m)) +
                       p_.rear_span_margin_m;
  for (const double s : {-reach, reach}) {
    bool found = false;
    for (int out = 0; out < 2 && !found; ++out) {
      const int j = m.row(y_ + s + (s > 0.0 ? out : -out) * m.cell());
      for (double d = p_.radius_m - m.cell(); d <= p_.radius_m + 0.03 && !found; d += m.cell())
        found = m.has(m.col(x_ - dir * d), j, FloorMap::kObstacle);
    }
    if (!found) return false;
  }
  return true;
}

void Planner::finish_rear_fit() {
  const FrontFit& f = rear_fit_.fit;
  if (f.n >= 4) {
    // A U-turn puts the heading off by its turn-scale error only: an angle far beyond what the
    // heading's uncertainty allows is an obstacle's corner in one rear beam, not the wall.
    const double error = (f.sphi - f.sbelief) / f.sw, variance = 1.0 / f.sw;
    const bool implausible = error * error > 9.0 * (heading_cov_[0] + variance) &&
                             std::abs(error) > p_.rear_max_error_rad;
    if (!implausible) apply_heading_fix(error, variance);
  }
  rear_fit_ = {};
}

void Planner::finish_side_fit(std::size_t k) {
  WallFit& f = side_fit_[k];
  const double n = f.line.n;
  const double var = f.line.var_u();
  // Only along a steady heading: while the robot steers, the sensor ahead of the centre swings
  // sideways and the fit would read that as an angle.
  const bool steady = f.hi - f.lo < p_.heading_steady_rad;
  if (f.line.n >= 8 && steady && var > 0.0 && std::sqrt(var) * 3.4 >= 0.5 * p_.heading_baseline_m) {
    const double slope = f.line.cov() / var;
    // A straight wall lies on a line: what the line leaves unexplained is sensor noise only.
    if (f.line.residual(slope) > p_.heading_residual_m * p_.heading_residual_m) {
      f = WallFit{};
      return;
    }
    const double phi = (k == 0 ? -1.0 : 1.0) * std::atan(slope);
    // The slope's variance: the readings' over the spread of travel they were taken at.
    const double variance = (f.ss2 / n) / (n * var);
    // Only fits inside a run of them along one wall count: the first may have begun at a
    // corner and the last may end at one, so each waits for the next to confirm it.
    if (std::abs(phi) < 0.15) {
      if (pending_side_[k] && run_fits_[k] >= 2)
        apply_heading_fix(pending_side_[k]->error, pending_side_[k]->variance);
      pending_side_[k] = PendingFix{phi - f.sbelief / n, variance};
      ++run_fits_[k];
    }
  }
  f = WallFit{};
}

void Planner::sample_hug(std::size_t k, int sensor, double axis, double belief) {
  HugFit& h = hug_fit_[k];
  if (in_.ir[static_cast<std::size_t>(sensor)] >= p_.hug_reading &&
      std::abs(belief) < p_.hug_max_belief_rad) {
    if (h.line.n == 0) h.s0 = odo_distance_;
    // Along a straight wall across y the believed y follows the distance measured to it: the
    // wall's place is taken over the hug's first centimetres, then the believed drift across is
    // put right as it happens, so the map's swath along the wall stays straight.
    const double side = (k == 0 ? 1.0 : -1.0) * (std::cos(axis) > 0.0 ? 1.0 : -1.0);
    const double clear =
        std::abs(p_.ir_sensors[static_cast<std::size_t>(sensor)].y_m) + ir_distance(sensor);
    if (h.holding) {
      apply_cross_fix(h.wall_y - side * clear);
    } else {
      h.wall_sum += y_ + side * clear;
      ++h.wall_n;
      if (odo_distance_ - h.s0 >= p_.hug_place_m) {
        h.holding = true;
        h.wall_y = h.wall_sum / h.wall_n;
      }
    }
    const double u = odo_distance_ - h.s0;
    h.line.add(u, belief);
    h.misses = 0;
    if (u >= p_.hug_baseline_m) {
      finish_hug_fit(k);  // one fix per baseline; the hold goes on
      h.holding = true;
    }
  } else if (h.line.n > 0 && ++h.misses > p_.hug_max_misses) {
    finish_hug_fit(k);  // the wall ended or fell back: a lone noisy reading does not end it
    h.holding = false;
  }
}

void Planner::apply_cross_fix(double measured_y) {
  // The believed y moves a share of the way to where a hugged wall puts it each cycle, which
  // smooths the readings' noise. With the heading fixes, the only writes to the pose besides
  // the odometry's own (track_pose).
  y_ += p_.hug_y_gain * (measured_y - y_);
}

void Planner::finish_hug_fit(std::size_t k) {
  // Hugging a straight wall the robot was driven along it: its true heading stayed the axis's
  // (to the hug range over the travel), so the believed heading's drift meanwhile is the error.
  // The belief is fitted against travel and taken at the end, where the error now is. Along
  // the first strip, before any fix, this is what teaches the curvature.
  HugFit& h = hug_fit_[k];
  if (h.line.n >= 10) {
    const double var_u = h.line.var_u();
    const double length = odo_distance_ - h.s0;
    if (length >= p_.hug_baseline_m && var_u > 0.0) {
      const double slope = h.line.cov() / var_u;
      const double belief_end = h.line.mean_v() + slope * (length - h.line.mean_u());
      const double range2 = p_.hug_range_m * p_.hug_range_m;
      apply_heading_fix(-belief_end, 2.0 * range2 / 12.0 / (length * length) + 1e-6);
    }
  }
  const HugFit kept = h;
  h = HugFit{};
  h.holding = kept.holding;
  h.wall_y = kept.wall_y;
}

void Planner::finish_front_fit(double strip_length) {
  const FrontFit& f = front_fit_;
  if (f.n >= 4) {
    const double error = (f.sphi - f.sbelief) / f.sw;
    const double noise2 = 1.0 / f.sw;
    apply_heading_fix(error, noise2);
    // How far off its line a strip may have run: the heading error found at its end over its
    // length. The strips' spacing keeps that much more overlap (none with exact odometry).
    // The error measured is the true one plus the fit's own noise: only the part beyond that
    // noise is drift.
    const double drift = std::sqrt(std::max(0.0, error * error - noise2)) * strip_length;
    drift_m_ = 0.7 * drift_m_ + 0.3 * drift;
    spacing_ = max_spacing_ - std::clamp(p_.drift_overlap * drift_m_, 0.0, p_.max_extra_overlap_m);
  }
  front_fit_ = {};
}

void Planner::predict_heading(double ds, double dth) {
  // heading += dth (1 + turn scale) + curvature ds: the wheels' errors feed the heading's
  // uncertainty as the robot drives and turns, plus the random walk of the wheels.
  auto& p = heading_cov_;
  const double p01 = p[1] + ds * p[3] + dth * p[4];
  const double p02 = p[2] + ds * p[4] + dth * p[5];
  p[0] += ds * (p[1] + p01) + dth * (p[2] + p02) + p_.heading_walk_rad2_per_m * std::abs(ds) +
          p_.heading_turn_rad2_per_rad * std::abs(dth);
  p[1] = p01;
  p[2] = p02;
}

void Planner::apply_heading_fix(double error, double variance) {
  // error: true minus believed heading, measured with the given variance. A Kalman update of
  // the heading and, through their covariance with it, of the curvature and the turn scale: a
  // strip's length teaches the curvature, a U-turn the turn scale.
  auto& p = heading_cov_;
  // An error far beyond what both variances allow: the heading is worse than believed (a
  // slip, a bump); believe the heading that uncertain.
  if (error * error > 9.0 * (p[0] + variance)) p[0] = error * error;
  // Never more than max_heading_gain of the error at once: the measurement is then taken as
  // that much noisier.
  const double r = std::max(variance, p[0] * (1.0 - p_.max_heading_gain) / p_.max_heading_gain);
  const double s = p[0] + r;
  const double k0 = p[0] / s, k1 = p[1] / s, k2 = p[2] / s;
  th_ = wrap(th_ + k0 * error);
  curvature_ = std::clamp(curvature_ + k1 * error, -p_.max_curvature, p_.max_curvature);
  turn_scale_ = std::clamp(turn_scale_ + k2 * error, -p_.max_turn_scale, p_.max_turn_scale);
  const double p0 = p[0], p1 = p[1], p2 = p[2];
  p = {p0 - k0 * p0, p1 - k0 * p1, p2 - k0 * p2, p[3] - k1 * p1, p[4] - k1 * p2, p[5] - k2 * p2};
  ++heading_fixes_;
}

}  // namespace coverd::planner
