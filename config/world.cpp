#include "config/world.hpp"

#include <algorithm>
#include <cmath>

#include "config/error.hpp"
#include "config/json_reader.hpp"

namespace coverd::config {

namespace {

using detail::format_number;
using detail::ObjectReader;
using detail::Reader;

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

int sign(double v) {
  return (v > 0.0) - (v < 0.0);
}

// p is collinear with segment ab; is it within the segment's bounding box?
bool within(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
  return std::min(a.x(), b.x()) <= p.x() && p.x() <= std::max(a.x(), b.x()) &&
         std::min(a.y(), b.y()) <= p.y() && p.y() <= std::max(a.y(), b.y());
}

bool on_segment(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& p) {
  return cross(a, b, p) == 0.0 && within(a, b, p);
}

// Closed segments ab and cd share at least one point.
bool segments_meet(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c,
                   const Eigen::Vector2d& d) {
  const int d1 = sign(cross(a, b, c));
  const int d2 = sign(cross(a, b, d));
  const int d3 = sign(cross(c, d, a));
  const int d4 = sign(cross(c, d, b));
  if (d1 * d2 < 0 && d3 * d4 < 0) return true;
  return (d1 == 0 && within(a, b, c)) || (d2 == 0 && within(a, b, d)) ||
         (d3 == 0 && within(c, d, a)) || (d4 == 0 && within(c, d, b));
}

double twice_signed_area(const Polygon& poly) {
  double sum = 0.0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const auto& p = poly[i];
    const auto& q = poly[(i + 1) % poly.size()];
    sum += p.x() * q.y() - q.x() * p.y();
  }
  return sum;
}

// Inside or on the boundary.
bool covers(const Polygon& poly, const Eigen::Vector2d& p) {
  bool inside = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const auto& a = poly[j];
    const auto& b = poly[i];
    if (on_segment(a, b, p)) return true;
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y())) {
      inside = !inside;
    }
  }
  return inside;
}

// Twice the signed area of a rect or a polygon read at `r`, checked to be finite and to stand
// out of the rounding noise of the coordinates: only then are the orientation and every later
// area and crossing test sound. A rect's w or h lost next to its x or y fails here too.
double checked_area2(const Reader& r, const Polygon& poly) {
  double extent = 0.0;
  for (const auto& p : poly) extent = std::max({extent, std::abs(p.x()), std::abs(p.y())});
  const double area2 = twice_signed_area(poly);
  if (!std::isfinite(area2)) {
    r.fail_message(
        "expected coordinates small enough for the area to be computed; got an "
        "area beyond the range of a double");
  }
  if (std::abs(area2) <= 1e-12 * extent * extent) {
    r.fail_message("expected an obstacle with non-zero area; got all points on one line");
  }
  return area2;
}

Polygon read_rect(const Reader& r) {
  r.array("an array of 4 numbers [x, y, w, h]", 4, 4);
  const double x = r.at(0).number();
  const double y = r.at(1).number();
  const double w = r.at(2).positive();
  const double h = r.at(3).positive();
  Polygon poly{{x, y}, {x + w, y}, {x + w, y + h}, {x, y + h}};
  checked_area2(r, poly);
  return poly;
}

Polygon read_polygon(const Reader& r) {
  const std::size_t n = r.array("an array of at least 3 points [[x, y], ...]", 3);
  Polygon poly;
  poly.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto p = r.at(i).point();
    poly.emplace_back(p[0], p[1]);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t next = (i + 1) % n;
    if (poly[i] == poly[next]) {
      r.at(next).fail_message("expected a point distinct from its predecessor; point " +
                              std::to_string(next) + " repeats point " + std::to_string(i));
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 2; j < n; ++j) {
      if (i == 0 && j == n - 1) continue;  // adjacent through the closing edge
      if (segments_meet(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n])) {
        r.fail_message("expected a simple polygon; got edges " + std::to_string(i) + " and " +
                       std::to_string(j) + " crossing (a self-intersecting polygon)");
      }
    }
  }
  if (checked_area2(r, poly) < 0.0) std::reverse(poly.begin(), poly.end());
  return poly;
}

Polygon read_obstacle(const Reader& r) {
  ObjectReader o = r.object();
  const auto rect = o.optional("rect");
  const auto polygon = o.optional("polygon");
  o.finish();
  if (rect && polygon) {
    r.fail_message("expected exactly one of \"rect\" or \"polygon\"; got both");
  }
  if (rect) return read_rect(*rect);
  if (polygon) return read_polygon(*polygon);
  r.fail_message("expected exactly one of \"rect\" or \"polygon\"; got neither");
}

void read_start(const Reader& r, World& world) {
  ObjectReader o = r.object();
  const Reader x = o.required("x_m", "a number");
  const Reader y = o.required("y_m", "a number");
  const Reader theta = o.required("theta_deg", "a number");
  o.finish();
  world.start.x_m = x.number();
  world.start.y_m = y.number();
  world.start.theta_deg = theta.number();
  if (!(world.start.x_m > 0.0 && world.start.x_m < world.width_m)) {
    x.fail("a number inside the arena, > 0 and < arena.width_m (" + format_number(world.width_m) +
           ")");
  }
  if (!(world.start.y_m > 0.0 && world.start.y_m < world.height_m)) {
    y.fail("a number inside the arena, > 0 and < arena.height_m (" + format_number(world.height_m) +
           ")");
  }
  const Eigen::Vector2d p(world.start.x_m, world.start.y_m);
  for (std::size_t i = 0; i < world.obstacles.size(); ++i) {
    if (covers(world.obstacles[i], p)) {
      r.fail_message("expected a start outside every obstacle; got (" + format_number(p.x()) +
                     ", " + format_number(p.y()) + ") inside obstacles[" + std::to_string(i) + "]");
    }
  }
}

}  // namespace

