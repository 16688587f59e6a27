#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "config/config.hpp"
#include "config/error.hpp"

namespace coverd::config {
namespace {

using nlohmann::json;

TEST(Config, EmptyDocumentGivesDefaults) {
  const Config c = parse_config(json::object(), "c.json");
  EXPECT_EQ(c.source, "c.json");
  EXPECT_EQ(c.serial.device, "emulator");
  EXPECT_EQ(c.serial.baud, 38400);
  EXPECT_EQ(c.serial.timeout_ms, 100);
  EXPECT_EQ(c.serial.retries, 3);
  EXPECT_EQ(c.serial.down_after_failures, 3);
  EXPECT_EQ(c.serial.backoff_min_ms, 100);
  EXPECT_EQ(c.serial.backoff_max_ms, 5000);
  EXPECT_EQ(c.world, "");
  EXPECT_EQ(c.emulator.clock, EmulatorClock::realtime);
  EXPECT_DOUBLE_EQ(c.emulator.speedup, 1.0);
  EXPECT_EQ(c.emulator.dt_ms, 10);
  EXPECT_EQ(c.camera.source, "sim");
  EXPECT_FALSE(c.camera.corners.has_value());
  EXPECT_EQ(c.camera.map_size, (std::array<int, 2>{512, 512}));
  EXPECT_EQ(c.camera.reference, "");
  EXPECT_DOUBLE_EQ(c.arena.width_m, 0.75);
  EXPECT_DOUBLE_EQ(c.arena.height_m, 0.75);
  EXPECT_DOUBLE_EQ(c.robot.diameter_m, 0.053);
  EXPECT_DOUBLE_EQ(c.robot.ir_sensors[2].x_m, 0.025);
  EXPECT_EQ(c.control_socket, "/run/coverd/control.sock");
  EXPECT_EQ(c.control_idle_timeout_ms, 10000);
  EXPECT_EQ(c.control_max_clients, 64);
  EXPECT_EQ(c.records_dir, "/var/lib/coverd/runs");
  EXPECT_EQ(c.http.listen, "");
}

TEST(Config, EmptySectionsGiveDefaults) {
  const json doc = json::parse(R"({"serial": {}, "emulator": {}, "camera": {}, "arena": {},
      "robot": {}, "control": {}, "records": {}, "http": {}, "comment": "ignored"})");
  const Config c = parse_config(doc, "c.json");
  EXPECT_EQ(c.serial.baud, 38400);
  EXPECT_EQ(c.control_socket, "/run/coverd/control.sock");
}

TEST(Config, EveryKeyIsRead) {
  json sensors = json::array();
  for (int i = 0; i < 8; ++i)
    sensors.push_back({{"x_m", 0.01 * i}, {"y_m", -0.01}, {"theta_deg", 10 * i}});
  json doc = json::parse(R"({
    "comment": "all keys",
    "serial": {"device": "/dev/ttyUSB0", "baud": 115200, "timeout_ms": 250, "retries": 0,
               "down_after_failures": 5, "backoff_min_ms": 50, "backoff_max_ms": 50},
    "world": "/usr/share/coverd/worlds/paper-tray.json",
    "emulator": {"clock": "lockstep", "speedup": 20.5, "dt_ms": 5},
    "camera": {"source": "v4l2:/dev/video2", "corners": [[10, 20], [630.5, 22], [600, 470], [15, 460]],
               "map_size": [256, 128], "reference": "/var/lib/coverd/ref.png"},
    "arena": {"width_m": 1.2, "height_m": 0.9},
    "robot": {"diameter_m": 0.055, "wheel_base_m": 0.052, "mm_per_pulse": 0.1},
    "control": {"socket": "/tmp/c.sock", "idle_timeout_ms": 2500, "max_clients": 8},
    "records": {"dir": "/tmp/runs"},
    "http": {"listen": "127.0.0.1:8080"}
  })");
  doc["robot"]["ir_sensors"] = sensors;
  const Config c = parse_config(doc, "c.json");
  EXPECT_EQ(c.serial.device, "/dev/ttyUSB0");
  EXPECT_EQ(c.serial.baud, 115200);
  EXPECT_EQ(c.serial.timeout_ms, 250);
  EXPECT_EQ(c.serial.retries, 0);
  EXPECT_EQ(c.serial.down_after_failures, 5);
  EXPECT_EQ(c.serial.backoff_min_ms, 50);
  EXPECT_EQ(c.serial.backoff_max_ms, 50);
  EXPECT_EQ(c.world, "/usr/share/coverd/worlds/paper-tray.json");
  EXPECT_EQ(c.emulator.clock, EmulatorClock::lockstep);
  EXPECT_DOUBLE_EQ(c.emulator.speedup, 20.5);
  EXPECT_EQ(c.emulator.dt_ms, 5);
  EXPECT_EQ(c.camera.source, "v4l2:/dev/video2");
  ASSERT_TRUE(c.camera.corners.has_value());
  EXPECT_DOUBLE_EQ((*c.camera.corners)[1][0], 630.5);
  EXPECT_DOUBLE_EQ((*c.camera.corners)[3][1], 460.0);
  EXPECT_EQ(c.camera.map_size, (std::array<int, 2>{256, 128}));
  EXPECT_EQ(c.camera.reference, "/var/lib/coverd/ref.png");
  EXPECT_DOUBLE_EQ(c.arena.width_m, 1.2);
  EXPECT_DOUBLE_EQ(c.arena.height_m, 0.9);
  EXPECT_DOUBLE_EQ(c.robot.diameter_m, 0.055);
  EXPECT_DOUBLE_EQ(c.robot.wheel_base_m, 0.052);
  EXPECT_DOUBLE_EQ(c.robot.mm_per_pulse, 0.1);
  EXPECT_DOUBLE_EQ(c.robot.ir_sensors[7].x_m, 0.07);
  EXPECT_DOUBLE_EQ(c.robot.ir_sensors[7].theta_deg, 70.0);
  EXPECT_EQ(c.control_socket, "/tmp/c.sock");
  EXPECT_EQ(c.control_idle_timeout_ms, 2500);
  EXPECT_EQ(c.control_max_clients, 8);
  EXPECT_EQ(c.records_dir, "/tmp/runs");
  EXPECT_EQ(c.http.listen, "127.0.0.1:8080");
}

