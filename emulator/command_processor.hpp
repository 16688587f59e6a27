#pragma once
// The Khepera ROM's command interpreter over a SimRobot: one command line in, its reply bytes
// out, exactly as khepera-protocol.md's command table describes (errors included). No I/O and no
// clock: the caller frames lines, advances time and writes replies. Thread-bound.

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <string_view>

#include "emulator/sim_robot.hpp"

namespace coverd::khepera {
struct ParsedCommand;
}

namespace coverd::emu {

class CommandProcessor {
 public:
  explicit CommandProcessor(SimRobot& robot);

  // One line without its terminator. Returns the reply with its CR LF, or "" for a line that
  // gets no reply (an empty line). Unknown letter: "Command not found"; wrong argument count,
  // bad number, out-of-range channel or address: "z,Protocol error". D and P clamp.
  std::string handle(std::string_view line);
  // Reply to a line longer than the ROM's 255 characters.
  static std::string_view overlong_reply();
  // The boot banner the ROM prints after a reset, CR LF terminated lines.
  static std::string_view banner();

  // Power-on state: the robot's reset() plus LEDs off, bus bytes 0, default PID gains.
  void reset();

  std::array<bool, 2> leds() const { return leds_; }

 private:
  std::string dispatch(const khepera::ParsedCommand& cmd);

  SimRobot& robot_;
  std::minstd_rand rng_{0x4b48};  // A/D channel noise only
  std::array<bool, 2> leds_{};
  std::array<std::uint8_t, 64> bus_{};
  std::array<int, 3> speed_pid_{3800, 800, 100};
  std::array<int, 3> position_pid_{3000, 20, 4000};
};

}  // namespace coverd::emu
