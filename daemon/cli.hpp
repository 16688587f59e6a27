#pragma once
// What every coverd subcommand shares: exit codes (PRODUCT.md), usage errors, option parsing.

#include <boost/asio/signal_set.hpp>
#include <boost/program_options.hpp>
#include <optional>
#include <string>

namespace coverd::cli {

inline constexpr int kOk = 0;
inline constexpr int kRuntimeFailure = 1;
inline constexpr int kBadInput = 2;  // bad usage or bad input files

// Prints "coverd <command>: message" and a hint to --help on stderr; returns kBadInput.
int usage_error(const std::string& command, const std::string& message);

// Parses argv against `desc` (after the subcommand words). Handles --help (prints `usage` and
// the options) and --version, and reports unknown or malformed options. Returns an exit code when the program
// should end now.
std::optional<int> parse_options(const std::string& command, const std::string& usage,
                                 boost::program_options::options_description& desc, int argc,
                                 char** argv, boost::program_options::variables_map& vm);

// The signals that end a program driving the robot, added to `signals`: SIGINT and SIGTERM, and
// SIGHUP and SIGQUIT (the terminal or session it ran in went away, or a quit key). Each is
// caught so the robot is stopped and the run ended cleanly, never the process killed with the
// wheels turning.
void add_stop_signals(boost::asio::signal_set& signals);
const char* signal_name(int signal);  // "SIGTERM", ...

}  // namespace coverd::cli
