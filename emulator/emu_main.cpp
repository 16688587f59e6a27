// khepera-emu: a Khepera I on a pseudo-terminal, for tests, the demo and any Khepera software.

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/program_options.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "config/command_line.hpp"
#include "config/error.hpp"
#include "config/world.hpp"
#include "emulator/command_processor.hpp"
#include "emulator/server.hpp"
#include "emulator/trace.hpp"

namespace po = boost::program_options;
using namespace coverd;

namespace {

constexpr const char* kUsage =
    "Usage: khepera-emu --world FILE --link PATH [options]\n"
    "\n"
    "Emulates a Khepera I robot in the tray described by a world file, answering its serial\n"
    "protocol on a pseudo-terminal. PATH becomes a symlink to the terminal; open it as you\n"
    "would /dev/ttyUSB0. Prints one JSON line {\"event\":\"ready\",\"tty\":..,\"link\":..} on\n"
    "stdout when it accepts commands, then runs until SIGINT or SIGTERM. Logs go to stderr.\n"
    "\n"
    "Options";

struct Options {
  std::string world;
  emu::ServerOptions server;
  emu::EmulatorParams model;
  std::string trace;
  std::string command_log;
};

// --command-log: every command line the emulator frames and every fault event, as JSON Lines
// with the wall time since start, so that a test can tell what reached the robot and when.
class CommandLog {
 public:
  explicit CommandLog(const std::string& path) : file_(std::fopen(path.c_str(), "a")) {
    if (!file_) throw std::system_error(errno, std::system_category(), "cannot open " + path);
  }
  ~CommandLog() { std::fclose(file_); }
  CommandLog(const CommandLog&) = delete;
  CommandLog& operator=(const CommandLog&) = delete;

  void write(const char* key, std::string_view text, double sim_s) {
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const nlohmann::json line = {{"wall_s", wall_s}, {"sim_s", sim_s}, {key, text}};
    const std::string out = line.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    std::fprintf(file_, "%s\n", out.c_str());
    std::fflush(file_);  // a test reads it while the emulator runs
  }

