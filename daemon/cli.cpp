#include "daemon/cli.hpp"

#include <csignal>
#include <iostream>
#include <typeinfo>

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
  desc.add_options()("help,h", "print this help and exit");
  try {
    const auto parsed = po::command_line_parser(argc, argv).options(desc).run();
    po::store(parsed, vm);
    if (vm.count("help")) {
      std::cout << usage << "\n\n" << desc << '\n';
      return kOk;
    }
    // No subcommand takes arguments besides its options: a stray word (a path whose --out was
    // forgotten) would otherwise be dropped without a word.
    if (const auto extra = po::collect_unrecognized(parsed.options, po::include_positional);
        !extra.empty())
      return usage_error(command, "unexpected argument '" + extra.front() + "'");
    // An unsigned option takes "-1" as 2^32 - 1 (Boost reads it through lexical_cast).
    for (const auto& option : parsed.options) {
      const auto it = vm.find(option.string_key);
      if (it == vm.end() || it->second.defaulted() || option.value.empty()) continue;
      const std::type_info& type = it->second.value().type();
      const bool is_unsigned = type == typeid(unsigned) || type == typeid(unsigned long) ||
                               type == typeid(unsigned long long);
      if (is_unsigned && option.value.front().find('-') != std::string::npos)
        return usage_error(command, "--" + option.string_key + " must be a number >= 0, not '" +
                                        option.value.front() + "'");
    }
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
