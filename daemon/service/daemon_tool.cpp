// coverd daemon: the service (daemon/service/THREADING.md); --check-config validates a file.

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "camera/frame_source.hpp"
#include "config/builtin_world.hpp"
#include "config/error.hpp"
#include "daemon/cli.hpp"
#include "daemon/service/camera_feed.hpp"
#include "daemon/service/notify.hpp"
#include "daemon/service/service.hpp"
#include "daemon/service/tools.hpp"
#include "khepera/serial_link.hpp"

namespace coverd::daemon {
namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;

constexpr const char* kDaemonUsage =
    "Usage: coverd daemon --config FILE\n"
    "       coverd daemon --check-config FILE\n"
    "\n"
    "The coverd service: drives the Khepera on serial.device (a tty, or \"emulator\" for the\n"
    "built-in emulator on an internal pty), measures runs and serves the JSON-RPC control\n"
    "socket (control.socket; or the socket systemd hands over) that coverctl talks to: at\n"
    "most control.max_clients (64) at once, each closed if it sends no request within\n"
    "control.idle_timeout_ms (10000). A lost serial line pauses the run (serial.on_link_loss\n"
    "\"pause\", or \"fail\"; failed after serial.link_loss_timeout_s). Run records go to\n"
    "records.dir. With http.listen (\"127.0.0.1:8080\"; off by default) it also serves a\n"
    "live page at /, Server-Sent Events at /events, /map.png and Prometheus /metrics; the\n"
    "page's start and stop buttons need http.token (a fresh one each start when unset:\n"
    "`coverctl dashboard` prints the page's address with it). Tells systemd READY once the\n"
    "socket accepts, pings its watchdog while the control loop turns. SIGTERM, SIGINT,\n"
    "SIGHUP or SIGQUIT stops a run (the robot is commanded to stop), writes its summary and\n"
    "exits 0. In replay mode with the lockstep clock and camera.source \"sim\", runs go at\n"
    "most 20x real time, and slower when the rendered camera, one frame every 1/20 s of robot\n"
    "time, has not kept up.\n"
    "\n"
    "--check-config FILE reads and validates the configuration and its world file, prints\n"
    "what it would run, and exits 0, or 2 with a message naming the file and the key.";

constexpr double kSimLockstepMaxSpeedup = 20.0;

struct Loaded {
  config::Config config;
  config::World world;
};

// Throws config::InputError.
Loaded load(const std::string& path) {
  Loaded l;
  l.config = config::load_config(path);
  if (l.config.world.empty()) {
    l.world = config::paper_tray();
  } else {
    // Relative to the config file's folder already (config::load_config).
    try {
      l.world = config::load_world(l.config.world);
    } catch (const config::InputError& e) {
      // A file that cannot be read at all is named with the key that points at it.
      if (!e.key().empty()) throw;
      throw config::InputError(l.config.source.string(), "world", e.what());
    }
    config::check_start_clearance(l.world, l.config.robot.radius_m(), l.config.world);
  }
  return l;
}

// Settings that work but are likely not what was meant, each a line for the log.
std::vector<std::string> config_warnings(const Loaded& loaded) {
  const auto& c = loaded.config;
  std::vector<std::string> out;
  // A camera that is not there yet (unplugged, a video still to be written) is no error: the
  // daemon reports it down and retries it. But a typing slip reads the same: say so.
  for (const char* prefix : {"file:", "v4l2:"}) {
    const std::string& source = c.camera.source;
    if (source.rfind(prefix, 0) != 0) continue;
    const std::string path = source.substr(std::string(prefix).size());
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
      out.push_back("camera.source: there is no " + path +
                    " now; the camera is reported down and tried again every camera.retry_ms");
  }
  // The token gives start and stop over HTTP, past the socket's group rule.
  namespace fs = std::filesystem;
  std::error_code mode_ec;
  const fs::perms mode =
      c.source.empty() ? fs::perms::none : fs::status(c.source, mode_ec).permissions();
  if (!c.http.token.empty() && !mode_ec && (mode & fs::perms::others_read) != fs::perms::none)
    out.push_back("http.token: " + c.source.string() +
                  " is readable by every local user, and the token lets anyone who holds it "
                  "start and stop runs: chmod o-r it (the tmpfiles.d entry makes "
                  "/etc/coverd/coverd.json 0640 root:coverd)");
  if (c.serial.device == "emulator") return out;
  if (std::error_code ec; !std::filesystem::exists(c.serial.device, ec))
    out.push_back("serial.device: there is no " + c.serial.device +
                  " now; the link is reported down and tried again, backing off");
  if (!khepera::is_pty(c.serial.device) &&
      (c.emulator.clock == config::EmulatorClock::lockstep || c.emulator.speedup != 1.0))
    out.push_back("emulator.clock and emulator.speedup pace the run loop for an emulator, and " +
                  c.serial.device +
                  " is no pty: a real robot needs the realtime clock at speedup 1");
  if (c.camera.source == "sim")
    out.push_back("camera.source \"sim\" renders the built-in emulator only: with " +
                  c.serial.device + " C is not measured");
  return out;
}

// Throws config::InputError for camera settings that cannot work.
std::unique_ptr<CoverageFeed> make_feed(const asio::any_io_executor& ex, const Loaded& loaded) {
  const auto& c = loaded.config;
  const std::string& source = c.camera.source;
  if (source == "none")
    return std::make_unique<NoCameraFeed>(false, "no camera: camera.source is \"none\"");
  if (source == "sim" && c.serial.device != "emulator")
    return std::make_unique<NoCameraFeed>(
        true,
        "camera.source \"sim\" renders the built-in emulator (serial.device \"emulator\"); "
        "with " +
            c.serial.device + " C is not measured");
  if (source != "sim" && source.rfind("file:", 0) != 0 && source.rfind("v4l2:", 0) != 0)
    throw config::InputError(c.source.string(), "camera.source",
                             "\"" + source +
                                 "\" is none of \"sim\", \"file:PATH\", \"v4l2:/dev/videoN\", "
                                 "\"none\"");
  // Before the camera thread, and any other, runs.
  if (source.rfind("v4l2:", 0) == 0) camera::bound_v4l2_frame_wait(c.camera.read_timeout_ms);
  CameraFeedOptions o;
  o.config = c;
  o.world = loaded.world;
  return std::make_unique<CameraFeed>(ex, std::move(o));
}

// %* in a pattern: the line's syslog priority for the journal ("<4>" for a warning).
class JournalPriorityFlag final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&,
              spdlog::memory_buf_t& dest) override {
    const std::string_view prefix = journal_priority(static_cast<int>(msg.level));
    dest.append(prefix.data(), prefix.data() + prefix.size());
  }
  std::unique_ptr<custom_flag_formatter> clone() const override {
    return std::make_unique<JournalPriorityFlag>();
  }
};