World parse_world(const nlohmann::json& doc, const std::string& source) {
  World world;
  const Reader root(doc, source, "");
  ObjectReader top = root.object();
  const auto name = top.optional("name");
  const auto comment = top.optional("comment");
  const Reader arena = top.required("arena", "an object {\"width_m\", \"height_m\"}");
  const auto obstacles = top.optional("obstacles");
  const Reader start = top.required("start", "an object {\"x_m\", \"y_m\", \"theta_deg\"}");
  top.finish();

  if (name) world.name = name->string();
  if (comment) comment->string();

  ObjectReader arena_keys = arena.object();
  const Reader width = arena_keys.required("width_m", "a number > 0");
  const Reader height = arena_keys.required("height_m", "a number > 0");
  arena_keys.finish();
  world.width_m = width.positive();
  world.height_m = height.positive();
  // Trays for a robot of a few centimetres: the planner maps 1.5 m around its start, and the
  // tools' true coverage is a 1 mm grid (a 100 m arena asked for 1e10 cells).
  constexpr double kMaxSide = 3.0;
  const std::string at_most = "a number > 0 and at most " + format_number(kMaxSide) + " (metres)";
  if (world.width_m > kMaxSide) width.fail(at_most);
  if (world.height_m > kMaxSide) height.fail(at_most);

  if (obstacles) {
    const std::size_t n = obstacles->array("an array of obstacles", 0);
    world.obstacles.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Reader r = obstacles->at(i);
      world.obstacles.push_back(read_obstacle(r));
      // Touching or crossing the arena's edge is fine; wholly beyond it is most likely a slip
      // of units or of the arena's size, and would be dropped without a word.
      Eigen::Vector2d lo = world.obstacles.back()[0], hi = lo;
      for (const auto& p : world.obstacles.back()) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      if (hi.x() < 0.0 || hi.y() < 0.0 || lo.x() > world.width_m || lo.y() > world.height_m)
        r.fail_message("expected an obstacle that reaches the arena (0..arena.width_m, " +
                       format_number(world.width_m) + ", by 0..arena.height_m, " +
                       format_number(world.height_m) + "); this one lies wholly outside it");
    }
  }

  read_start(start, world);
  return world;
}

void check_start_clearance(const World& world, double radius_m, const std::string& source) {
  const Eigen::Vector2d p(world.start.x_m, world.start.y_m);
  // Clearances below the radius by less than this are touching, as rounding leaves it.
  constexpr double kTouch = 1e-9;
  std::string what;
  double clearance =
      std::min(std::min(p.x(), world.width_m - p.x()), std::min(p.y(), world.height_m - p.y()));
  if (clearance < radius_m - kTouch) what = "the arena's wall";
  for (std::size_t i = 0; i < world.obstacles.size(); ++i) {
    const Polygon& poly = world.obstacles[i];
    for (std::size_t k = 0, j = poly.size() - 1; k < poly.size(); j = k++) {
      const Eigen::Vector2d ab = poly[k] - poly[j];
      const double t = std::clamp((p - poly[j]).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
      const double d = (p - (poly[j] + t * ab)).norm();
      if (d < radius_m - kTouch && d < clearance) {
        clearance = d;
        what = "obstacles[" + std::to_string(i) + "]";
      }
    }
  }
  if (what.empty()) return;
  throw InputError(source, "start",
                   "expected a start where the robot (radius " + format_number(radius_m) +
                       " m) clears the walls and obstacles; got (" + format_number(p.x()) + ", " +
                       format_number(p.y()) + "), " +
                       format_number(std::round(clearance * 1e4) / 1e4) + " m from " + what);
}

World load_world(const std::filesystem::path& path) {
  World world = parse_world(detail::read_json_file(path), path.string());
  // A world without "name" goes by its file's (logs, status and summaries name it).
  if (world.name.empty()) world.name = path.stem().string();
  return world;
}

bool contains(const Polygon& polygon, const Eigen::Vector2d& p) {
  bool in = false;
  for (std::size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

nlohmann::json world_json(const World& w) {
  nlohmann::json obstacles = nlohmann::json::array();
  for (const Polygon& poly : w.obstacles) {
    nlohmann::json points = nlohmann::json::array();
    for (const Eigen::Vector2d& p : poly) points.push_back({p.x(), p.y()});
    obstacles.push_back({{"polygon", points}});
  }
  return {
      {"name", w.name},
      {"arena", {{"width_m", w.width_m}, {"height_m", w.height_m}}},
      {"obstacles", obstacles},
      {"start", {{"x_m", w.start.x_m}, {"y_m", w.start.y_m}, {"theta_deg", w.start.theta_deg}}}};
}

}  // namespace coverd::config
