// coverd bench link: the control-cycle rate over the robot link (D, H, N per cycle) next to the
// limit the line's byte time sets.

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "config/builtin_world.hpp"
#include "daemon/cli.hpp"
#include "daemon/robot_device.hpp"
#include "daemon/tools.hpp"
#include "khepera/serial_link.hpp"

namespace coverd::daemon {
namespace {

namespace po = boost::program_options;
using Clock = std::chrono::steady_clock;

constexpr const char* kBenchUsage =
    "Usage: coverd bench link [--device PATH|emulator] [--baud N] [--seconds S] [--json]\n"
    "\n"
    "Runs the daemon's control cycle (set speed D, read encoders H, read proximity N) as fast\n"
    "as the link allows for S seconds, and prints the cycle rate next to the line's limit: the\n"
    "baud rate over 11 bits a byte (8N2) divided by the bytes one cycle puts on the wire, both\n"
    "directions counted. Default device: the built-in emulator in realtime with line timing.";

struct LinkFigures {
  double seconds = 0;
  std::uint64_t cycles = 0;
  std::uint64_t failed_cycles = 0;
  double bytes_per_cycle = 0;
};

asio::awaitable<LinkFigures> cycles(khepera::Driver& driver, double seconds) {
  LinkFigures f;
  if (co_await driver.connect()) co_return f;
  const auto before = driver.stats();
  const auto t0 = Clock::now();
  const auto end = t0 + std::chrono::duration<double>(seconds);
  int turn = 4;
  while (Clock::now() < end) {
    turn = -turn;  // spin on the spot, alternating, so the robot stays clear of the walls
    bool ok = !co_await driver.set_speed(turn, -turn);
    ok = static_cast<bool>(co_await driver.read_encoders()) && ok;
    ok = static_cast<bool>(co_await driver.read_proximity()) && ok;
    ++f.cycles;
    if (!ok) ++f.failed_cycles;
  }
  f.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto& after = driver.stats();
  co_await driver.set_speed(0, 0);
  f.bytes_per_cycle = static_cast<double>((after.bytes_sent - before.bytes_sent) +
                                          (after.bytes_received - before.bytes_received)) /
                      static_cast<double>(std::max<std::uint64_t>(f.cycles, 1));
  co_return f;
}

int bench_link(int argc, char** argv) {
  DeviceOptions device;
  double seconds = 10.0;
  po::options_description desc("Options", 100, 50);
  desc.add_options()("device", po::value(&device.device)->default_value("emulator"),
                     "serial device or khepera-emu link; 'emulator' for the built-in one")(
      "baud", po::value(&device.baud)->default_value(38400), "line speed")(
      "seconds", po::value(&seconds)->default_value(10.0, "10"), "how long to run, seconds")(
      "json", "print the figures as one JSON object");
  po::variables_map vm;
  if (auto code = cli::parse_options("bench link", kBenchUsage, desc, argc, argv, vm)) return *code;
  if (!(seconds > 0.0 && seconds <= 3600.0))
    return cli::usage_error("bench link", "--seconds must be in (0, 3600]");
  if (!khepera::is_supported_baud(device.baud))
    return cli::usage_error("bench link", "--baud must be 9600, 19200, 38400, 57600 or 115200");
  device.world = config::paper_tray();
  device.emulator.clock = config::EmulatorClock::realtime;

  std::unique_ptr<RobotDevice> robot;
  try {
    robot = std::make_unique<RobotDevice>(device);
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "coverd bench link: %s\n", e.what());
    return cli::kRuntimeFailure;
  }
  asio::io_context io;
  config::SerialConfig serial;
  serial.baud = device.baud;
  khepera::Driver driver(io.get_executor(), robot->opener(io.get_executor()),
                         driver_options(serial));
  LinkFigures f;
  asio::co_spawn(io, cycles(driver, seconds), [&](std::exception_ptr, LinkFigures r) { f = r; });
  io.run();
  if (f.cycles == 0) {
    std::fprintf(stderr, "coverd bench link: cannot connect: %s\n", driver.last_error().c_str());
    return cli::kRuntimeFailure;
  }
  const double rate_hz = static_cast<double>(f.cycles) / f.seconds;
  const double limit_hz = device.baud / 11.0 / f.bytes_per_cycle;
  if (vm.count("json")) {
    nlohmann::json j{{"device", device.device},
                     {"baud", device.baud},
                     {"seconds", f.seconds},
                     {"cycles", f.cycles},
                     {"failed_cycles", f.failed_cycles},
                     {"bytes_per_cycle", f.bytes_per_cycle},
                     {"cycle_hz", rate_hz},
                     {"line_limit_hz", limit_hz},
                     {"share_of_limit", rate_hz / limit_hz}};
    std::cout << j.dump() << '\n';
  } else {
    std::printf("%llu cycles in %.2f s (%llu failed), %.1f bytes a cycle on the wire\n",
                static_cast<unsigned long long>(f.cycles), f.seconds,
                static_cast<unsigned long long>(f.failed_cycles), f.bytes_per_cycle);
    std::printf("control cycle: %.1f Hz; line limit at %d baud: %.1f Hz; %.1f %% of the limit\n",
                rate_hz, device.baud, limit_hz, 100.0 * rate_hz / limit_hz);
  }
  return cli::kOk;
}

}  // namespace

int run_bench(int argc, char** argv) {
  const std::string what = argc > 1 ? argv[1] : "";
  if (what == "link") return bench_link(argc - 1, argv + 1);
  if (what == "camera") return run_camera_bench(argc - 1, argv + 1);
  if (what == "planner") return run_planner_bench(argc - 1, argv + 1);
  if (what == "--version") {
    std::cout << "coverd " COVERD_VERSION "\n";
    return cli::kOk;
  }
  if (what == "--help" || what == "-h") {
    std::cout << "Usage: coverd bench link|camera|planner [options]\n\nBenchmarks: 'coverd "
                 "bench link --help' for the robot link, 'coverd bench camera --help' for the "
                 "coverage map, 'coverd bench planner --help' for the planner on made-up "
                 "layouts.\n";
    return cli::kOk;
  }
  return cli::usage_error(
      "bench", what.empty()
                   ? "which benchmark? expected: link, camera or planner"
                   : "unknown benchmark '" + what + "'; expected: link, camera or planner");
}

}  // namespace coverd::daemon