int serve(Loaded loaded) {
  auto logger = spdlog::stderr_color_mt("coverd");
  spdlog::set_default_logger(logger);
  // Under systemd each line carries its priority, so that journalctl -p warning shows the
  // warnings and errors.
  auto formatter = std::make_unique<spdlog::pattern_formatter>();
  formatter->add_flag<JournalPriorityFlag>('*').set_pattern(
      stderr_is_journal() ? "%*coverd daemon: %l: %v" : "coverd daemon: %l: %v");
  spdlog::set_formatter(std::move(formatter));
  std::signal(SIGPIPE, SIG_IGN);
  // Past a file size limit (systemd's LimitFSIZE=, ulimit -f) a write fails with EFBIG, which
  // the run records report like a full disk, instead of the signal ending the daemon mid-run.
  std::signal(SIGXFSZ, SIG_IGN);

  for (const auto& w : config_warnings(loaded)) spdlog::warn("{}", w);
  asio::io_context io(1);
  std::unique_ptr<CoverageFeed> feed;
  try {
    feed = make_feed(io.get_executor(), loaded);
  } catch (const config::InputError& e) {
    spdlog::error("{}", e.what());
    return cli::kBadInput;
  }
  ServiceOptions options;
  options.config = std::move(loaded.config);
  options.world = std::move(loaded.world);
  // Lockstep with "sim" goes at most 20x real time, a pace to watch the run at (coverctl tail,
  // the dashboard); it also waits for the rendered camera whenever that falls behind.
  const auto& c = options.config;
  if (c.camera.source == "sim" && c.serial.device == "emulator" &&
      c.emulator.clock == config::EmulatorClock::lockstep)
    options.lockstep_max_speedup = kSimLockstepMaxSpeedup;
  Service service(io, std::move(options), std::move(feed));
  // Caught from before READY on: systemd may stop the service the moment it is told READY,
  // and an uncaught SIGTERM would end it with 143 and no summary.
  asio::signal_set signals(io);
  cli::add_stop_signals(signals);
  signals.async_wait([&](const boost::system::error_code& ec, int signal) {
    if (ec) return;
    spdlog::info("{}", cli::signal_name(signal));
    service.shutdown([&io, &signals] {
      signals.cancel();
      io.stop();
    });
  });
  try {
    service.start();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return cli::kRuntimeFailure;
  }
  // An exception out of a handler would end the process with the robot driving and no summary
  // (std::terminate): it is logged and the daemon shuts down as on SIGTERM, the run ended and
  // the robot stopped on the way (settle_after_stop's blind stop if the link cannot answer).
  int code = cli::kOk;
  for (int faults = 0;;) {
    try {
      io.run();
      break;
    } catch (const std::exception& e) {
      spdlog::critical("internal error: {}; shutting down", e.what());
      code = cli::kRuntimeFailure;
      if (++faults >= 3) break;
      service.shutdown([&io, &signals] {
        signals.cancel();
        io.stop();
      });
    }
  }
  service.settle_after_stop();
  spdlog::info("stopped");
  return code;
}

}  // namespace

