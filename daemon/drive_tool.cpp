// coverd drive: a bring-up check of the robot link. Connects, reads the version, drives a small
// square on odometry, stops; with the built-in emulator it compares odometry with the truth.

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "config/builtin_world.hpp"
#include "config/error.hpp"
#include "daemon/cli.hpp"
#include "daemon/robot_device.hpp"
#include "daemon/tools.hpp"
#include "khepera/moves.hpp"
#include "khepera/serial_link.hpp"

namespace coverd::daemon {
namespace {

namespace po = boost::program_options;
using Clock = std::chrono::steady_clock;

constexpr const char* kDriveUsage =
    "Usage: coverd drive [--device PATH|emulator] [options]\n"
    "\n"
    "Checks a robot link end to end: connects to the Khepera on PATH (a serial port, or the\n"
    "link of a running khepera-emu; default: a built-in emulator on an internal pty), reads its\n"
    "version, drives a square of --side-m metres on odometry, and stops. Prints the pose about\n"
    "four times a second. With the built-in emulator it ends by comparing the odometry with\n"
    "the emulator's true pose. Ctrl-C stops the robot and exits.";

struct DriveOptions {
  DeviceOptions device;
  std::string world_path;
  std::string clock = "realtime";
  double side_m = 0.10;
  int speed = 10;
  int laps = 1;
};

double degrees(double rad) {
  return rad * 180.0 / std::numbers::pi;
}

asio::awaitable<int> drive(khepera::Driver& driver, RobotDevice& device, const DriveOptions& o,
                           const bool& interrupted) {
  if (auto ec = co_await driver.connect()) {
    std::fprintf(stderr, "coverd drive: cannot connect: %s\n", driver.last_error().c_str());
    co_return cli::kRuntimeFailure;
  }
  auto version = co_await driver.read_version();
  if (version)
    std::printf("connected to %s: BIOS %s, protocol %s\n", device.path().c_str(),
                version.value.bios.c_str(), version.value.protocol.c_str());

  config::RobotParams robot;
  const auto& start = o.device.world.start;
  khepera::Odometry odometry(robot, {{start.x_m, start.y_m}, start.theta_rad()});
  khepera::MoveOptions moves;
  moves.speed_units = o.speed;
  moves.wheel_base_m = robot.wheel_base_m;
  moves.speed_unit_m_s = robot.speed_unit_m_s();
  moves.read_ir = true;
  auto next_print = Clock::now();
  const auto t0 = Clock::now();
  moves.on_cycle = [&](const khepera::Odometry& odo, const std::array<int, 8>* ir) {
    if (!ir || Clock::now() < next_print) return;
    next_print += std::chrono::milliseconds(250);
    const auto strongest = std::max_element(ir->begin(), ir->end());
    std::printf(
        "t=%5.2fs  odometry x=%.4f y=%.4f theta=%7.2f deg  D_a=%.3f m  IR max %4d (sensor %d)\n",
        std::chrono::duration<double>(Clock::now() - t0).count(), odo.pose().position_m.x(),
        odo.pose().position_m.y(), degrees(odo.pose().theta_rad), odo.distance_m(), *strongest,
        static_cast<int>(strongest - ir->begin()));
    std::fflush(stdout);
  };
  moves.stop_when = [&](const khepera::Odometry&, const std::array<int, 8>*) {
    return interrupted;
  };

  std::error_code ec;
  for (int i = 0; i < 4 * o.laps && !ec && !interrupted; ++i) {
    ec = co_await khepera::drive_straight(driver, odometry, o.side_m, moves);
    if (!ec && !interrupted)
      ec = co_await khepera::turn_in_place(driver, odometry, std::numbers::pi / 2, moves);
  }
  if (ec) {
    std::fprintf(stderr, "coverd drive: %s\n", driver.last_error().c_str());
    co_await driver.set_speed(0, 0);
    co_return cli::kRuntimeFailure;
  }
  const auto& p = odometry.pose();
  std::printf("odometry: x=%.4f m y=%.4f m theta=%.2f deg, D_a=%.4f m\n", p.position_m.x(),
              p.position_m.y(), degrees(p.theta_rad), odometry.distance_m());
  if (auto* emu = device.emulator()) {
    const auto truth = emu->truth();
    std::printf("truth:    x=%.4f m y=%.4f m theta=%.2f deg, distance=%.4f m, %d contacts\n",
                truth.pose.x_m, truth.pose.y_m, degrees(truth.pose.theta_rad), truth.distance_m,
                truth.contacts);
  }
  const auto& s = driver.stats();
  std::printf(
      "link: %llu commands, %llu retries, %llu timeouts, %llu bytes out, %llu in\n",
      static_cast<unsigned long long>(s.commands), static_cast<unsigned long long>(s.retries),
      static_cast<unsigned long long>(s.timeouts), static_cast<unsigned long long>(s.bytes_sent),
      static_cast<unsigned long long>(s.bytes_received));
  co_return interrupted ? cli::kRuntimeFailure : cli::kOk;
}

}  // namespace

int run_drive(int argc, char** argv) {
  DriveOptions o;
  po::options_description desc("Options", 100, 50);
  desc.add_options()("device", po::value(&o.device.device)->default_value("emulator"),
                     "serial device or khepera-emu link; 'emulator' for the built-in one")(
      "baud", po::value(&o.device.baud)->default_value(38400), "serial speed")(
      "world", po::value(&o.world_path)->value_name("FILE"),
      "built-in emulator: world file (default: the paper's tray)")(
      "clock", po::value(&o.clock)->default_value("realtime"),
      "built-in emulator: realtime or lockstep")(
      "speedup", po::value(&o.device.emulator.speedup)->default_value(1.0, "1"),
      "built-in emulator: realtime speed-up")(
      "side-m", po::value(&o.side_m)->default_value(0.10, "0.10"), "side of the square, metres")(
      "speed", po::value(&o.speed)->default_value(10), "cruise speed, units of 8 mm/s (1..127)")(
      "laps", po::value(&o.laps)->default_value(1), "how many squares");
  po::variables_map vm;
  if (auto code = cli::parse_options("drive", kDriveUsage, desc, argc, argv, vm)) return *code;
  if (o.clock == "lockstep")
    o.device.emulator.clock = config::EmulatorClock::lockstep;
  else if (o.clock != "realtime")
    return cli::usage_error("drive", "--clock must be realtime or lockstep");
  if (o.speed < 1 || o.speed > 127) return cli::usage_error("drive", "--speed must be 1..127");
  if (!(o.side_m > 0.0 && o.side_m < 1.0))
    return cli::usage_error("drive", "--side-m must be in (0, 1)");
  if (!(o.device.emulator.speedup > 0.0)) return cli::usage_error("drive", "--speedup must be > 0");
  if (!khepera::is_supported_baud(o.device.baud))
    return cli::usage_error("drive", "--baud must be 9600, 19200, 38400, 57600 or 115200");
  try {
    o.device.world = o.world_path.empty() ? config::paper_tray() : config::load_world(o.world_path);
    config::check_start_clearance(o.device.world, config::RobotParams{}.radius_m(), o.world_path);
  } catch (const config::InputError& e) {
    std::fprintf(stderr, "coverd drive: %s\n", e.what());
    return cli::kBadInput;
  }

  std::unique_ptr<RobotDevice> device;
  try {
    device = std::make_unique<RobotDevice>(o.device);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "coverd drive: %s\n", e.what());
    return cli::kRuntimeFailure;
  }
  asio::io_context io;
  config::SerialConfig serial;
  serial.baud = o.device.baud;
  khepera::Driver driver(io.get_executor(), device->opener(io.get_executor()),
                         driver_options(serial));
  driver.on_state([](khepera::LinkState state, const std::string& message) {
    std::fprintf(stderr, "coverd drive: link %s: %s\n",
                 state == khepera::LinkState::up ? "up" : "down", message.c_str());
  });
  bool interrupted = false;
  asio::signal_set signals(io);
  cli::add_stop_signals(signals);
  signals.async_wait([&](const boost::system::error_code& ec, int) {
    if (!ec) interrupted = true;
  });
  int code = cli::kRuntimeFailure;
  asio::co_spawn(io, drive(driver, *device, o, interrupted), [&](std::exception_ptr e, int rc) {
    code = e ? cli::kRuntimeFailure : rc;
    signals.cancel();
  });
  io.run();
  if (interrupted) std::fprintf(stderr, "coverd drive: interrupted; the robot was stopped\n");
  return code;
}

}  // namespace coverd::daemon
