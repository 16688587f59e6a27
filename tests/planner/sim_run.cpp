#include "tests/planner/sim_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "config/world.hpp"
#include "daemon/sim_run.hpp"
#include "khepera/odometry.hpp"

namespace coverd::testing {

namespace {

constexpr double kCell = 0.002;

double segment_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                        const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

bool inside(const config::Polygon& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[i];
    const auto& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

// Free and reachable masks of a world on the 2 mm grid.
struct Floor {
  int nx = 0, ny = 0;
  std::vector<char> free, reachable;
};

Floor make_floor(const config::World& w, double r) {
  Floor f;
  f.nx = static_cast<int>(std::ceil(w.width_m / kCell));
  f.ny = static_cast<int>(std::ceil(w.height_m / kCell));
  const std::size_t n = static_cast<std::size_t>(f.nx) * static_cast<std::size_t>(f.ny);
  f.free.assign(n, 0);
  f.reachable.assign(n, 0);
  std::vector<char> centre(n, 0);
  for (int j = 0; j < f.ny; ++j) {
    for (int i = 0; i < f.nx; ++i) {
      const Eigen::Vector2d p((i + 0.5) * kCell, (j + 0.5) * kCell);
      bool is_free = true;
      double clear = std::min({p.x(), p.y(), w.width_m - p.x(), w.height_m - p.y()});
      for (const auto& poly : w.obstacles) {
        if (inside(poly, p)) is_free = false;
        for (std::size_t k = 0; k < poly.size(); ++k)
          clear = std::min(clear, segment_distance(p, poly[k], poly[(k + 1) % poly.size()]));
      }
      const std::size_t idx = static_cast<std::size_t>(j) * static_cast<std::size_t>(f.nx) +
                              static_cast<std::size_t>(i);
      f.free[idx] = is_free ? 1 : 0;
      centre[idx] = is_free && clear >= r - 1e-9 ? 1 : 0;
    }
  }
  const int rc = static_cast<int>(std::ceil(r / kCell));
  for (int j = 0; j < f.ny; ++j)
    for (int i = 0; i < f.nx; ++i) {
      if (!centre[static_cast<std::size_t>(j * f.nx + i)]) continue;
      for (int dj = -rc; dj <= rc; ++dj)
        for (int di = -rc; di <= rc; ++di) {
          const int a = i + di, b = j + dj;
          if (a < 0 || b < 0 || a >= f.nx || b >= f.ny) continue;
          if (std::hypot(di, dj) * kCell > r) continue;
          const std::size_t idx = static_cast<std::size_t>(b * f.nx + a);
          if (f.free[idx]) f.reachable[idx] = 1;
        }
    }
  return f;
}

void stamp(std::vector<char>& covered, const Floor& f, double x, double y, double r) {
  const int i0 = std::max(0, static_cast<int>((x - r) / kCell));
  const int i1 = std::min(f.nx - 1, static_cast<int>((x + r) / kCell));
  const int j0 = std::max(0, static_cast<int>((y - r) / kCell));
  const int j1 = std::min(f.ny - 1, static_cast<int>((y + r) / kCell));
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i)
      if (std::hypot((i + 0.5) * kCell - x, (j + 0.5) * kCell - y) <= r)
        covered[static_cast<std::size_t>(j * f.nx + i)] = 1;
}

}  // namespace

RunResult run_world(const std::string& world_file, const emu::EmulatorParams& params,
                    double budget_s, unsigned seed) {
  const config::World world = config::load_world(world_file);
  const config::RobotParams robot;
  if (const char* s = std::getenv("COVERD_PLANNER_SEED"))
    seed = static_cast<unsigned>(std::atoi(s));
  emu::EmulatorParams ep = params;
  if (const char* s = std::getenv("COVERD_PLANNER_ODOMETRY_NOISE"))
    ep.odometry_noise = std::atof(s);
  emu::SimRobot sim(world, robot, ep, seed);
  khepera::Odometry odo(robot, {Eigen::Vector2d(world.start.x_m, world.start.y_m),
                                world.start.theta_deg * std::numbers::pi / 180.0});
  planner::Planner planner(planner_params(robot));
  const Floor floor = make_floor(world, robot.radius_m());
  std::vector<char> covered(floor.free.size(), 0);

  RunResult res;
  const auto t0 = std::chrono::steady_clock::now();
  constexpr double kDt = 0.02;
  const bool trace = std::getenv("COVERD_PLANNER_TRACE") != nullptr;
  long cycle = 0;
  while (sim.time_s() < budget_s) {
    odo.update(sim.counters());
    planner::Readings in;
    in.time_s = sim.time_s();
    in.x_m = odo.pose().position_m.x();
    in.y_m = odo.pose().position_m.y();
    in.theta_rad = odo.pose().theta_rad;
    in.ir = sim.proximity();
    const planner::WheelSpeeds w = planner.step(in);
    if (trace && (++cycle % 10 == 0 || planner.done())) {
      const planner::Snapshot s = planner.snapshot();
      std::printf(
          "t=%.2f true=(%.3f %.3f %.0f) est=(%.3f %.3f %.0f) mode=%d %s w=%d,%d "
          "ir=%d,%d,%d,%d,%d,%d\n",
          in.time_s, sim.pose().x_m, sim.pose().y_m, sim.pose().theta_rad * 57.3, s.x_m, s.y_m,
          s.theta_rad * 57.3, static_cast<int>(s.mode), s.action.c_str(), w.left, w.right, in.ir[0],
          in.ir[1], in.ir[2], in.ir[3], in.ir[4], in.ir[5]);
    }
    if (planner.done()) break;
    sim.set_speed(w.left, w.right);
    sim.step(kDt);
    stamp(covered, floor, sim.pose().x_m, sim.pose().y_m, robot.radius_m());
  }
  if (std::getenv("COVERD_PLANNER_GRID") != nullptr) {
    const planner::StripGrid& g = planner.grid();
    const int c0 = g.col_of(world.start.x_m) - 5;
    for (int r = g.row_of(world.height_m); r >= g.row_of(0.0); --r) {
      std::string line;
      for (int c = c0; c < c0 + 82; ++c) line += "0123456789abcdef"[g.at(r, c).no_edge];
      std::printf("%3d %s\n", r, line.c_str());
    }
    for (int r = g.row_of(world.height_m); r >= g.row_of(0.0); --r) {
      std::string line;
      for (int c = c0; c < c0 + 82; ++c) line += ".#X"[static_cast<int>(g.state(r, c))];
      std::printf("%3d %s\n", r, line.c_str());
    }
  }
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.done = planner.done();
  res.sim_s = sim.time_s();
  res.distance_m = odo.distance_m();
  res.contacts = sim.contacts();
  res.snapshot = planner.snapshot();
  double nf = 0, nr = 0, cf = 0, cr = 0;
  for (std::size_t k = 0; k < covered.size(); ++k) {
    nf += floor.free[k];
    nr += floor.reachable[k];
    cf += covered[k] && floor.free[k];
    cr += covered[k] && floor.reachable[k];
  }
  const double a = kCell * kCell;
  res.free_m2 = nf * a;
  res.reachable_m2 = nr * a;
  res.coverage_free = cf / nf;
  res.coverage_reachable = cr / nr;
  const double d_m = res.free_m2 / robot.diameter_m;
  res.efficiency = res.distance_m / (d_m * res.coverage_free);
  return res;
}

std::string describe(const std::string& name, const RunResult& r) {
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "%-12s done=%d C_free=%.2f%% C_reach=%.2f%% D_a=%.2f m E=%.3f sim=%.0f s "
                "wall=%.2f s contacts=%d landmarks=%zu subregions=%zu",
                name.c_str(), r.done ? 1 : 0, 100 * r.coverage_free, 100 * r.coverage_reachable,
                r.distance_m, r.efficiency, r.sim_s, r.wall_s, r.contacts,
                r.snapshot.landmarks.size(), r.snapshot.subregions.size());
  return buf;
}

}  // namespace coverd::testing
