#include "emulator/faults.hpp"

#include <charconv>
#include <stdexcept>

namespace coverd::emu {
namespace {

// Times and delays are at most a day (in seconds or milliseconds): "inf" parses too, and
// overflowed the clock. Rates are probabilities.
double parse_number(std::string_view text, std::string_view spec, std::string_view what,
                    double max = 86400.0) {
  double value = 0.0;
  const auto* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end || !(value >= 0.0) || !(value <= max)) {
    std::string bound = std::to_string(max);
    bound.erase(bound.find_last_not_of('0') + 1);
    if (bound.back() == '.') bound.pop_back();
    throw std::invalid_argument("fault '" + std::string(spec) + "': " + std::string(what) +
                                " must be a number from 0 to " + bound + ", got '" +
                                std::string(text) + "'");
  }
  return value;
}

FaultKind parse_kind(std::string_view name, std::string_view spec) {
  if (name == "drop") return FaultKind::drop;
  if (name == "garble") return FaultKind::garble;
  if (name == "delay") return FaultKind::delay;
  if (name == "disconnect") return FaultKind::disconnect;
  if (name == "reset") return FaultKind::reset;
  throw std::invalid_argument("fault '" + std::string(spec) + "': unknown kind '" +
                              std::string(name) +
                              "'; expected drop, garble, delay, disconnect or reset");
}

}  // namespace

FaultSpec parse_fault(std::string_view spec) {
  const auto sep = spec.find_first_of("=@");
  if (sep == std::string_view::npos)
    throw std::invalid_argument("fault '" + std::string(spec) +
                                "': expected KIND=RATE[:ARG] or KIND@SECONDS[:ARG]");
  FaultSpec out;
  out.kind = parse_kind(spec.substr(0, sep), spec);
  std::string_view rest = spec.substr(sep + 1);
  std::string_view arg;
  if (const auto colon = rest.find(':'); colon != std::string_view::npos) {
    arg = rest.substr(colon + 1);
    rest = rest.substr(0, colon);
  }
  if (spec[sep] == '=') {
    out.rate = parse_number(rest, spec, "RATE", 1.0);
  } else {
    out.at_s = parse_number(rest, spec, "SECONDS");
  }
  switch (out.kind) {
    case FaultKind::delay:
      out.arg = arg.empty() ? 250.0 : parse_number(arg, spec, "the delay in ms");
      break;
    case FaultKind::disconnect:
      out.arg = arg.empty() ? 1.0 : parse_number(arg, spec, "the time away in seconds");
      break;
    default:
      if (!arg.empty())
        throw std::invalid_argument("fault '" + std::string(spec) + "': takes no ':ARG'");
  }
  if (out.kind == FaultKind::garble && out.at_s)
    throw std::invalid_argument("fault '" + std::string(spec) +
                                "': garble takes a rate, not a time");
  return out;
}

FaultInjector::FaultInjector(std::vector<FaultSpec> specs, std::uint64_t seed)
    : specs_(std::move(specs)), fired_(specs_.size(), false), rng_(seed ^ 0x6661756c74ULL) {}

bool FaultInjector::fires(FaultSpec& spec, double sim_s) {
  const auto i = static_cast<std::size_t>(&spec - specs_.data());
  if (spec.at_s) {
    if (fired_[i] || sim_s < *spec.at_s) return false;
    fired_[i] = true;
    return true;
  }
  return spec.rate > 0.0 && std::bernoulli_distribution(spec.rate)(rng_);
}

bool FaultInjector::reset_due(double sim_s) {
  bool due = false;
  for (auto& spec : specs_)
    if (spec.kind == FaultKind::reset && fires(spec, sim_s)) due = true;
  if (due) ++counts_.resets;
  return due;
}

std::optional<double> FaultInjector::disconnect_due(double sim_s) {
  std::optional<double> away;
  for (auto& spec : specs_)
    if (spec.kind == FaultKind::disconnect && fires(spec, sim_s)) away = spec.arg;
  if (away) ++counts_.disconnects;
  return away;
}

FaultInjector::ReplyFate FaultInjector::on_reply(std::string& reply, double sim_s) {
  ReplyFate fate;
  for (auto& spec : specs_) {
    switch (spec.kind) {
      case FaultKind::drop:
        if (fires(spec, sim_s)) fate.drop = true;
        break;
      case FaultKind::delay:
        if (fires(spec, sim_s)) fate.delay_ms += spec.arg;
        break;
      case FaultKind::garble:
        for (char& c : reply) {
          if (!std::bernoulli_distribution(spec.rate)(rng_)) continue;
          c = static_cast<char>(c ^ (1 << std::uniform_int_distribution<int>(0, 7)(rng_)));
          ++counts_.garbled_bytes;
        }
        break;
      default:
        break;
    }
  }
  if (fate.drop) ++counts_.dropped;
  if (fate.delay_ms > 0) ++counts_.delayed;
  return fate;
}

}  // namespace coverd::emu
