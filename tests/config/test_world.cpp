#include <gtest/gtest.h>

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "config/error.hpp"
#include "config/world.hpp"
#include "polygon_area.hpp"

namespace coverd::config {
namespace {

using nlohmann::json;
using test_geometry::signed_area;

json valid_world() {
  return json::parse(R"({
    "name": "test",
    "comment": "a valid world",
    "arena": {"width_m": 0.75, "height_m": 0.5},
    "obstacles": [ {"rect": [0.30, 0.20, 0.10, 0.10]},
                   {"polygon": [[0.5, 0.3], [0.6, 0.3], [0.55, 0.4]]} ],
    "start": {"x_m": 0.035, "y_m": 0.035, "theta_deg": 90}
  })");
}

TEST(World, ParsesValidWorld) {
  const World w = parse_world(valid_world(), "w.json");
  EXPECT_EQ(w.name, "test");
  EXPECT_DOUBLE_EQ(w.width_m, 0.75);
  EXPECT_DOUBLE_EQ(w.height_m, 0.5);
  ASSERT_EQ(w.obstacles.size(), 2u);
  const Polygon& rect = w.obstacles[0];
  ASSERT_EQ(rect.size(), 4u);
  EXPECT_EQ(rect[0], Eigen::Vector2d(0.30, 0.20));
  EXPECT_EQ(rect[1], Eigen::Vector2d(0.30 + 0.10, 0.20));
  EXPECT_EQ(rect[2], Eigen::Vector2d(0.30 + 0.10, 0.20 + 0.10));
  EXPECT_EQ(rect[3], Eigen::Vector2d(0.30, 0.20 + 0.10));
  EXPECT_EQ(w.obstacles[1].size(), 3u);
  for (const auto& p : w.obstacles) EXPECT_GT(signed_area(p), 0.0);
  EXPECT_DOUBLE_EQ(w.start.x_m, 0.035);
  EXPECT_DOUBLE_EQ(w.start.y_m, 0.035);
  EXPECT_DOUBLE_EQ(w.start.theta_deg, 90.0);
}

TEST(World, OptionalKeysMayBeAbsent) {
  json doc = valid_world();
  doc.erase("name");
  doc.erase("comment");
  doc.erase("obstacles");
  const World w = parse_world(doc, "w.json");
  EXPECT_EQ(w.name, "");
  EXPECT_TRUE(w.obstacles.empty());
}

TEST(World, ClockwisePolygonIsReversed) {
  json doc = valid_world();
  doc["obstacles"] = json::parse(R"([{"polygon": [[0.5, 0.3], [0.55, 0.4], [0.6, 0.3]]}])");
  const World w = parse_world(doc, "w.json");
  ASSERT_EQ(w.obstacles.size(), 1u);
  EXPECT_GT(signed_area(w.obstacles[0]), 0.0);
  EXPECT_EQ(w.obstacles[0][0], Eigen::Vector2d(0.6, 0.3));
}

TEST(World, ObstaclesMayTouchEachOtherAndLeaveTheArena) {
  json doc = valid_world();
  doc["obstacles"] = json::parse(R"([{"rect": [0.0, 0.3, 0.2, 0.1]},
                                      {"rect": [0.2, 0.3, 0.2, 0.1]},
                                      {"rect": [0.6, 0.4, 0.5, 0.5]},
                                      {"polygon": [[-0.1, -0.1], [0.01, -0.1], [-0.1, 0.01]]}])");
  EXPECT_EQ(parse_world(doc, "w.json").obstacles.size(), 4u);
}

TEST(World, TheRobotMustFitAtTheStart) {
  const double r = 0.0265;
  const auto check = [r](double x, double y) {
    json doc = valid_world();
    doc["start"] = {{"x_m", x}, {"y_m", y}, {"theta_deg", 0}};
    check_start_clearance(parse_world(doc, "w.json"), r, "w.json");
  };
  EXPECT_NO_THROW(check(0.035, 0.035));
  EXPECT_NO_THROW(check(r, 0.2));                 // touching the wall
  EXPECT_NO_THROW(check(0.35, 0.30 + 0.10 + r));  // touching the block's top face
  const auto message = [&check](double x, double y) {
    try {
      check(x, y);
    } catch (const InputError& e) {
      EXPECT_EQ(e.key(), "start");
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(0.01, 0.2).find("0.01 m from the arena's wall"), std::string::npos)
      << message(0.01, 0.2);
  EXPECT_NE(message(0.74, 0.2).find("the arena's wall"), std::string::npos);
  // 20 mm below the rect's bottom face, nearer it than the top wall.
  EXPECT_NE(message(0.35, 0.18).find("0.02 m from obstacles[0]"), std::string::npos)
      << message(0.35, 0.18);
  // Beside the triangle's slanted edge.
  EXPECT_NE(message(0.56, 0.30 - 0.01).find("obstacles[1]"), std::string::npos)
      << message(0.56, 0.29);
}

TEST(World, ConcavePolygonIsAccepted) {
  json doc = valid_world();
  doc["obstacles"] =
      json::parse(R"([{"polygon": [[0.4, 0.1], [0.6, 0.1], [0.6, 0.3], [0.5, 0.2], [0.4, 0.3]]}])");
  EXPECT_EQ(parse_world(doc, "w.json").obstacles.at(0).size(), 5u);
}

struct BadWorld {
  std::string label;
  std::function<void(json&)> mutate;
  std::string key;
  std::string message_part;
};

void PrintTo(const BadWorld& c, std::ostream* os) {
  *os << c.label;
}

class BadWorldTest : public ::testing::TestWithParam<BadWorld> {};

TEST_P(BadWorldTest, NamesTheKey) {
  json doc = valid_world();
  GetParam().mutate(doc);
  try {
    parse_world(doc, "bad.json");
    FAIL() << "accepted: " << doc.dump();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "bad.json");
    EXPECT_EQ(e.key(), GetParam().key) << e.what();
    EXPECT_NE(std::string(e.what()).find(GetParam().key), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(GetParam().message_part), std::string::npos) << e.what();
  }
}

