// coverd demo: the whole system on one machine with no hardware. The built-in emulator on a
// real pty, the rendered camera (camera.source "sim") and the daemon's own service (run loop,
// control socket, run records), one coverage run on the paper tray, a live line a second.

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <stdlib.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "config/builtin_world.hpp"
#include "config/error.hpp"
#include "daemon/cli.hpp"
#include "daemon/service/camera_feed.hpp"
#include "daemon/service/service.hpp"
#include "daemon/service/tools.hpp"
#include "emulator/truth.hpp"

namespace coverd::daemon {
namespace {

namespace po = boost::program_options;
namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr const char* kDemoUsage =
    "Usage: coverd demo [--world FILE] [--out DIR] [--speedup X]\n"
    "\n"
    "The whole of coverd with no hardware: an emulated Khepera on a real pseudo-terminal, a\n"
    "rendered wall camera filming it, and the daemon's own run loop, control socket and run\n"
    "records, for one full coverage run. Prints a live line about once a second (robot time t,\n"
    "camera coverage C, distance D_a, efficiency E, state), then the summary, the false-colour\n"
    "coverage map and the run record's folder.\n"
    "\n"
    "The robot's clock is lockstep (20 ms of robot time per control cycle), so the robot's run\n"
    "is the same every time, and it waits for the camera (a frame every 1/20 s of robot time)\n"
    "whenever that falls two frames behind, so C differs by a few hundredths of a point at\n"
    "most from one run to the next; --speedup caps it at X robot seconds per wall second\n"
    "(default 20: the paper tray's run of about 4 robot minutes takes about 13 s; 0: no cap,\n"
    "about 5 s on two cores).\n"
    "Default world: the paper's 75 x 75 cm tray. Default --out: a new folder in the temporary\n"
    "directory ($TMPDIR or /tmp), coverd-demo-XXXXXX; the run record is a folder inside it.\n"
    "While it runs, 'coverctl --socket PATH status|tail|map --out PNG' works on the socket it\n"
    "names.";

struct Live {
  json metrics;  // the latest metrics event
  json end;      // the run's end event
  json record;   // its record
  std::string run;
  bool started = false;
  int rc = cli::kOk;
};

std::string fmt_num(const json& v, const char* f) {
  if (!v.is_number()) return "--";
  char b[32];
  std::snprintf(b, sizeof b, f, v.get<double>());
  return b;
}

std::string live_line(const json& m) {
  char b[160];
  std::snprintf(b, sizeof b, "t=%7.1f s  C=%6s %%  D_a=%7.3f m  E=%6s  %s", m.value("t_s", 0.0),
                fmt_num(m["C"], "%.1f").c_str(), m.value("D_a", 0.0),
                fmt_num(m["E"], "%.3f").c_str(), m.value("state", "").c_str());
  return b;
}

// The true coverage of the run's trace.jsonl (the emulator's true poses), or NaN.
double true_coverage(const fs::path& trace, const config::World& world, double radius_m) {
  try {
    emu::TruthMap truth(world, radius_m, 0.002);
    std::ifstream in(trace);
    std::size_t n = 0;
    for (std::string line; std::getline(in, line); ++n) {
      const json p = json::parse(line);
      truth.add_pose(p["x_m"].get<double>(), p["y_m"].get<double>());
    }
    return n ? truth.summary().coverage_percent : std::nan("");
  } catch (const std::exception&) {
    return std::nan("");
  }
}

int run(const config::World& world, const std::string& world_label, fs::path out, double speedup) {
  auto logger = spdlog::stderr_color_mt("coverd");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("coverd demo: %l: %v");
  spdlog::set_level(spdlog::level::warn);  // the live lines tell the story
  std::signal(SIGPIPE, SIG_IGN);

  std::error_code ec;
  const fs::path tmp = fs::temp_directory_path(ec);
  if (out.empty()) {
    std::string dir = ((ec ? fs::path("/tmp") : tmp) / "coverd-demo-XXXXXX").string();
    if (!::mkdtemp(dir.data())) {
      std::cerr << "coverd demo: cannot create a folder in " << tmp << '\n';
      return cli::kRuntimeFailure;
    }
    out = dir;
  } else if (fs::create_directories(out, ec); ec) {
    std::cerr << "coverd demo: " << out.string() << ": cannot create the folder: " << ec.message()
              << '\n';
    return cli::kBadInput;
  }
  out = fs::absolute(out);
  // The socket in a short folder of its own (a socket path holds at most 107 bytes).
  std::string sock_dir = "/tmp/coverd-demo-sock-XXXXXX";
  if (!::mkdtemp(sock_dir.data())) {
    std::cerr << "coverd demo: cannot create a folder for the control socket in /tmp\n";
    return cli::kRuntimeFailure;
  }

  config::Config c;
  c.source = "coverd demo";
  c.serial.device = "emulator";
  c.emulator.clock = config::EmulatorClock::lockstep;
  c.emulator.dt_ms = 20;
  c.camera.source = "sim";
  c.arena = {world.width_m, world.height_m};
  c.control_socket = sock_dir + "/control.sock";
  c.records_dir = out.string();

  std::printf(
      "coverd demo: one coverage run of %s, everything simulated, nothing to plug in.\n"
      "  robot   an emulated Khepera (53 mm, 8 IR sensors, encoders) on a real pseudo-terminal,\n"
      "          driven over the Khepera serial protocol, as the daemon drives a real one\n"
      "  camera  a rendered wall camera filming the tray from the side; coverage C is measured\n"
      "          on its frames, as in the paper (reference frame, threshold, deskewed map)\n"
      "  metrics C (camera), D_a (encoders), E = D_a / (D_m x C/100), live below every second\n"
      "  socket  %s  (try: coverctl --socket %s tail)\n"
      "  record  %s\n"
      "  clock   lockstep, %s\n\n",
      world_label.c_str(), c.control_socket.c_str(), c.control_socket.c_str(), out.string().c_str(),
      speedup > 0 ? ("up to " + fmt_num(speedup, "%g") + "x real time").c_str()
                  : "as fast as the machine goes");
  std::fflush(stdout);

  asio::io_context io(1);
  Live live;
  Service* service_ptr = nullptr;
  const auto t0 = Clock::now();
  bool done = false;
  auto finish = [&](int rc) {
    if (done) return;
    done = true;
    live.rc = rc;
    asio::post(io, [&] { service_ptr->shutdown([&io] { io.stop(); }); });
  };

  ServiceOptions options;
  options.config = c;
  options.world = world;
  options.lockstep_max_speedup = speedup;
  options.observer = [&](const std::string& method, const json& p) {
    if (method == "link" && p.value("link", "") == "serial" && p.value("state", "") == "up" &&
        !live.started) {
      live.started = true;
      asio::post(io, [&] {
        std::string id;
        if (auto error = service_ptr->start_run("demo", id)) {
          std::cerr << "coverd demo: cannot start the run: " << error->message << '\n';
          finish(cli::kRuntimeFailure);
          return;
        }
        live.run = id;
      });
    } else if (method == "metrics") {
      live.metrics = p;
    } else if (method == "run" && p.value("state", "") != "started") {
      live.end = p;
    } else if (method == "record") {
      live.record = p;
      finish(live.end.value("state", "") == "finished" ? cli::kOk : cli::kRuntimeFailure);
    }
  };

  CameraFeedOptions fo;
  fo.config = c;
  fo.world = world;
  std::unique_ptr<CoverageFeed> feed;
  try {
    feed = std::make_unique<CameraFeed>(io.get_executor(), fo);
  } catch (const std::exception& e) {
    std::cerr << "coverd demo: the rendered camera: " << e.what() << '\n';
    return cli::kBadInput;
  }
  Service service(io, options, std::move(feed));
  service_ptr = &service;
  try {
    service.start();
  } catch (const std::exception& e) {
    std::cerr << "coverd demo: " << e.what() << '\n';
    return cli::kRuntimeFailure;
  }

  asio::steady_timer ticker(io);
  std::function<void()> tick = [&] {
    ticker.expires_after(std::chrono::seconds(1));
    ticker.async_wait([&](const boost::system::error_code& e) {
      if (e || done) return;
      if (live.metrics.is_object()) {
        std::printf("  %s\n", live_line(live.metrics).c_str());
        std::fflush(stdout);
      }
      tick();
    });
  };
  tick();
  asio::signal_set signals(io);
  cli::add_stop_signals(signals);
  signals.async_wait([&](const boost::system::error_code& e, int signal) {
    if (e) return;
    std::fprintf(stderr, "coverd demo: %s; stopping the robot and the run\n",
                 cli::signal_name(signal));
    finish(cli::kRuntimeFailure);
  });
  asio::steady_timer link_guard(io);
  link_guard.expires_after(std::chrono::seconds(10));
  link_guard.async_wait([&](const boost::system::error_code& e) {
    if (e || live.started) return;
    std::cerr << "coverd demo: the emulated robot's serial link did not come up within 10 s\n";
    finish(cli::kRuntimeFailure);
  });
  io.run();
  signals.cancel();
  ticker.cancel();
  link_guard.cancel();
  service.settle_after_stop();
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::error_code ignored;
  fs::remove_all(sock_dir, ignored);

  if (!live.end.is_object()) {
    std::cerr << "coverd demo: the run did not end\n";
    return cli::kRuntimeFailure;
  }
  const json& m = live.metrics;
  const fs::path dir =
      live.record.is_object() ? fs::path(live.record.value("dir", "")) : out / live.run;
  const double c_true = true_coverage(dir / "trace.jsonl", world, c.robot.radius_m());
  std::printf("  %s\n\n", live_line(m).c_str());
  std::printf("run %s %s: %s\n", live.end.value("run", "").c_str(),
              live.end.value("state", "").c_str(), live.end.value("reason", "").c_str());
  std::printf("  robot time %.1f s in %.1f s of wall time\n", m.value("t_s", 0.0), wall_s);
  std::printf("  coverage C   %s %%  (camera; A_t %s, A_o %s, A_r %s pixels)\n",
              fmt_num(m["C"], "%.2f").c_str(), fmt_num(m["A_t"], "%.0f").c_str(),
              fmt_num(m["A_o"], "%.0f").c_str(), fmt_num(m["A_r"], "%.0f").c_str());
  std::printf("  true C       %s %%  (the emulator's true poses, trace.jsonl)\n",
              fmt_num(c_true, "%.2f").c_str());
  std::printf("  distance D_a %.3f m  (encoders), minimum D_m %s m\n", m.value("D_a", 0.0),
              fmt_num(m["D_m"], "%.3f").c_str());
  std::printf("  efficiency E %s  (D_a / (D_m x C/100); near 1: little floor covered twice)\n",
              fmt_num(m["E"], "%.3f").c_str());
  const json map = live.record.is_object() ? live.record["map"] : json();
  // Stopped by a signal, the demo may end before the record's event: the file tells.
  std::error_code exists_ec;
  const std::string map_path = map.is_string()                          ? map.get<std::string>()
                               : fs::exists(dir / "map.png", exists_ec) ? (dir / "map.png").string()
                                                                        : "(none)";
  std::printf("coverage map (false colour: blue covered, maroon obstacle, yellow missed):\n  %s\n",
              map_path.c_str());
  std::printf(
      "run record (summary.json, metrics.jsonl, odometry.jsonl, trace.jsonl, map.png):\n"
      "  %s\n",
      dir.string().c_str());
  std::fflush(stdout);
  return live.rc;
}

}  // namespace

int run_demo(int argc, char** argv) {
  std::string world_path;
  std::string out;
  double speedup = 20.0;
  po::options_description desc("Options", 100, 50);
  desc.add_options()("world", po::value(&world_path)->value_name("FILE"),
                     "world file (JSON); default: the built-in paper tray")(
      "out", po::value(&out)->value_name("DIR"),
      "where the run record goes; default: a new $TMPDIR/coverd-demo-XXXXXX")(
      "speedup", po::value(&speedup)->value_name("X"),
      "at most X robot seconds per wall second; 0: no cap (default 20)");
  po::variables_map vm;
  if (auto code = cli::parse_options("demo", kDemoUsage, desc, argc, argv, vm)) return *code;
  if (!std::isfinite(speedup) || speedup < 0)
    return cli::usage_error("demo", "--speedup must be 0 (no cap) or a positive number");
  config::World world;
  std::string label = "the paper's tray (75 x 75 cm, built in)";
  try {
    if (world_path.empty()) {
      world = config::paper_tray();
    } else {
      world = config::load_world(world_path);
      config::check_start_clearance(world, config::RobotParams{}.radius_m(), world_path);
      label = world_path;
    }
  } catch (const config::InputError& e) {
    std::cerr << "coverd demo: " << e.what() << '\n';
    return cli::kBadInput;
  }
  return run(world, label, out, speedup);
}

}  // namespace coverd::daemon
