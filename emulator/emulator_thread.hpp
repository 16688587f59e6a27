#pragma once
// An emulated Khepera on a real pty, served from a thread of its own, as a separate
// khepera-emu process would be. For replay mode, `coverd drive`, benchmarks and tests.
// start(), stop() and the accessors are thread-safe; `observer` runs on the emulator's thread.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "config/robot_params.hpp"
#include "config/world.hpp"
#include "emulator/server.hpp"
#include "emulator/sim_robot.hpp"

namespace coverd::emu {

struct EmulatorSetup {
  config::World world;
  config::RobotParams robot;
  EmulatorParams model;
  ServerOptions server;    // server.link_path may be empty: then only the tty path is known
  std::string trace_path;  // "" for no trace file
};

// A copy of the emulator's truth after its latest step.
struct EmulatorTruth {
  TruePose pose;
  double time_s = 0.0;
  std::array<std::int32_t, 2> counts{};
  bool in_contact = false;
  int contacts = 0;
  double distance_m = 0.0;
};

class EmulatorThread {
 public:
  explicit EmulatorThread(EmulatorSetup setup);
  ~EmulatorThread();
  EmulatorThread(const EmulatorThread&) = delete;
  EmulatorThread& operator=(const EmulatorThread&) = delete;

  // Called on the emulator's thread after every simulation step. Set before start().
  std::function<void(const SimRobot&)> observer;
  // Keep every command line received, with "# event" lines between them for disconnects and
  // resets (for tests). Set before start().
  bool record_commands = false;

  // Opens the pty and starts serving; returns once the pty accepts a client.
  std::error_code start(std::string& detail);
  void stop();

  std::string tty() const;
  const std::string& link() const { return setup_.server.link_path; }
  EmulatorTruth truth() const;
  // Puts the robot down at `pose`, at rest (SimRobot::place), on the emulator's thread before
  // the next command it serves; truth() shows it once done. Does nothing before start().
  void place(const TruePose& pose);
  std::vector<std::string> commands() const;
  FaultCounts faults() const;
  std::vector<std::string> events() const;  // disconnects, resets, errors, in order

 private:
  struct State;
  EmulatorSetup setup_;
  std::unique_ptr<State> state_;
  std::thread thread_;
  mutable std::mutex mutex_;
  EmulatorTruth truth_;
  std::vector<std::string> commands_;
  std::vector<std::string> events_;
  std::string tty_;
  FaultCounts faults_;
};

}  // namespace coverd::emu
