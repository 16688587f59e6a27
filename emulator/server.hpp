#pragma once
// The emulated Khepera on a pseudo-terminal: frames command lines from the pty master, runs
// them through the CommandProcessor, and writes the replies back, with the clock, line timing
// and faults of khepera-emu. Used by khepera-emu and, in-process, by replay mode and tests.
//
// Clocks: lockstep advances the simulation dt per H command (deterministic, as fast as the
// client); realtime follows the wall clock times `speedup`, and `baud` delays each command and
// reply by its byte time on an 8N2 line (11 bits a byte), scaled by the speed-up.
//
// Thread-bound to its executor; start() and stop() from that thread.

#include <boost/asio/posix/stream_descriptor.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "config/config.hpp"
#include "emulator/command_processor.hpp"
#include "emulator/faults.hpp"
#include "emulator/pty.hpp"
#include "emulator/sim_robot.hpp"
#include "khepera/asio.hpp"
#include "khepera/codec.hpp"

namespace coverd::emu {

struct ServerOptions {
  std::string link_path;  // --link: symlink to the slave ("" for none)
  config::EmulatorClock clock = config::EmulatorClock::lockstep;  // --clock
  double dt_s = 0.01;                                             // --dt-ms: lockstep step per H
  double speedup = 1.0;                                           // --speedup: realtime only
  int baud = 38400;               // --baud: realtime line timing; 0 for none
  double trace_period_s = 0.01;   // realtime: simulated time between trace records
  std::vector<FaultSpec> faults;  // --fault
  std::uint64_t seed = 1;         // --seed
};

class PtyServer {
 public:
  PtyServer(asio::any_io_executor ex, SimRobot& robot, CommandProcessor& processor,
            ServerOptions options);
  ~PtyServer();
  PtyServer(const PtyServer&) = delete;
  PtyServer& operator=(const PtyServer&) = delete;

  // Opens the pty, points the link at it, starts serving. ec and detail on failure.
  std::error_code start(std::string& detail);
  // Stops serving, closes the pty and removes the link.
  void stop();

  const std::string& tty() const { return pty_.slave_path(); }
  const FaultCounts& fault_counts() const { return faults_.counts(); }
  std::uint64_t commands() const { return commands_; }

  // Observers, called on the executor's thread.
  std::function<void(std::string_view line)> on_command;     // every framed command line
  std::function<void(const SimRobot&)> on_step;              // after each simulation advance
  std::function<void(const std::string& message)> on_event;  // disconnects, resets, errors

 private:
  using Clock = std::chrono::steady_clock;
  asio::awaitable<void> serve();
  asio::awaitable<void> tick();
  asio::awaitable<void> handle(const khepera::LineFramer::Line& line);
  asio::awaitable<void> sleep_until(Clock::time_point t);
  asio::awaitable<void> disconnect(double away_s);
  std::error_code open_pty(std::string& detail);
  void advance_to(Clock::time_point wall);  // realtime: the simulation catches up with `wall`
  void emit(const std::string& message);
  Clock::duration byte_time(std::size_t bytes) const;

  asio::any_io_executor ex_;
  SimRobot& robot_;
  CommandProcessor& processor_;
  ServerOptions options_;
  FaultInjector faults_;
  PtyPair pty_;
  asio::posix::stream_descriptor master_;
  asio::steady_timer sleep_timer_;
  asio::steady_timer tick_timer_;
  khepera::LineFramer framer_;
  Clock::time_point wall_start_;
  Clock::time_point rx_free_{};
  Clock::time_point tx_free_{};
  double last_trace_s_ = -1.0;
  std::uint64_t commands_ = 0;
  bool running_ = false;
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace coverd::emu
