#include "emulator/command_processor.hpp"

#include <algorithm>
#include <span>

#include "khepera/codec.hpp"

namespace coverd::emu {

namespace {

using khepera::kCommandNotFound;
using khepera::kProtocolError;

constexpr std::string_view kKnownLetters = "ABCDEFGHIJKLNOPRTW";
constexpr std::string_view kVersionReply = "b,5.01,5.00\r\n";
// No turret is fitted to the emulated robot. A syntactically valid T gets this z-reply (the
// uKOS style "z,<text>" error), so a driver sees a protocol error, not a silent timeout.
constexpr std::string_view kNoTurret = "z,Turret not present\r\n";
constexpr int kMaxTurretId = 31;  // 0-23 K-Team, 24-31 user turrets
constexpr int kBusSize = 64;

// Plausible A/D levels of an idle Khepera with no General I/O turret: 0 battery-ish, 1-2 base
// channels, 3-5 floating user channels.
constexpr std::array<int, 6> kAnalogLevels{600, 480, 350, 12, 12, 12};

std::string str(std::string_view s) {
  return std::string(s);
}

}  // namespace

CommandProcessor::CommandProcessor(SimRobot& robot) : robot_(robot) {}

std::string_view CommandProcessor::overlong_reply() {
  return kProtocolError;
}

std::string_view CommandProcessor::banner() {
  return "ROM of minirobot KHEPERA, Edoardo Franzi K-Team S.A. October 22, 1998 Rev. 5.01\r\n"
         "Serial Communication Protocol\r\n";
}

void CommandProcessor::reset() {
  robot_.reset();
  leds_ = {};
  bus_ = {};
  speed_pid_ = {3800, 800, 100};
  position_pid_ = {3000, 20, 4000};
}

std::string CommandProcessor::handle(std::string_view line) {
  if (line.empty()) return {};
  if (line.size() > khepera::kMaxLineLength) return str(overlong_reply());
  // An unknown upper-case letter is "Command not found" whatever follows it, as in the ROM.
  const char first = line.front();
  if (first >= 'A' && first <= 'Z' && kKnownLetters.find(first) == std::string_view::npos)
    return str(kCommandNotFound);
  khepera::ParsedCommand cmd;
  if (const std::error_code ec = khepera::parse_command(line, cmd)) {
    if (ec == khepera::CodecError::not_a_command) return str(kCommandNotFound);
    if (ec == khepera::CodecError::line_too_long) return str(overlong_reply());
    return str(kProtocolError);  // bad_syntax, number_out_of_range
  }
  return dispatch(cmd);
}

std::string CommandProcessor::dispatch(const khepera::ParsedCommand& cmd) {
  const auto& a = cmd.args;
  const std::size_t n = cmd.argc;
  const auto ack = [&cmd] { return khepera::encode_reply(cmd.letter); };
  const auto values = [&cmd](std::span<const std::int32_t> v) {
    return khepera::encode_reply(cmd.letter, v);
  };
  const auto pair = [&values](std::int32_t x, std::int32_t y) {
    const std::array<std::int32_t, 2> v{x, y};
    return values(v);
  };
  const auto eight = [&values](const std::array<int, 8>& in) {
    std::array<std::int32_t, 8> v{};
    std::copy(in.begin(), in.end(), v.begin());
    return values(v);
  };
  const auto in_range = [](std::int32_t v, int lo, int hi) { return v >= lo && v <= hi; };

  switch (cmd.letter) {
    case 'A':
    case 'F': {
      if (n != 3) break;
      std::array<int, 3>& gains = cmd.letter == 'A' ? speed_pid_ : position_pid_;
      gains = {a[0], a[1], a[2]};
      return ack();
    }
    case 'B':
      if (n != 0) break;
      return str(kVersionReply);
    case 'C':
      if (n != 2) break;
      robot_.set_position_target(a[0], a[1]);
      return ack();
    case 'D':
      if (n != 2) break;
      robot_.set_speed(a[0], a[1]);  // clamps to -127..127
      return ack();
    case 'E': {
      if (n != 0) break;
      const std::array<int, 2> s = robot_.measured_speed();
      return pair(s[0], s[1]);
    }
    case 'G':
      if (n != 2) break;
      robot_.set_counters(a[0], a[1]);
      return ack();
    case 'H': {
      if (n != 0) break;
      const std::array<std::int32_t, 2> c = robot_.counters();
      return pair(c[0], c[1]);
    }
    case 'I': {
      if (n != 1 || !in_range(a[0], 0, static_cast<int>(kAnalogLevels.size()) - 1)) break;
      std::uniform_int_distribution<int> noise(-2, 2);
      const std::int32_t v = std::clamp(kAnalogLevels[a[0]] + noise(rng_), 0, 1023);
      return values(std::span<const std::int32_t>(&v, 1));
    }
    case 'J':
      // The ROM's four-argument form, and KiKS's two-argument form for both wheels.
      if (n == 4) {
        robot_.set_profile(a[0], a[1], a[2], a[3]);
      } else if (n == 2) {
        robot_.set_profile(a[0], a[1], a[0], a[1]);
      } else {
        break;
      }
      return ack();
    case 'K': {
      if (n != 0) break;
      const std::array<WheelStatus, 2> s = robot_.status();
      const std::array<std::int32_t, 6> v{s[0].on_target, s[0].mode, s[0].error,
                                          s[1].on_target, s[1].mode, s[1].error};
      return values(v);
    }
    case 'L': {
      if (n != 2 || !in_range(a[0], 0, 1) || !in_range(a[1], 0, 2)) break;
      bool& led = leds_[static_cast<std::size_t>(a[0])];
      led = a[1] == 2 ? !led : a[1] == 1;
      return ack();
    }
    case 'N':
      if (n != 0) break;
      return eight(robot_.proximity());
    case 'O':
      if (n != 0) break;
      return eight(robot_.ambient());
    case 'P':
      if (n != 2) break;
      robot_.set_pwm(a[0], a[1]);  // clamps to -255..255
      return ack();
    case 'R': {
      if (n != 1 || !in_range(a[0], 0, kBusSize - 1)) break;
      const std::int32_t v = bus_[static_cast<std::size_t>(a[0])];
      return values(std::span<const std::int32_t>(&v, 1));
    }
    case 'W':
      // Data first, then address (khepera-protocol.md section 3).
      if (n != 2 || !in_range(a[0], 0, 255) || !in_range(a[1], 0, kBusSize - 1)) break;
      bus_[static_cast<std::size_t>(a[1])] = static_cast<std::uint8_t>(a[0]);
      return ack();
    case 'T':
      if (n != 1 || !in_range(a[0], 0, kMaxTurretId)) break;
      return str(kNoTurret);
    default:
      return str(kCommandNotFound);
  }
  return str(kProtocolError);
}

}  // namespace coverd::emu
