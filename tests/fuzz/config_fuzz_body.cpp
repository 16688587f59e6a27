// Fuzz body for the configuration loader (config/config.hpp). The input is a file's text. It
// either loads, or fails with an InputError that names the file and a key of the document (or
// the JSON's line and column); nothing else may escape. A loaded config holds values inside
// their documented ranges, and written back as JSON it loads again to the same config. An
// unknown key added to a loaded document is the error, named by its path.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "config/config.hpp"
#include "fuzz_bodies.hpp"
#include "input_fuzz_common.hpp"

namespace {

using nlohmann::json;
using namespace coverd::config;
using coverd::fuzz::check_input_error;
using coverd::fuzz::kSource;

const char* clock_name(EmulatorClock c) {
  return c == EmulatorClock::lockstep ? "lockstep" : "realtime";
}

const char* polarity_name(CameraPolarity p) {
  switch (p) {
    case CameraPolarity::darker:
      return "darker";
    case CameraPolarity::lighter:
      return "lighter";
    case CameraPolarity::absolute:
      break;
  }
  return "absolute";
}

json robot_json(const RobotParams& r) {
  json sensors = json::array();
  for (const IrSensorPose& s : r.ir_sensors)
    sensors.push_back({{"x_m", s.x_m}, {"y_m", s.y_m}, {"theta_deg", s.theta_deg}});
  return {{"diameter_m", r.diameter_m},
          {"wheel_base_m", r.wheel_base_m},
          {"mm_per_pulse", r.mm_per_pulse},
          {"ir_sensors", sensors}};
}

json camera_json(const CameraConfig& c) {
  json j = {{"source", c.source},
            {"map_size", c.map_size},
            {"reference", c.reference},
            {"threshold", c.threshold},
            {"polarity", polarity_name(c.polarity)},
            {"width", c.width},
            {"height", c.height},
            {"fps", c.fps},
            {"pixel_format", c.pixel_format},
            {"read_timeout_ms", c.read_timeout_ms},
            {"retry_ms", c.retry_ms}};
  if (c.corners) j["corners"] = *c.corners;
  return j;
}

// Every field of the config under its documented key: written independently of the loader.
json config_json(const Config& c) {
  const SerialConfig& s = c.serial;
  return {
      {"serial",
       {{"device", s.device},
        {"baud", s.baud},
        {"timeout_ms", s.timeout_ms},
        {"retries", s.retries},
        {"down_after_failures", s.down_after_failures},
        {"backoff_min_ms", s.backoff_min_ms},
        {"backoff_max_ms", s.backoff_max_ms},
        {"on_link_loss", s.pause_on_link_loss ? "pause" : "fail"},
        {"link_loss_timeout_s", s.link_loss_timeout_s}}},
      {"world", c.world},
      {"emulator",
       {{"clock", clock_name(c.emulator.clock)},
        {"speedup", c.emulator.speedup},
        {"dt_ms", c.emulator.dt_ms}}},
      {"camera", camera_json(c.camera)},
      {"arena", {{"width_m", c.arena.width_m}, {"height_m", c.arena.height_m}}},
      {"robot", robot_json(c.robot)},
      {"control", {{"socket", c.control_socket}, {"idle_timeout_ms", c.control_idle_timeout_ms}}},
      {"records", {{"dir", c.records_dir}}},
      {"http", {{"listen", c.http.listen}, {"token", c.http.token}}}};
}

bool finite_positive(double x) {
  return std::isfinite(x) && x > 0.0;
}

// The documented ranges, checked apart from the loader's own code.
void check_ranges(const Config& c) {
  constexpr std::array kBauds{9600, 19200, 38400, 57600, 115200};
  const SerialConfig& s = c.serial;
  FUZZ_CHECK(!s.device.empty());
  FUZZ_CHECK(std::find(kBauds.begin(), kBauds.end(), s.baud) != kBauds.end());
  FUZZ_CHECK(s.timeout_ms >= 1 && s.timeout_ms <= 10000);
  FUZZ_CHECK(s.retries >= 0 && s.retries <= 10);
  FUZZ_CHECK(s.down_after_failures >= 1 && s.down_after_failures <= 100);
  FUZZ_CHECK(s.backoff_min_ms >= 1 && s.backoff_min_ms <= s.backoff_max_ms);
  FUZZ_CHECK(finite_positive(s.link_loss_timeout_s) && s.link_loss_timeout_s <= 86400.0);
  FUZZ_CHECK(finite_positive(c.emulator.speedup) && c.emulator.speedup <= 10000.0);
  FUZZ_CHECK(c.emulator.dt_ms >= 1 && c.emulator.dt_ms <= 1000);
  const CameraConfig& cam = c.camera;
  FUZZ_CHECK(cam.source == "none" || cam.source == "sim" ||
             (cam.source.size() > 5 &&
              (cam.source.starts_with("v4l2:") || cam.source.starts_with("file:"))));
  if (cam.corners)
    for (const auto& p : *cam.corners) FUZZ_CHECK(std::isfinite(p[0]) && std::isfinite(p[1]));
  for (const int n : cam.map_size) FUZZ_CHECK(n >= 1 && n <= 8192);
  FUZZ_CHECK(cam.threshold >= 0 && cam.threshold <= 254);
  FUZZ_CHECK(cam.width >= 16 && cam.width <= 8192 && cam.height >= 16 && cam.height <= 8192);
  FUZZ_CHECK(finite_positive(cam.fps) && cam.fps <= 1000.0);
  FUZZ_CHECK(cam.pixel_format == "YUYV" || cam.pixel_format == "MJPG");
  FUZZ_CHECK(cam.read_timeout_ms >= 10 && cam.retry_ms >= 10);
  FUZZ_CHECK(finite_positive(c.arena.width_m) && finite_positive(c.arena.height_m));
  FUZZ_CHECK(finite_positive(c.robot.diameter_m) && finite_positive(c.robot.wheel_base_m) &&
             finite_positive(c.robot.mm_per_pulse));
  for (const IrSensorPose& p : c.robot.ir_sensors)
    FUZZ_CHECK(std::isfinite(p.x_m) && std::isfinite(p.y_m) && std::isfinite(p.theta_deg));
  FUZZ_CHECK(!c.control_socket.empty() && !c.records_dir.empty());
  FUZZ_CHECK(c.control_idle_timeout_ms >= 0);
  if (!c.http.listen.empty()) FUZZ_CHECK(c.http.listen.find(':') != std::string::npos);
}

// Written back, the config loads again to the same values.
void check_round_trip(const Config& c) {
  const json written = config_json(c);
  try {
    const Config again = parse_config(written, kSource);
    FUZZ_CHECK(config_json(again) == written);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "the written-back config does not load: %s\n", e.what());
    FUZZ_CHECK(!"round trip");
  }
}