struct Accepted {
  std::string label;
  std::string doc;
};

void PrintTo(const Accepted& c, std::ostream* os) {
  *os << c.doc;
}

class AcceptedConfigTest : public ::testing::TestWithParam<Accepted> {};

TEST_P(AcceptedConfigTest, Parses) {
  EXPECT_NO_THROW(parse_config(json::parse(GetParam().doc), "c.json")) << GetParam().doc;
}

const Accepted kAccepted[] = {
    {"baud_9600", R"({"serial": {"baud": 9600}})"},
    {"baud_as_integral_double", R"({"serial": {"baud": 19200.0}})"},
    {"baud_57600", R"({"serial": {"baud": 57600}})"},
    {"timeout_bounds",
     R"({"serial": {"timeout_ms": 10000, "retries": 10, "down_after_failures": 100}})"},
    {"speedup_integer", R"({"emulator": {"speedup": 10000, "clock": "realtime", "dt_ms": 1000}})"},
    {"camera_none", R"({"camera": {"source": "none"}})"},
    {"camera_file", R"({"camera": {"source": "file:/tmp/run.mkv"}})"},
    {"map_size_max", R"({"camera": {"map_size": [8192, 1]}})"},
    {"http_off", R"({"http": {"listen": ""}})"},
    {"http_ipv6", R"({"http": {"listen": "[::1]:65535"}})"},
    {"http_any_port", R"({"http": {"listen": "127.0.0.1:0", "token": "abcdefghijklmnop"}})"},
    {"http_localhost", R"({"http": {"listen": "localhost:8080", "token": ""}})"},
    {"serial_device_emulator", R"({"serial": {"device": "emulator"}})"},
    {"empty_world", R"({"world": ""})"},
    {"idle_timeout_off", R"({"control": {"idle_timeout_ms": 0}})"},
    {"idle_timeout_max", R"({"control": {"idle_timeout_ms": 3600000}})"},
};

