// coverd: the coverage robot's daemon and its offline tools. A thin dispatcher.

#include <cstring>
#include <iostream>
#include <string_view>

#include "daemon/cli.hpp"
#include "daemon/service/tools.hpp"
#include "daemon/tools.hpp"

namespace {

constexpr const char* kHelp =
    "Usage: coverd COMMAND [options]\n"
    "\n"
    "Runs a Khepera coverage robot and measures how well it covered.\n"
    "\n"
    "Commands:\n"
    "  demo         start here: one full coverage run, all simulated (emulated robot on a pty,\n"
    "               rendered camera, the daemon's run loop and socket), live C, D_a, E\n"
    "  daemon       the service: robot link, runs, control socket (coverctl), run records\n"
    "  drive        check a robot link: connect, drive a small square on odometry, stop\n"
    "  bench link   control-cycle rate over the robot link next to the line's limit\n"
    "  bench camera the live coverage-map update's cost per frame, next to plain OpenCV\n"
    "  bench planner\n"
    "               the planner on tray layouts made up from seeds: C and E, ideal and noisy\n"
    "  measure      the paper's camera coverage C of a recorded video (section 3)\n"
    "  metrics      the paper's equations (8) and (9) on given figures: C, D_m, E\n"
    "  sim          one coverage run, planner and physics in one process, true coverage\n"
    "\n"
    "'coverd COMMAND --help' describes each command. Exit status: 0 success, 1 runtime\n"
    "failure, 2 bad usage or bad input file. Logs go to stderr.\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace coverd;
  const std::string_view command = argc > 1 ? argv[1] : "";
  if (command == "--help" || command == "-h" || command == "help") {
    std::cout << kHelp;
    return cli::kOk;
  }
  if (command == "--version") {
    std::cout << "coverd " COVERD_VERSION "\n";
    return cli::kOk;
  }
  if (command == "demo") return daemon::run_demo(argc - 1, argv + 1);
  if (command == "daemon") return daemon::run_daemon(argc - 1, argv + 1);
  if (command == "drive") return daemon::run_drive(argc - 1, argv + 1);
  if (command == "bench") return daemon::run_bench(argc - 1, argv + 1);
  if (command == "measure") return daemon::run_measure(argc - 1, argv + 1);
  if (command == "metrics") return daemon::run_metrics(argc - 1, argv + 1);
  if (command == "sim") return daemon::run_sim(argc - 1, argv + 1);
  std::cerr << (command.empty() ? std::string("coverd: a command is required")
                                : "coverd: unknown command '" + std::string(command) + "'")
            << "\n\n"
            << kHelp;
  return cli::kBadInput;
}
