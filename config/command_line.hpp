#pragma once
// What Boost.Program_options lets through on a command line, checked the same way by every
// program (coverd's subcommands, khepera-emu). Header-only: the config library itself does not
// link Boost.Program_options; its programs do.

#include <boost/program_options.hpp>
#include <string>
#include <typeinfo>

namespace coverd::config {

// "" when the parsed line is sound, else what is wrong with it, for a usage error:
//  - a stray argument: no program takes any besides its options, and it would be dropped
//    without a word ("sim --world W DIR" with --out forgotten wrote nothing);
//  - a negative value for an unsigned option, which Boost reads as 2^N - 1 (--seed -1).
inline std::string command_line_problem(const boost::program_options::parsed_options& parsed,
                                        const boost::program_options::variables_map& vm) {
  namespace po = boost::program_options;
  if (const auto extra = po::collect_unrecognized(parsed.options, po::include_positional);
      !extra.empty())
    return "unexpected argument '" + extra.front() + "'";
  for (const auto& option : parsed.options) {
    const auto it = vm.find(option.string_key);
    if (it == vm.end() || it->second.defaulted() || option.value.empty()) continue;
    const std::type_info& type = it->second.value().type();
    const bool is_unsigned = type == typeid(unsigned) || type == typeid(unsigned long) ||
                             type == typeid(unsigned long long);
    if (is_unsigned && option.value.front().find('-') != std::string::npos)
      return "--" + option.string_key + " must be a number >= 0, not '" + option.value.front() +
             "'";
  }
  return "";
}

}  // namespace coverd::config