INSTANTIATE_TEST_SUITE_P(Config, AcceptedConfigTest, ::testing::ValuesIn(kAccepted),
                         [](const auto& test) { return test.param.label; });

struct Rejected {
  std::string label;
  std::string doc;
  std::string key;
  std::string message_part;
};

void PrintTo(const Rejected& c, std::ostream* os) {
  *os << c.doc;
}

class RejectedConfigTest : public ::testing::TestWithParam<Rejected> {};

TEST_P(RejectedConfigTest, NamesTheKey) {
  try {
    parse_config(json::parse(GetParam().doc), "c.json");
    FAIL() << "accepted: " << GetParam().doc;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "c.json");
    EXPECT_EQ(e.key(), GetParam().key) << e.what();
    EXPECT_NE(std::string(e.what()).find(GetParam().key), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(GetParam().message_part), std::string::npos) << e.what();
  }
}

const Rejected kRejected[] = {
    {"not_object", R"([])", "", "expected an object; got an empty array"},
    {"unknown_top", R"({"serail": {}})", "serail", "unknown key; expected one of: serial, world"},
    {"unknown_baudrate", R"({"serial": {"baudrate": 38400}})", "serial.baudrate",
     "unknown key; expected one of: device, baud, timeout_ms"},
    {"comment_number", R"({"comment": 1})", "comment", "expected a string"},
    {"serial_string", R"({"serial": "/dev/ttyS0"})", "serial",
     "expected an object; got the string"},
    {"device_empty", R"({"serial": {"device": ""}})", "serial.device", "non-empty string"},
    {"device_number", R"({"serial": {"device": 0}})", "serial.device", "got the number 0"},
    {"baud_string", R"({"serial": {"baud": "38400"}})", "serial.baud",
     "expected one of 9600, 19200, 38400, 57600, 115200; got the string \"38400\""},
    {"baud_unlisted", R"({"serial": {"baud": 38401}})", "serial.baud",
     "expected one of 9600, 19200, 38400, 57600, 115200; got the number 38401"},
    {"baud_fraction", R"({"serial": {"baud": 9600.5}})", "serial.baud", "expected an integer"},
    {"baud_huge", R"({"serial": {"baud": 18446744073709551615}})", "serial.baud",
     "expected an integer"},
    {"timeout_zero", R"({"serial": {"timeout_ms": 0}})", "serial.timeout_ms",
     "expected an integer in 1..10000; got the number 0"},
    {"timeout_big", R"({"serial": {"timeout_ms": 10001}})", "serial.timeout_ms", "1..10000"},
    {"retries_negative", R"({"serial": {"retries": -1}})", "serial.retries", "0..10"},
    {"retries_bool", R"({"serial": {"retries": true}})", "serial.retries", "got the boolean true"},
    {"down_zero", R"({"serial": {"down_after_failures": 0}})", "serial.down_after_failures",
     "1..100"},
    {"backoff_min_zero", R"({"serial": {"backoff_min_ms": 0}})", "serial.backoff_min_ms",
     "expected an integer in 1.."},
    {"backoff_max_below_min", R"({"serial": {"backoff_min_ms": 200, "backoff_max_ms": 100}})",
     "serial.backoff_max_ms", "serial.backoff_min_ms <= serial.backoff_max_ms"},
    {"backoff_min_above_default_max", R"({"serial": {"backoff_min_ms": 6000}})",
     "serial.backoff_min_ms", "got 6000 > 5000"},
    {"world_number", R"({"world": 1})", "world", "expected a string"},
    {"clock_unknown", R"({"emulator": {"clock": "fast"}})", "emulator.clock",
     "expected \"realtime\" or \"lockstep\"; got the string \"fast\""},
    {"clock_number", R"({"emulator": {"clock": 1}})", "emulator.clock", "got the number 1"},
    {"speedup_zero", R"({"emulator": {"speedup": 0}})", "emulator.speedup",
     "expected a number > 0"},
    {"speedup_big", R"({"emulator": {"speedup": 10000.5}})", "emulator.speedup", "<= 10000"},
    {"speedup_string", R"({"emulator": {"speedup": "2"}})", "emulator.speedup", "got the string"},
    {"dt_zero", R"({"emulator": {"dt_ms": 0}})", "emulator.dt_ms", "1..1000"},
    {"unknown_emulator_key", R"({"emulator": {"seed": 1}})", "emulator.seed", "unknown key"},
    {"source_unknown", R"({"camera": {"source": "usb"}})", "camera.source", "\"v4l2:DEVICE\""},
    {"source_v4l2_empty", R"({"camera": {"source": "v4l2:"}})", "camera.source", "expected"},
    {"source_file_empty", R"({"camera": {"source": "file:"}})", "camera.source", "expected"},
    {"source_null", R"({"camera": {"source": null}})", "camera.source", "got null"},
    {"corners_three", R"({"camera": {"corners": [[0, 0], [1, 0], [1, 1]]}})", "camera.corners",
     "expected 4 pixel points"},
    {"corners_bad_point", R"({"camera": {"corners": [[0, 0], [1, 0], [1, 1], [0]]}})",
     "camera.corners[3]", "expected a point [x, y]"},
    {"corners_string", R"({"camera": {"corners": [[0, 0], [1, "0"], [1, 1], [0, 1]]}})",
     "camera.corners[1][1]", "expected a number; got the string"},
    {"map_size_three", R"({"camera": {"map_size": [1, 2, 3]}})", "camera.map_size",
     "expected [W, H]"},
    {"map_size_zero", R"({"camera": {"map_size": [0, 512]}})", "camera.map_size[0]", "1..8192"},
    {"map_size_big", R"({"camera": {"map_size": [512, 8193]}})", "camera.map_size[1]", "1..8192"},
    {"map_size_fraction", R"({"camera": {"map_size": [512, 1.5]}})", "camera.map_size[1]",
     "expected an integer"},
    {"reference_number", R"({"camera": {"reference": 0}})", "camera.reference",
     "expected a string"},
    {"unknown_camera_key", R"({"camera": {"device": "x"}})", "camera.device",
     "expected one of: source, corners, map_size, reference"},
    {"arena_zero", R"({"arena": {"width_m": 0}})", "arena.width_m", "expected a number > 0"},
    {"arena_negative", R"({"arena": {"height_m": -1}})", "arena.height_m", "> 0"},
    {"arena_unknown", R"({"arena": {"depth_m": 1}})", "arena.depth_m", "unknown key"},
    {"diameter_zero", R"({"robot": {"diameter_m": 0}})", "robot.diameter_m", "> 0"},
    {"wheel_base_string", R"({"robot": {"wheel_base_m": "0.05"}})", "robot.wheel_base_m",
     "got the string"},
    {"mm_per_pulse_negative", R"({"robot": {"mm_per_pulse": -0.08}})", "robot.mm_per_pulse", "> 0"},
    {"ir_sensors_seven", R"({"robot": {"ir_sensors": [{}, {}, {}, {}, {}, {}, {}]}})",
     "robot.ir_sensors", "exactly 8 sensors"},
    {"ir_sensor_missing_key",
     R"({"robot": {"ir_sensors": [{"x_m": 0, "y_m": 0}, {}, {}, {}, {}, {}, {}, {}]}})",
     "robot.ir_sensors[0].theta_deg", "got nothing"},
    {"ir_sensor_unknown_key",
     R"({"robot": {"ir_sensors": [{"x_m": 0, "y_m": 0, "theta_deg": 0, "range_m": 1},
         {}, {}, {}, {}, {}, {}, {}]}})",
     "robot.ir_sensors[0].range_m", "unknown key; expected one of: x_m, y_m, theta_deg"},
    {"robot_unknown", R"({"robot": {"radius_m": 0.03}})", "robot.radius_m",
     "expected one of: diameter_m, wheel_base_m, mm_per_pulse, ir_sensors"},
    {"socket_number", R"({"control": {"socket": 1}})", "control.socket", "non-empty string"},
    {"socket_empty", R"({"control": {"socket": ""}})", "control.socket", "non-empty string"},
    {"socket_too_long", R"({"control": {"socket": "/tmp/)" + std::string(110, 's') + R"(.sock"}})",
     "control.socket", "at most 107 bytes (a Unix socket's limit); this one has 120"},
    {"control_unknown", R"({"control": {"path": "/x"}})", "control.path",
     "expected one of: socket, idle_timeout_ms, max_clients"},
    {"max_clients_zero", R"({"control": {"max_clients": 0}})", "control.max_clients",
     "expected an integer in 1..1024; got the number 0"},
    {"idle_timeout_negative", R"({"control": {"idle_timeout_ms": -1}})", "control.idle_timeout_ms",
     "expected an integer in 0..3600000; got the number -1"},
    {"idle_timeout_string", R"({"control": {"idle_timeout_ms": "10s"}})", "control.idle_timeout_ms",
     "got the string"},
    {"records_dir_array", R"({"records": {"dir": []}})", "records.dir", "got an empty array"},
    {"records_unknown", R"({"records": {"keep": 3}})", "records.keep", "unknown key"},
    {"listen_no_port", R"({"http": {"listen": "127.0.0.1"}})", "http.listen", "HOST:PORT"},
    {"listen_port_big", R"({"http": {"listen": "127.0.0.1:65536"}})", "http.listen", "0..65535"},
    {"listen_host_name", R"({"http": {"listen": "example.org:80"}})", "http.listen", "IPv4"},
    {"listen_host_bad_v6", R"({"http": {"listen": "[::g]:80"}})", "http.listen", "IPv6"},
    {"token_short", R"({"http": {"token": "abc"}})", "http.token", "16..256"},
    {"token_space", R"({"http": {"token": "0123456789 abcdef"}})", "http.token", "16..256"},
    {"token_number", R"({"http": {"token": 12}})", "http.token", "got the number 12"},
    {"listen_port_text", R"({"http": {"listen": "localhost:http"}})", "http.listen", "HOST:PORT"},
    {"listen_no_host", R"({"http": {"listen": ":8080"}})", "http.listen", "HOST:PORT"},
    {"listen_number", R"({"http": {"listen": 8080}})", "http.listen", "got the number 8080"},
    {"http_unknown", R"({"http": {"port": 8080}})", "http.port", "unknown key"},
};

INSTANTIATE_TEST_SUITE_P(Config, RejectedConfigTest, ::testing::ValuesIn(kRejected),
                         [](const auto& test) { return test.param.label; });

TEST(RobotParams, KeyPrefixNamesErrors) {
  const json obj = json::parse(R"({"diameter_m": "big"})");
  try {
    parse_robot_params(obj, "robot.json", "tool.robot");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "tool.robot.diameter_m");
    EXPECT_EQ(e.file(), "robot.json");
  }
}

TEST(RobotParams, EmptyPrefixUsesBareKeys) {
  try {
    parse_robot_params(json::parse(R"({"ir_sensors": 8})"), "robot.json", "");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "ir_sensors");
  }
  EXPECT_DOUBLE_EQ(parse_robot_params(json::object(), "r", "").mm_per_pulse, 0.08);
}

}  // namespace
}  // namespace coverd::config
