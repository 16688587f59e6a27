// Fuzz body for the world loader (config/world.hpp). The input is a world file's text. It
// either loads, or fails with an InputError that names the file and a key of the document (or
// the JSON's line and column); nothing else may escape. A loaded world is what its users
// (emulator, renderer, planner tests) rely on: a finite arena, the start strictly inside it and
// outside every obstacle, obstacles of at least 3 finite, distinct vertices, counter-clockwise.
// Written back with every obstacle as a polygon, it loads again to the same world.

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "config/world.hpp"
#include "fuzz_bodies.hpp"
#include "input_fuzz_common.hpp"

namespace {

using nlohmann::json;
using namespace coverd::config;
using coverd::fuzz::check_input_error;
using coverd::fuzz::kSource;

// Twice the signed area (shoelace), computed here rather than borrowed from the loader.
double shoelace(const Polygon& poly) {
  double sum = 0.0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d& p = poly[i];
    const Eigen::Vector2d& q = poly[(i + 1) % poly.size()];
    sum += p.x() * q.y() - q.x() * p.y();
  }
  return sum;
}

void check_obstacle(const Polygon& poly) {
  FUZZ_CHECK(poly.size() >= 3);
  for (std::size_t i = 0; i < poly.size(); ++i) {
    FUZZ_CHECK(std::isfinite(poly[i].x()) && std::isfinite(poly[i].y()));
    FUZZ_CHECK(poly[i] != poly[(i + 1) % poly.size()]);
  }
  FUZZ_CHECK(shoelace(poly) > 0.0);  // counter-clockwise, with an area
}

void check_world(const World& w) {
  FUZZ_CHECK(std::isfinite(w.width_m) && w.width_m > 0.0);
  FUZZ_CHECK(std::isfinite(w.height_m) && w.height_m > 0.0);
  FUZZ_CHECK(w.start.x_m > 0.0 && w.start.x_m < w.width_m);
  FUZZ_CHECK(w.start.y_m > 0.0 && w.start.y_m < w.height_m);
  FUZZ_CHECK(std::isfinite(w.start.theta_deg));
  for (const Polygon& poly : w.obstacles) check_obstacle(poly);
}

void check_round_trip(const World& w) {
  const json written = world_json(w);
  try {
    FUZZ_CHECK(world_json(parse_world(written, kSource)) == written);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "the written-back world does not load: %s\n", e.what());
    FUZZ_CHECK(!"round trip");
  }
}

void check_unknown_key(const json& doc) {
  json changed = doc;
  changed["zz_unknown"] = 1;
  try {
    parse_world(changed, kSource);
  } catch (const InputError& e) {
    FUZZ_CHECK(e.key() == "zz_unknown");
    return;
  }
  FUZZ_CHECK(!"an unknown key was accepted");
}

}  // namespace

int coverd_fuzz_world(const std::uint8_t* data, std::size_t size) {
  if (size > 1 << 16) return 0;  // the simple-polygon check is quadratic; keep runs fast
  const std::optional<json> doc = coverd::fuzz::parse_text(data, size);
  if (!doc) return 0;
  World w;
  try {
    w = parse_world(*doc, kSource);
  } catch (const InputError& e) {
    check_input_error(e, *doc, {"arena", "start"});
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "parse_world threw %s\n", e.what());
    FUZZ_CHECK(!"parse_world threw something else than an InputError");
  }
  check_world(w);
  check_round_trip(w);
  check_unknown_key(*doc);
  return 0;
}