// An unknown key in a section that the loader accepted is reported under that section's path.
void check_unknown_key(const json& doc, const std::string& section) {
  json changed = doc;
  std::string expected = "zz_unknown";
  if (section.empty()) {
    changed[expected] = 1;
  } else {
    if (!changed[section].is_object()) return;
    changed[section][expected] = 1;
    expected = section + "." + expected;
  }
  try {
    parse_config(changed, kSource);
  } catch (const InputError& e) {
    FUZZ_CHECK(e.key() == expected);
    return;
  }
  FUZZ_CHECK(!"an unknown key was accepted");
}

}  // namespace

int coverd_fuzz_config(const std::uint8_t* data, std::size_t size) {
  if (size > 1 << 16) return 0;  // a config file is small; longer inputs add nothing
  const std::optional<json> doc = coverd::fuzz::parse_text(data, size);
  if (!doc) return 0;
  Config c;
  try {
    c = parse_config(*doc, kSource);
  } catch (const InputError& e) {
    check_input_error(e, *doc);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "parse_config threw %s\n", e.what());
    FUZZ_CHECK(!"parse_config threw something else than an InputError");
  }
  FUZZ_CHECK(c.source == kSource);
  check_ranges(c);
  check_round_trip(c);
  for (const char* section :
       {"", "serial", "emulator", "camera", "arena", "robot", "control", "records", "http"})
    if (section[0] == '\0' || doc->contains(section)) check_unknown_key(*doc, section);
  return 0;
}