void set(json& doc, const std::string& pointer, const char* text) {
  doc[json::json_pointer(pointer)] = json::parse(text);
}

const BadWorld kBadWorlds[] = {
    {"not_an_object", [](json& d) { d = json::array(); }, "",
     "expected an object; got an empty array"},
    {"unknown_top_key", [](json& d) { d["walls"] = 1; }, "walls",
     "unknown key; expected one of: name, comment, arena, obstacles, start"},
    {"unknown_obstacle_key", [](json& d) { set(d, "/obstacles/1/colour", "\"red\""); },
     "obstacles[1].colour", "unknown key; expected one of: rect, polygon"},
    {"unknown_arena_key", [](json& d) { set(d, "/arena/depth_m", "1"); }, "arena.depth_m",
     "unknown key"},
    {"unknown_start_key", [](json& d) { set(d, "/start/z_m", "1"); }, "start.z_m", "unknown key"},
    {"missing_arena", [](json& d) { d.erase("arena"); }, "arena", "got nothing"},
    {"missing_width", [](json& d) { d["arena"].erase("width_m"); }, "arena.width_m",
     "expected a number > 0; got nothing"},
    {"missing_start", [](json& d) { d.erase("start"); }, "start", "got nothing"},
    {"obstacle_outside", [](json& d) { set(d, "/obstacles/0/rect", "[1.0, 1.0, 0.2, 0.1]"); },
     "obstacles[0]", "lies wholly outside it"},
    {"arena_too_wide", [](json& d) { set(d, "/arena/width_m", "100"); }, "arena.width_m",
     "at most 3 (metres); got the number 100"},
    {"arena_too_high", [](json& d) { set(d, "/arena/height_m", "3.5"); }, "arena.height_m",
     "at most 3"},
    {"missing_theta", [](json& d) { d["start"].erase("theta_deg"); }, "start.theta_deg",
     "got nothing"},
    {"name_not_string", [](json& d) { d["name"] = 3; }, "name",
     "expected a string; got the number 3"},
    {"comment_not_string", [](json& d) { d["comment"] = json::array(); }, "comment",
     "expected a string; got an empty array"},
    {"width_string", [](json& d) { set(d, "/arena/width_m", "\"0.75\""); }, "arena.width_m",
     "expected a number > 0; got the string \"0.75\""},
    {"width_zero", [](json& d) { set(d, "/arena/width_m", "0"); }, "arena.width_m",
     "expected a number > 0; got the number 0"},
    {"height_negative", [](json& d) { set(d, "/arena/height_m", "-1.5"); }, "arena.height_m",
     "got the number -1.5"},
    {"height_nan", [](json& d) { d["arena"]["height_m"] = std::nan(""); }, "arena.height_m",
     "expected a number > 0"},
    {"arena_array", [](json& d) { set(d, "/arena", "[0.75, 0.75]"); }, "arena",
     "expected an object; got an array of 2 elements"},
    {"obstacles_object", [](json& d) { set(d, "/obstacles", "{}"); }, "obstacles",
     "expected an array of obstacles; got an object"},
    {"obstacle_not_object", [](json& d) { set(d, "/obstacles/0", "[1, 2, 3, 4]"); }, "obstacles[0]",
     "expected an object"},
    {"obstacle_empty", [](json& d) { set(d, "/obstacles/0", "{}"); }, "obstacles[0]",
     "exactly one of \"rect\" or \"polygon\"; got neither"},
    {"obstacle_both", [](json& d) { set(d, "/obstacles/1/rect", "[0.1, 0.1, 0.1, 0.1]"); },
     "obstacles[1]", "got both"},
    {"rect_3_numbers", [](json& d) { set(d, "/obstacles/0/rect", "[0.3, 0.2, 0.1]"); },
     "obstacles[0].rect", "expected an array of 4 numbers [x, y, w, h]; got an array of 3"},
    {"rect_negative_width", [](json& d) { set(d, "/obstacles/0/rect", "[0.3, 0.2, -0.1, 0.1]"); },
     "obstacles[0].rect[2]", "expected a number > 0; got the number -0.1"},
    {"rect_zero_height", [](json& d) { set(d, "/obstacles/0/rect", "[0.3, 0.2, 0.1, 0]"); },
     "obstacles[0].rect[3]", "expected a number > 0"},
    {"rect_string_element", [](json& d) { set(d, "/obstacles/0/rect", "[0.3, \"a\", 0.1, 0.1]"); },
     "obstacles[0].rect[1]", "expected a number; got the string \"a\""},
    {"rect_object", [](json& d) { set(d, "/obstacles/0/rect", "{\"x\": 0}"); }, "obstacles[0].rect",
     "got an object"},
    {"polygon_2_points",
     [](json& d) { set(d, "/obstacles/1/polygon", "[[0.5, 0.3], [0.6, 0.3]]"); },
     "obstacles[1].polygon", "expected an array of at least 3 points"},
    {"polygon_bad_point",
     [](json& d) { set(d, "/obstacles/1/polygon", "[[0.5, 0.3], [0.6], [0.55, 0.4]]"); },
     "obstacles[1].polygon[1]", "expected a point [x, y] of 2 numbers; got an array of 1 element"},
    {"polygon_point_bool",
     [](json& d) { set(d, "/obstacles/1/polygon", "[[0.5, 0.3], [0.6, true], [0.55, 0.4]]"); },
     "obstacles[1].polygon[1][1]", "expected a number; got the boolean true"},
    {"polygon_bow_tie",
     [](json& d) {
       set(d, "/obstacles/1/polygon", "[[0.5, 0.3], [0.6, 0.4], [0.6, 0.3], [0.5, 0.4]]");
     },
     "obstacles[1].polygon", "self-intersecting"},
    {"polygon_self_touching",
     [](json& d) {
       set(d, "/obstacles/1/polygon",
           "[[0.4, 0.1], [0.6, 0.1], [0.5, 0.2], [0.6, 0.3], [0.4, 0.3], [0.5, 0.2]]");
     },
     "obstacles[1].polygon", "self-intersecting"},
    {"polygon_collinear",
     [](json& d) { set(d, "/obstacles/1/polygon", "[[0.5, 0.3], [0.6, 0.3], [0.7, 0.3]]"); },
     "obstacles[1].polygon", "non-zero area"},
    // Found by fuzz_world: a rect so thin that it has no area next to its corner's coordinates
    // (the same points as a polygon were refused).
    {"rect_width_lost", [](json& d) { set(d, "/obstacles/0/rect", "[1, 0.1, 1e-17, 0.1]"); },
     "obstacles[0].rect", "non-zero area"},
    {"rect_width_vanishing", [](json& d) { set(d, "/obstacles/0/rect", "[0, 0, 2e-62, 0.2]"); },
     "obstacles[0].rect", "non-zero area"},
    {"rect_beyond_double", [](json& d) { set(d, "/obstacles/0/rect", "[1e308, 0.1, 1e308, 1]"); },
     "obstacles[0].rect", "range of a double"},
    {"polygon_area_beyond_double",
     [](json& d) {
       set(d, "/obstacles/1/polygon", "[[-1e308, -1e308], [1e308, -1e308], [0, 1e308]]");
     },
     "obstacles[1].polygon", "range of a double"},
    {"polygon_repeated_point",
     [](json& d) {
       set(d, "/obstacles/1/polygon", "[[0.5, 0.3], [0.6, 0.3], [0.55, 0.4], [0.5, 0.3]]");
     },
     "obstacles[1].polygon[0]", "repeats point 3"},
    {"start_outside_x", [](json& d) { set(d, "/start/x_m", "0.8"); }, "start.x_m",
     "inside the arena"},
    {"start_outside_y", [](json& d) { set(d, "/start/y_m", "-0.01"); }, "start.y_m",
     "inside the arena"},
    {"start_on_wall", [](json& d) { set(d, "/start/y_m", "0.5"); }, "start.y_m",
     "inside the arena"},
    {"start_in_rect",
     [](json& d) {
       set(d, "/start/x_m", "0.35");
       set(d, "/start/y_m", "0.25");
     },
     "start", "inside obstacles[0]"},
    {"start_in_polygon",
     [](json& d) {
       set(d, "/start/x_m", "0.55");
       set(d, "/start/y_m", "0.32");
     },
     "start", "inside obstacles[1]"},
    {"start_on_obstacle_edge",
     [](json& d) {
       set(d, "/start/x_m", "0.30");
       set(d, "/start/y_m", "0.25");
     },
     "start", "inside obstacles[0]"},
    {"start_theta_string", [](json& d) { set(d, "/start/theta_deg", "\"0\""); }, "start.theta_deg",
     "expected a number; got the string \"0\""},
    {"start_null", [](json& d) { d["start"] = nullptr; }, "start", "expected an object; got null"},
};

INSTANTIATE_TEST_SUITE_P(World, BadWorldTest, ::testing::ValuesIn(kBadWorlds),
                         [](const auto& test) { return test.param.label; });

}  // namespace
}  // namespace coverd::config