int run_daemon(int argc, char** argv) {
  std::string config_path;
  std::string check_path;
  po::options_description desc("Options", 100, 50);
  desc.add_options()("config", po::value(&config_path)->value_name("FILE"),
                     "configuration file (JSON), e.g. /etc/coverd/coverd.json")(
      "check-config", po::value(&check_path)->value_name("FILE"),
      "validate FILE and exit: 0 valid, 2 not");
  po::variables_map vm;
  if (auto code = cli::parse_options("daemon", kDaemonUsage, desc, argc, argv, vm)) return *code;
  if (config_path.empty() == check_path.empty())
    return cli::usage_error("daemon", "give one of --config FILE and --check-config FILE");
  Loaded loaded;
  try {
    loaded = load(check_path.empty() ? config_path : check_path);
  } catch (const config::InputError& e) {
    std::cerr << "coverd daemon: " << e.what() << '\n';
    return cli::kBadInput;
  }
  if (!check_path.empty()) {
    try {
      asio::io_context probe(1);
      make_feed(probe.get_executor(), loaded);
    } catch (const config::InputError& e) {
      std::cerr << "coverd daemon: " << e.what() << '\n';
      return cli::kBadInput;
    }
    for (const auto& w : config_warnings(loaded))
      std::cerr << "coverd daemon: warning: " << w << '\n';
    const auto& c = loaded.config;
    std::cout << check_path << ": valid; serial " << c.serial.device << " at " << c.serial.baud
              << " baud, world " << (loaded.world.name.empty() ? "(unnamed)" : loaded.world.name)
              << ", camera " << c.camera.source << ", socket " << c.control_socket << ", records "
              << c.records_dir << '\n';
    return cli::kOk;
  }
  return serve(std::move(loaded));
}

}  // namespace coverd::daemon
