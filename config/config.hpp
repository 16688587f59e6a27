#pragma once
// The daemon's configuration (/etc/coverd/coverd.json, PRODUCT.md "Configuration"): one struct,
// every field with its default and the JSON key that sets it. Unknown keys and values of the
// wrong type are errors naming the key path.

#include <array>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "config/robot_params.hpp"

namespace coverd::config {

enum class EmulatorClock { realtime, lockstep };

struct SerialConfig {
  std::string device = "emulator";  // serial.device: a tty path, or "emulator" (replay mode)
  int baud = 38400;                 // serial.baud: 9600, 19200, 38400, 57600 or 115200
  int timeout_ms = 100;             // serial.timeout_ms: one command's reply deadline
  int retries = 3;                  // serial.retries: extra attempts after a failed command
  int down_after_failures = 3;      // serial.down_after_failures: failed commands in a row
  int backoff_min_ms = 100;         // serial.backoff_min_ms: first reconnect delay
  int backoff_max_ms = 5000;        // serial.backoff_max_ms: reconnect delay cap
  bool pause_on_link_loss = true;   // serial.on_link_loss: "pause" (true) or "fail" (false)
  double link_loss_timeout_s = 30;  // serial.link_loss_timeout_s: longest pause before failing
};

struct EmulatorConfig {
  EmulatorClock clock = EmulatorClock::realtime;  // emulator.clock: "realtime" | "lockstep"
  double speedup = 1.0;                           // emulator.speedup: > 0
  int dt_ms = 10;                                 // emulator.dt_ms: lockstep step per H
};

// Which difference with the reference counts as the robot (eq. 2): |frame - reference|, or
// only a robot darker (reference - frame) or lighter (frame - reference) than the floor.
enum class CameraPolarity { absolute, darker, lighter };

struct CameraConfig {
  std::string source = "sim";  // camera.source: "v4l2:/dev/videoN", "file:PATH", "sim", "none"
  std::optional<std::array<std::array<double, 2>, 4>> corners;  // camera.corners (pixels)
  std::array<int, 2> map_size{512, 512};                        // camera.map_size [W, H]
  std::string reference;                                        // camera.reference (path)
  int threshold = 127;  // camera.threshold: eq. (3), the robot where the difference exceeds it
  CameraPolarity polarity = CameraPolarity::absolute;  // camera.polarity
  // camera.max_change_percent: a frame differing from the reference over more of the map than
  // this is no robot (a light, auto-exposure, a knock): it is left out of the map.
  double max_change_percent = 10;
  int width = 640;                    // camera.width: V4L2 frame size, pixels
  int height = 480;                   // camera.height
  double fps = 25.0;                  // camera.fps: V4L2 frame rate
  std::string pixel_format = "YUYV";  // camera.pixel_format: "YUYV" | "MJPG"
  int read_timeout_ms = 2000;  // camera.read_timeout_ms: no frame for this long = camera down
  int retry_ms = 1000;         // camera.retry_ms: wait before reopening a lost camera
};

struct ArenaConfig {
  double width_m = 0.75;   // arena.width_m
  double height_m = 0.75;  // arena.height_m
};

// http.*: the live page, /events, /map.png and Prometheus /metrics (PRODUCT.md).
struct HttpConfig {
  // "HOST:PORT" ("" = off). HOST: an IPv4 address, [an IPv6 address] or localhost; port 0
  // takes any free port (logged, and in `status`).
  std::string listen;
  // Whoever shows this (Authorization: Bearer TOKEN) may start and stop runs from the page.
  // "" = a fresh random token at each daemon start, handed to allowed socket peers by the
  // `dashboard` method (coverctl dashboard).
  std::string token;
};

struct Config {
  std::filesystem::path source;  // the file this was read from ("" for defaults)
  SerialConfig serial;
  // world: the tray as a world file: replay mode's world, and D_m's floor for a real robot
  // without a camera ("" = the built-in paper tray, whose start pose a real robot's runs take;
  // D_m then comes from the camera alone).
  std::string world;
  EmulatorConfig emulator;
  CameraConfig camera;
  ArenaConfig arena;
  RobotParams robot;                                        // robot.*
  std::string control_socket = "/run/coverd/control.sock";  // control.socket
  std::string records_dir = "/var/lib/coverd/runs";         // records.dir
  HttpConfig http;                                          // http.*
  // control.idle_timeout_ms: a client that has not sent one complete request this long after
  // connecting is closed (0 = never); subscribers may then stay silent for good.
  int control_idle_timeout_ms = 10000;
  int control_max_clients = 64;  // control.max_clients: connections served at once
};

// Parse a configuration document; `source` names the file in messages. Throws InputError.
Config parse_config(const nlohmann::json& doc, const std::string& source);
// Read and parse a configuration file. Throws InputError.
Config load_config(const std::filesystem::path& path);
// Parse the "robot" object alone (shared by the config file and tools' --robot files).
RobotParams parse_robot_params(const nlohmann::json& obj, const std::string& source,
                               const std::string& key_prefix);

}  // namespace coverd::config
