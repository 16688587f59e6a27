#include "daemon/cli.hpp"

#include <csignal>
#include <iostream>

#include "config/command_line.hpp"

namespace coverd::cli {

int usage_error(const std::string& command, const std::string& message) {
  std::cerr << "coverd " << command << ": " << message << "\nTry 'coverd " << command
            << " --help'.\n";
  return kBadInput;
}

std::optional<int> parse_options(const std::string& command, const std::string& usage,
                                 boost::program_options::options_description& desc, int argc,
                                 char** argv, boost::program_options::variables_map& vm) {
  namespace po = boost::program_options;
  desc.add_options()("help,h", "print this help and exit")("version", "print the version and exit");
  try {
    const auto parsed = po::command_line_parser(argc, argv).options(desc).run();
    po::store(parsed, vm);
    if (vm.count("help")) {
      std::cout << usage << "\n\n" << desc << '\n';
      return kOk;
    }
    if (vm.count("version")) {
      std::cout << "coverd " COVERD_VERSION "\n";
      return kOk;
    }
    if (const std::string problem = config::command_line_problem(parsed, vm); !problem.empty())
      return usage_error(command, problem);
    po::notify(vm);
  } catch (const po::error& e) {
    return usage_error(command, e.what());
  }
  return std::nullopt;
}

void add_stop_signals(boost::asio::signal_set& signals) {
  for (const int s : {SIGINT, SIGTERM, SIGHUP, SIGQUIT}) signals.add(s);
}

const char* signal_name(int signal) {
  switch (signal) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    case SIGHUP:
      return "SIGHUP";
    case SIGQUIT:
      return "SIGQUIT";
  }
  return "a signal";
}

}  // namespace coverd::cli
