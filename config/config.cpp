#include "config/config.hpp"

#include <arpa/inet.h>
#include <sys/un.h>

#include <algorithm>
#include <array>
#include <cctype>

#include "config/error.hpp"
#include "config/json_reader.hpp"

namespace coverd::config {

namespace {

using detail::ObjectReader;
using detail::Reader;

constexpr std::array<int, 5> kBauds{9600, 19200, 38400, 57600, 115200};

void read_serial(const Reader& r, SerialConfig& s) {
  ObjectReader o = r.object();
  const auto device = o.optional("device");
  const auto baud = o.optional("baud");
  const auto timeout = o.optional("timeout_ms");
  const auto retries = o.optional("retries");
  const auto down = o.optional("down_after_failures");
  const auto backoff_min = o.optional("backoff_min_ms");
  const auto backoff_max = o.optional("backoff_max_ms");
  const auto on_link_loss = o.optional("on_link_loss");
  const auto link_loss_timeout = o.optional("link_loss_timeout_s");
  o.finish();

  if (device) s.device = device->non_empty_string();
  if (baud) {
    const char* expected = "one of 9600, 19200, 38400, 57600, 115200";
    if (!baud->json().is_number()) baud->fail(expected);
    s.baud = baud->integer();
    if (std::find(kBauds.begin(), kBauds.end(), s.baud) == kBauds.end()) baud->fail(expected);
  }
  if (timeout) s.timeout_ms = timeout->integer(1, 10000);
  if (retries) s.retries = retries->integer(0, 10);
  if (down) s.down_after_failures = down->integer(1, 100);
  if (backoff_min) s.backoff_min_ms = backoff_min->integer(1, 600000);
  if (backoff_max) s.backoff_max_ms = backoff_max->integer(1, 600000);
  if (on_link_loss) {
    const char* expected = "\"pause\" or \"fail\"";
    if (!on_link_loss->json().is_string()) on_link_loss->fail(expected);
    const std::string policy = on_link_loss->string();
    if (policy != "pause" && policy != "fail") on_link_loss->fail(expected);
    s.pause_on_link_loss = policy == "pause";
  }
  if (link_loss_timeout) s.link_loss_timeout_s = link_loss_timeout->number_in(0.0, 86400.0);
  if (s.backoff_min_ms > s.backoff_max_ms) {
    const std::string expected = "serial.backoff_min_ms <= serial.backoff_max_ms; got " +
                                 std::to_string(s.backoff_min_ms) + " > " +
                                 std::to_string(s.backoff_max_ms);
    throw InputError(r.source(), backoff_max ? "serial.backoff_max_ms" : "serial.backoff_min_ms",
                     "expected " + expected);
  }
}

void read_emulator(const Reader& r, EmulatorConfig& e) {
  ObjectReader o = r.object();
  const auto clock = o.optional("clock");
  const auto speedup = o.optional("speedup");
  const auto dt = o.optional("dt_ms");
  o.finish();

  if (clock) {
    if (!clock->json().is_string()) clock->fail("\"realtime\" or \"lockstep\"");
    const std::string c = clock->string();
    if (c == "realtime") {
      e.clock = EmulatorClock::realtime;
    } else if (c == "lockstep") {
      e.clock = EmulatorClock::lockstep;
    } else {
      clock->fail("\"realtime\" or \"lockstep\"");
    }
  }
  if (speedup) e.speedup = speedup->number_in(0.0, 10000.0);
  if (dt) e.dt_ms = dt->integer(1, 1000);
}

bool valid_source(const std::string& s) {
  if (s == "none" || s == "sim") return true;
  for (const std::string_view prefix : {"v4l2:", "file:"}) {
    if (s.size() > prefix.size() && s.compare(0, prefix.size(), prefix) == 0) return true;
  }
  return false;
}

void read_camera(const Reader& r, CameraConfig& c) {
  ObjectReader o = r.object();
  const auto source = o.optional("source");
  const auto corners = o.optional("corners");
  const auto map_size = o.optional("map_size");
  const auto reference = o.optional("reference");
  const auto threshold = o.optional("threshold");
  const auto polarity = o.optional("polarity");
  const auto max_change = o.optional("max_change_percent");
  const auto width = o.optional("width");
  const auto height = o.optional("height");
  const auto fps = o.optional("fps");
  const auto pixel_format = o.optional("pixel_format");
  const auto read_timeout = o.optional("read_timeout_ms");
  const auto retry = o.optional("retry_ms");
  o.finish();

  if (source) {
    const char* expected = "\"none\", \"sim\", \"v4l2:DEVICE\" or \"file:PATH\"";
    if (!source->json().is_string()) source->fail(expected);
    c.source = source->string();
    if (!valid_source(c.source)) source->fail(expected);
  }
  if (corners) {
    corners->array("4 pixel points [[x0, y0], [x1, y1], [x2, y2], [x3, y3]]", 4, 4);
    std::array<std::array<double, 2>, 4> pts{};
    for (std::size_t i = 0; i < pts.size(); ++i) pts[i] = corners->at(i).point();
    c.corners = pts;
  }
  if (map_size) {
    map_size->array("[W, H], two integers in 1..8192", 2, 2);
    c.map_size = {map_size->at(0).integer(1, 8192), map_size->at(1).integer(1, 8192)};
  }
  if (reference) c.reference = reference->string();
  if (threshold) c.threshold = threshold->integer(0, 254);
  if (polarity) {
    const char* expected = "\"absolute\", \"darker\" or \"lighter\"";
    if (!polarity->json().is_string()) polarity->fail(expected);
    const std::string p = polarity->string();
    if (p == "absolute") {
      c.polarity = CameraPolarity::absolute;
    } else if (p == "darker") {
      c.polarity = CameraPolarity::darker;
    } else if (p == "lighter") {
      c.polarity = CameraPolarity::lighter;
    } else {
      polarity->fail(expected);
    }
  }
  if (max_change) c.max_change_percent = max_change->number_in(0.0, 100.0);
  if (width) c.width = width->integer(16, 8192);
  if (height) c.height = height->integer(16, 8192);
  if (fps) c.fps = fps->number_in(0.0, 1000.0);
  if (pixel_format) {
    const char* expected = "\"YUYV\" or \"MJPG\"";
    if (!pixel_format->json().is_string()) pixel_format->fail(expected);
    c.pixel_format = pixel_format->string();
    if (c.pixel_format != "YUYV" && c.pixel_format != "MJPG") pixel_format->fail(expected);
  }
  if (read_timeout) c.read_timeout_ms = read_timeout->integer(10, 60000);
  if (retry) c.retry_ms = retry->integer(10, 60000);
}

void read_arena(const Reader& r, ArenaConfig& a) {
  ObjectReader o = r.object();
  const auto width = o.optional("width_m");
  const auto height = o.optional("height_m");
  o.finish();
  if (width) a.width_m = width->positive();
  if (height) a.height_m = height->positive();
}

IrSensorPose read_ir_sensor(const Reader& r) {
  ObjectReader o = r.object();
  const Reader x = o.required("x_m", "a number");
  const Reader y = o.required("y_m", "a number");
  const Reader theta = o.required("theta_deg", "a number");
  o.finish();
  return {x.number(), y.number(), theta.number()};
}

// A single-key section such as {"socket": "..."}.
void read_single_string(const Reader& r, std::string_view key, std::string& out) {
  ObjectReader o = r.object();
  const auto value = o.optional(key);
  o.finish();
  if (value) out = value->non_empty_string();
}

// A relative path in the file is taken from the file's folder, not from the working directory
// (which is / under systemd): the file then means the same wherever it is read from.
std::string from_folder(const std::string& path, const std::filesystem::path& folder) {
  if (path.empty() || folder.empty() || std::filesystem::path(path).is_absolute()) return path;
  return (folder / path).lexically_normal().string();
}

void read_control(const Reader& r, Config& c, const std::filesystem::path& folder) {
  ObjectReader o = r.object();
  const auto socket = o.optional("socket");
  const auto idle_timeout = o.optional("idle_timeout_ms");
  const auto max_clients = o.optional("max_clients");
  o.finish();
  if (socket) {
    c.control_socket = from_folder(socket->non_empty_string(), folder);
    // A Unix socket's path must fit sockaddr_un with its NUL; too long, binding would fail at
    // start with only "File name too long".
    constexpr std::size_t kMaxPath = sizeof(sockaddr_un::sun_path) - 1;
    if (c.control_socket.size() > kMaxPath)
      socket->fail_message("a socket path of at most " + std::to_string(kMaxPath) +
                           " bytes (a Unix socket's limit); this one has " +
                           std::to_string(c.control_socket.size()));
  }
  if (idle_timeout) c.control_idle_timeout_ms = idle_timeout->integer(0, 3600000);
  if (max_clients) c.control_max_clients = max_clients->integer(1, 1024);
}

bool valid_host(const std::string& host) {
  if (host == "localhost") return true;
  unsigned char address[16];
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    return ::inet_pton(AF_INET6, host.substr(1, host.size() - 2).c_str(), address) == 1;
  return ::inet_pton(AF_INET, host.c_str(), address) == 1;
}

bool valid_listen(const std::string& s) {
  const auto colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0) return false;
  const std::string port = s.substr(colon + 1);
  if (port.empty() || port.size() > 5) return false;
  if (!std::all_of(port.begin(), port.end(), [](char ch) { return ch >= '0' && ch <= '9'; })) {
    return false;
  }
  return std::stoi(port) <= 65535 && valid_host(s.substr(0, colon));
}

void read_http(const Reader& r, HttpConfig& http) {
  ObjectReader o = r.object();
  const auto listen = o.optional("listen");
  const auto token = o.optional("token");
  o.finish();
  if (listen) {
    const char* expected =
        "\"HOST:PORT\" (HOST an IPv4 address, [an IPv6 address] or localhost; PORT 0..65535, 0 "
        "for any free port), or \"\" for off";
    if (!listen->json().is_string()) listen->fail(expected);
    http.listen = listen->string();
    if (!http.listen.empty() && !valid_listen(http.listen)) listen->fail(expected);
  }
  if (token) {
    const char* expected = "a string of 16..256 letters, digits or -._~ (or \"\" for a random one)";
    if (!token->json().is_string()) token->fail(expected);
    http.token = token->string();
    const bool ok = std::all_of(http.token.begin(), http.token.end(), [](char ch) {
      return std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' || ch == '.' || ch == '_' ||
             ch == '~';
    });
    if (!http.token.empty() && (!ok || http.token.size() < 16 || http.token.size() > 256))
      token->fail(expected);
  }
}

}  // namespace