 private:
  std::FILE* file_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

int usage_error(const std::string& message) {
  std::cerr << "khepera-emu: " << message << "\nTry 'khepera-emu --help'.\n";
  return 2;
}

// Returns an exit code when the program should end now.
std::optional<int> parse(int argc, char** argv, Options& out) {
  std::string clock = "realtime";
  int dt_ms = 10;
  std::vector<std::string> faults;
  po::options_description desc(kUsage, 100, 50);
  desc.add_options()("help,h", "print this help and exit")("version", "print the version and exit")(
      "world", po::value(&out.world)->value_name("FILE"), "world file (JSON), required")(
      "link", po::value(&out.server.link_path)->value_name("PATH"),
      "symlink to create, pointing at the pty's slave, required")(
      "clock", po::value(&clock)->value_name("MODE")->default_value("realtime"),
      "lockstep: the simulation advances --dt-ms per H (position read), deterministic and as "
      "fast as the client; realtime: it follows the wall clock times --speedup")(
      "dt-ms", po::value(&dt_ms)->value_name("N")->default_value(10), "lockstep step per H, ms")(
      "speedup", po::value(&out.server.speedup)->value_name("X")->default_value(1.0),
      "realtime: simulated seconds per wall second")(
      "baud", po::value(&out.server.baud)->value_name("N")->default_value(38400),
      "realtime: delay commands and replies by their byte time on an 8N2 line (11 bits a "
      "byte); 0 for no delay")("seed",
                               po::value(&out.server.seed)->value_name("N")->default_value(1),
                               "seed for sensor noise, odometry noise and faults")(
      "trace", po::value(&out.trace)->value_name("FILE"),
      "append the true pose as JSON Lines (t_s, x_m, y_m, theta_deg, left, right)")(
      "command-log", po::value(&out.command_log)->value_name("FILE"),
      "append every command line received, and every fault event, as JSON Lines "
      "({\"wall_s\", \"sim_s\", \"command\" or \"event\"})")(
      "odometry-noise",
      po::value(&out.model.odometry_noise)->value_name("SIGMA")->default_value(0.0),
      "relative encoder error: a fixed scale error per wheel ~N(0,SIGMA) and a random walk")(
      "ir-noise", po::value(&out.model.ir_noise)->value_name("SIGMA")->default_value(0.03, "0.03"),
      "relative noise of the IR proximity readings")(
      "fault", po::value(&faults)->value_name("SPEC")->composing(),
      "inject a fault, repeatable. SPEC is KIND=RATE[:ARG] (random, per reply; per byte for "
      "garble) or KIND@SECONDS[:ARG] (once, at that simulated time). KIND: drop, garble, "
      "delay (ARG ms, default 250), disconnect (ARG seconds away, default 1, counted on the wall "
      "clock: the pty closes and comes back under the same link), reset (the robot reboots: "
      "counters 0, motors off, boot banner; the command that met it is lost)");
  po::variables_map vm;
  try {
    const auto parsed = po::command_line_parser(argc, argv).options(desc).run();
    po::store(parsed, vm);
    if (const std::string problem = config::command_line_problem(parsed, vm); !problem.empty())
      return usage_error(problem);
    po::notify(vm);
  } catch (const po::error& e) {
    return usage_error(e.what());
  }
  if (vm.count("help")) {
    std::cout << desc << '\n';
    return 0;
  }
  if (vm.count("version")) {
    std::cout << "khepera-emu " COVERD_VERSION "\n";
    return 0;
  }
  if (out.world.empty()) return usage_error("--world FILE is required");
  if (out.server.link_path.empty()) return usage_error("--link PATH is required");
  if (clock == "lockstep")
    out.server.clock = config::EmulatorClock::lockstep;
  else if (clock == "realtime")
    out.server.clock = config::EmulatorClock::realtime;
  else
    return usage_error("--clock must be lockstep or realtime, not '" + clock + "'");
  if (dt_ms < 1 || dt_ms > 1000) return usage_error("--dt-ms must be within 1..1000");
  out.server.dt_s = dt_ms / 1000.0;
  if (!(out.server.speedup > 0.0) || !std::isfinite(out.server.speedup))
    return usage_error("--speedup must be a finite number > 0");
  if (out.server.baud < 0) return usage_error("--baud must be >= 0");
  // NaN passes a plain "< 0" test: a NaN IR noise would blind every sensor.
  if (!(out.model.odometry_noise >= 0) || !(out.model.ir_noise >= 0) ||
      !std::isfinite(out.model.odometry_noise) || !std::isfinite(out.model.ir_noise))
    return usage_error("noise figures must be finite numbers >= 0");
  try {
    for (const auto& spec : faults) out.server.faults.push_back(emu::parse_fault(spec));
  } catch (const std::invalid_argument& e) {
    return usage_error(std::string("--fault: ") + e.what());
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  if (auto code = parse(argc, argv, options)) return *code;

  config::World world;
  try {
    world = config::load_world(options.world);
    config::check_start_clearance(world, config::RobotParams{}.radius_m(), options.world);
  } catch (const config::InputError& e) {
    std::cerr << "khepera-emu: " << e.what() << '\n';
    return 2;
  }
  std::unique_ptr<emu::TraceWriter> trace;
  std::unique_ptr<CommandLog> command_log;
  try {
    if (!options.trace.empty()) trace = std::make_unique<emu::TraceWriter>(options.trace);
    if (!options.command_log.empty())
      command_log = std::make_unique<CommandLog>(options.command_log);
  } catch (const std::system_error& e) {
    std::cerr << "khepera-emu: " << e.what() << '\n';
    return 1;
  }

  boost::asio::io_context io;
  emu::SimRobot robot(world, config::RobotParams{}, options.model, options.server.seed);
  emu::CommandProcessor processor(robot);
  emu::PtyServer server(io.get_executor(), robot, processor, options.server);
  if (trace) server.on_step = [&](const emu::SimRobot& r) { trace->write(r); };
  server.on_event = [&](const std::string& message) {
    std::cerr << "khepera-emu: " << message << '\n';
    if (command_log) command_log->write("event", message, robot.time_s());
  };
  if (command_log)
    server.on_command = [&](std::string_view line) {
      command_log->write("command", line, robot.time_s());
    };

  std::string detail;
  if (server.start(detail)) {
    std::cerr << "khepera-emu: " << detail << '\n';
    return 1;
  }
  // Built as JSON, not printed into a template: a link path may hold quotes or backslashes.
  // In the order PRODUCT.md writes it: a script may match the line as text.
  const nlohmann::ordered_json ready = {
      {"event", "ready"}, {"tty", server.tty()}, {"link", options.server.link_path}};
  std::printf("%s\n", ready.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
  std::fflush(stdout);

  boost::asio::signal_set signals(io, SIGINT, SIGTERM);
  signals.async_wait([&](const boost::system::error_code&, int) {
    server.stop();
    io.stop();
  });
  io.run();
  if (trace) trace->flush();
  const auto& f = server.fault_counts();
  std::cerr << "khepera-emu: stopped after " << server.commands() << " commands, " << robot.time_s()
            << " s simulated";
  if (f.dropped + f.garbled_bytes + f.delayed + f.disconnects + f.resets > 0)
    std::cerr << "; faults: " << f.dropped << " dropped, " << f.garbled_bytes << " garbled bytes, "
              << f.delayed << " delayed, " << f.disconnects << " disconnects, " << f.resets
              << " resets";
  std::cerr << '\n';
  return 0;
}
