#pragma once
// A tray layout: the arena, its obstacles and the robot's start pose (PRODUCT.md, "World file").
// Plain data; shared by the emulator, `coverd sim`, the renderer and the demo. Never read by
// the planner.

#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>

namespace coverd::config {

// A simple polygon in metres, vertices counter-clockwise (rects and polygons from the file are
// normalised to this orientation at load time).
using Polygon = std::vector<Eigen::Vector2d>;

struct WorldPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double theta_deg = 0.0;  // counter-clockwise from +x towards +y
  double theta_rad() const { return theta_deg * std::numbers::pi / 180.0; }
};

struct World {
  std::string name;                // "name", optional
  double width_m = 0.0;            // "arena.width_m", > 0
  double height_m = 0.0;           // "arena.height_m", > 0
  std::vector<Polygon> obstacles;  // "obstacles": [{"rect": [x,y,w,h]} | {"polygon": [[x,y],...]}]
  WorldPose start;                 // "start"
};

// Parse and validate a world; `source` names the file in error messages. Throws InputError
// naming the key path (e.g. "obstacles[1].polygon[2]") and what was expected.
World parse_world(const nlohmann::json& doc, const std::string& source);
// Read, parse and validate a world file. Throws InputError (unreadable file, bad JSON with its
// line and column, or a validation failure).
World load_world(const std::filesystem::path& path);
// A robot of `radius_m` at the world's start must clear the walls and every obstacle
// (touching is allowed): a start where its body overlaps one gives no reachable floor and
// figures that mean nothing. Throws InputError(source, "start") naming what is in the way.
void check_start_clearance(const World& world, double radius_m, const std::string& source);
// The world as a world file's JSON (obstacles as polygons): parse_world reads it back.
nlohmann::json world_json(const World& world);

// Whether p lies inside the polygon (crossing number; points on an edge may fall either way).
bool contains(const Polygon& polygon, const Eigen::Vector2d& p);

}  // namespace coverd::config
