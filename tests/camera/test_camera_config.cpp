// The camera keys of the configuration file (PRODUCT.md "Configuration") and their errors.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "camera/setup.hpp"
#include "config/config.hpp"
#include "config/error.hpp"

namespace coverd::config {
namespace {

using nlohmann::json;

TEST(CameraConfig, Defaults) {
  const Config c = parse_config(json::object(), "c.json");
  EXPECT_EQ(c.camera.threshold, 127);
  EXPECT_EQ(c.camera.polarity, CameraPolarity::absolute);
  EXPECT_DOUBLE_EQ(c.camera.max_change_percent, 10.0);
  EXPECT_EQ(c.camera.width, 640);
  EXPECT_EQ(c.camera.height, 480);
  EXPECT_DOUBLE_EQ(c.camera.fps, 25.0);
  EXPECT_EQ(c.camera.pixel_format, "YUYV");
  EXPECT_EQ(c.camera.read_timeout_ms, 2000);
  EXPECT_EQ(c.camera.retry_ms, 1000);
  EXPECT_EQ(c.camera.map_size, (std::array<int, 2>{512, 512}));
}

TEST(CameraConfig, EveryCameraKeyIsRead) {
  const Config c = parse_config(json::parse(R"({"camera": {
      "source": "v4l2:/dev/video1", "corners": [[1, 2], [30, 2], [30, 40], [1, 40]],
      "map_size": [300, 200], "reference": "/var/lib/coverd/ref.png", "threshold": 90,
      "polarity": "darker", "max_change_percent": 35.5, "width": 1280, "height": 720, "fps": 30, "pixel_format": "MJPG",
      "read_timeout_ms": 500, "retry_ms": 250}})"),
                                "c.json");
  EXPECT_EQ(c.camera.threshold, 90);
  EXPECT_EQ(c.camera.polarity, CameraPolarity::darker);
  EXPECT_DOUBLE_EQ(c.camera.max_change_percent, 35.5);
  EXPECT_EQ(c.camera.width, 1280);
  EXPECT_EQ(c.camera.height, 720);
  EXPECT_DOUBLE_EQ(c.camera.fps, 30);
  EXPECT_EQ(c.camera.pixel_format, "MJPG");
  EXPECT_EQ(c.camera.read_timeout_ms, 500);
  EXPECT_EQ(c.camera.retry_ms, 250);
  const camera::MapSettings s = camera::map_settings(c);
  EXPECT_EQ(s.map_w, 300);
  EXPECT_EQ(s.map_h, 200);
  EXPECT_EQ(s.threshold, 90);
  EXPECT_EQ(s.polarity, CameraPolarity::darker);
  EXPECT_DOUBLE_EQ(s.max_change_percent, 35.5);
  EXPECT_DOUBLE_EQ(s.corners[2].y(), 40);
}

struct Bad {
  const char* doc;
  const char* key;
};

TEST(CameraConfig, BadValuesNameTheirKey) {
  const Bad cases[] = {
      {R"({"camera": {"threshold": 255}})", "camera.threshold"},
      {R"({"camera": {"threshold": "127"}})", "camera.threshold"},
      {R"({"camera": {"polarity": "both"}})", "camera.polarity"},
      {R"({"camera": {"polarity": 1}})", "camera.polarity"},
      {R"({"camera": {"max_change_percent": 0}})", "camera.max_change_percent"},
      {R"({"camera": {"max_change_percent": 101}})", "camera.max_change_percent"},
      {R"({"camera": {"max_change_percent": "10"}})", "camera.max_change_percent"},
      {R"({"camera": {"width": 0}})", "camera.width"},
      {R"({"camera": {"fps": 0}})", "camera.fps"},
      {R"({"camera": {"pixel_format": "RGB3"}})", "camera.pixel_format"},
      {R"({"camera": {"read_timeout_ms": 1}})", "camera.read_timeout_ms"},
      {R"({"camera": {"retry_ms": -5}})", "camera.retry_ms"},
      {R"({"camera": {"map_size": [0, 512]}})", "camera.map_size[0]"},
      {R"({"camera": {"map_size": [512]}})", "camera.map_size"},
      {R"({"camera": {"corners": [[0, 0], [1, 0], [1, 1]]}})", "camera.corners"},
      {R"({"camera": {"corners": [[0, 0], [1, 0], [1, 1], [0, "1"]]}})", "camera.corners[3]"},
  };
  for (const auto& b : cases) {
    try {
      parse_config(json::parse(b.doc), "c.json");
      ADD_FAILURE() << b.doc << ": no error";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "c.json");
      EXPECT_EQ(e.key().rfind(b.key, 0), 0u) << b.doc << " -> " << e.what();
    }
  }
}

TEST(CameraConfig, MeasureNeedsCornersAndAConvexQuadrilateralInTheFrame) {
  const Config none = parse_config(json::object(), "c.json");
  try {
    camera::map_settings(none);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "camera.corners");
  }
  const Config crossed = parse_config(
      json::parse(R"({"camera": {"corners": [[10, 10], [100, 100], [100, 10], [10, 100]]}})"),
      "c.json");
  const camera::MapSettings s = camera::map_settings(crossed);
  try {
    camera::check_map_settings(s, {640, 480}, crossed);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "camera.corners");
    EXPECT_NE(std::string(e.what()).find("convex"), std::string::npos);
  }
}

}  // namespace
}  // namespace coverd::config