RobotParams parse_robot_params(const nlohmann::json& obj, const std::string& source,
                               const std::string& key_prefix) {
  RobotParams p;
  ObjectReader o = Reader(obj, source, key_prefix).object();
  const auto diameter = o.optional("diameter_m");
  const auto wheel_base = o.optional("wheel_base_m");
  const auto mm_per_pulse = o.optional("mm_per_pulse");
  const auto sensors = o.optional("ir_sensors");
  o.finish();

  if (diameter) p.diameter_m = diameter->positive();
  if (wheel_base) p.wheel_base_m = wheel_base->positive();
  if (mm_per_pulse) p.mm_per_pulse = mm_per_pulse->positive();
  if (sensors) {
    sensors->array("an array of exactly 8 sensors {\"x_m\", \"y_m\", \"theta_deg\"}", 8, 8);
    for (std::size_t i = 0; i < p.ir_sensors.size(); ++i) {
      p.ir_sensors[i] = read_ir_sensor(sensors->at(i));
    }
  }
  return p;
}

Config parse_config(const nlohmann::json& doc, const std::string& source) {
  Config c;
  c.source = source;
  const std::filesystem::path folder = std::filesystem::path(source).parent_path();
  ObjectReader top = Reader(doc, source, "").object();
  const auto serial = top.optional("serial");
  const auto world = top.optional("world");
  const auto emulator = top.optional("emulator");
  const auto camera = top.optional("camera");
  const auto arena = top.optional("arena");
  const auto robot = top.optional("robot");
  const auto control = top.optional("control");
  const auto records = top.optional("records");
  const auto http = top.optional("http");
  const auto comment = top.optional("comment");
  top.finish();

  if (comment) comment->string();
  if (serial) read_serial(*serial, c.serial);
  if (world) c.world = from_folder(world->string(), folder);
  if (emulator) read_emulator(*emulator, c.emulator);
  if (camera) read_camera(*camera, c.camera);
  if (arena) read_arena(*arena, c.arena);
  if (robot) c.robot = parse_robot_params(robot->json(), source, robot->path());
  if (control) read_control(*control, c, folder);
  if (records) {
    read_single_string(*records, "dir", c.records_dir);
    c.records_dir = from_folder(c.records_dir, folder);
  }
  c.camera.reference = from_folder(c.camera.reference, folder);
  if (c.camera.source.starts_with("file:"))
    c.camera.source = "file:" + from_folder(c.camera.source.substr(5), folder);
  if (http) read_http(*http, c.http);
  return c;
}

Config load_config(const std::filesystem::path& path) {
  return parse_config(detail::read_json_file(path), path.string());
}

}  // namespace coverd::config
