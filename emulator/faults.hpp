#pragma once
// Fault injection for the emulated serial line (khepera-emu --fault SPEC). A SPEC is
//   KIND=RATE[:ARG]   at random, with probability RATE per reply (per byte for garble)
//   KIND@TIME[:ARG]   once, when the simulated clock passes TIME seconds
// KIND is drop, garble, delay (ARG: milliseconds, default 250), disconnect (ARG: seconds the
// pty stays away, default 1, on the wall clock: a lockstep simulation stands still while no one
// is connected) or reset (the robot reboots: counters 0, motors off, banner; the command that
// met it gets no reply).
// Thread-bound; randomness from the seed only.

#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

namespace coverd::emu {

enum class FaultKind { drop, garble, delay, disconnect, reset };

struct FaultSpec {
  FaultKind kind = FaultKind::drop;
  double rate = 0.0;           // probability per reply (per byte for garble); 0 when timed
  std::optional<double> at_s;  // simulated time of a one-shot fault
  double arg = 0.0;            // delay: ms; disconnect: seconds away
};

// Parses one SPEC; throws std::invalid_argument with a message naming what is wrong.
FaultSpec parse_fault(std::string_view spec);

struct FaultCounts {
  std::uint64_t dropped = 0;
  std::uint64_t garbled_bytes = 0;
  std::uint64_t delayed = 0;
  std::uint64_t disconnects = 0;
  std::uint64_t resets = 0;
};

class FaultInjector {
 public:
  FaultInjector(std::vector<FaultSpec> specs, std::uint64_t seed);

  // Before a command is handled, at simulated time sim_s: is a robot reset due?
  bool reset_due(double sim_s);
  // Before a command is handled: is a disconnect due? Returns how long the pty stays away (s).
  std::optional<double> disconnect_due(double sim_s);

  struct ReplyFate {
    bool drop = false;
    double delay_ms = 0.0;
  };
  // Decides a reply's fate at simulated time sim_s; garbles its bytes in place (CR and LF included,
  // as a noisy line would).
  ReplyFate on_reply(std::string& reply, double sim_s);

  const FaultCounts& counts() const { return counts_; }
  bool empty() const { return specs_.empty(); }

 private:
  bool fires(FaultSpec& spec, double sim_s);
  std::vector<FaultSpec> specs_;
  std::vector<bool> fired_;
  std::mt19937_64 rng_;
  FaultCounts counts_;
};

}  // namespace coverd::emu
