// The planner's inspectable state: its graph (landmarks and the travels between them), its
// subregions (one per zigzag) and what its own map says is covered.
#include "planner/planner.hpp"

namespace coverd::planner {

Snapshot Planner::snapshot() const {
  Snapshot s;
  s.mode = mode_;
  s.done = done_;
  s.x_m = x_;
  s.y_m = y_;
  s.theta_rad = th_;
  s.spacing_m = spacing_;
  static constexpr const char* kNames[] = {"turn", "strip", "shift", "travel", "back"};
  if (!queue_.empty()) s.action = kNames[static_cast<int>(queue_.front().kind)];
  s.landmarks = landmarks_;
  s.edges = edges_;
  s.subregions = subregions_;
  s.stalls = stalls_;
  s.heading_fixes = heading_fixes_;
  s.curvature = curvature_;
  s.turn_scale = turn_scale_;
  s.ir_noise = ir_noise_ >= 0.0 ? ir_noise_ : p_.gap_noise_ref;
  const auto by = [this](Kind k) { return distance_by_kind_[static_cast<std::size_t>(k)]; };
  s.strip_m = by(Kind::Strip);
  s.shift_m = by(Kind::Shift);
  s.travel_m = by(Kind::Goto);
  s.other_m = by(Kind::Turn) + by(Kind::Back);
  if (map_) {
    const double cell2 = map_->cell() * map_->cell();
    s.covered_m2 = covered_cells_ * cell2;
    s.obstacle_m2 = map_->count(FloorMap::kObstacle) * cell2;
  }
  return s;
}

}  // namespace coverd::planner
