#pragma once
// Opens the robot for a tool or the daemon: a tty path (a real Khepera, or an external
// khepera-emu's link), or "emulator": an emulated Khepera on an internal pty, served from its
// own thread, so the production serial path is used either way.

#include <memory>
#include <optional>
#include <string>

#include "config/config.hpp"
#include "config/world.hpp"
#include "emulator/emulator_thread.hpp"
#include "khepera/driver.hpp"

namespace coverd::daemon {

struct DeviceOptions {
  std::string device = "emulator";  // serial.device
  int baud = 38400;                 // serial.baud
  config::World world;              // replay mode only
  config::RobotParams robot;        // replay mode: the emulated body, as configured
  config::EmulatorConfig emulator;  // replay mode only
  emu::EmulatorParams model;        // replay mode only
  std::uint64_t seed = 1;
  std::string trace_path;  // replay mode: true pose trace
};

class RobotDevice {
 public:
  // Starts the internal emulator when device is "emulator". Throws std::runtime_error with a
  // message for a person when that fails.
  explicit RobotDevice(const DeviceOptions& options);
  ~RobotDevice();

  // The path the driver opens.
  const std::string& path() const { return path_; }
  // The internal emulator, or null with a real device.
  emu::EmulatorThread* emulator() { return emulator_.get(); }
  std::unique_ptr<khepera::LinkOpener> opener(const asio::any_io_executor& ex) const;

 private:
  std::unique_ptr<emu::EmulatorThread> emulator_;
  std::string temp_dir_;  // holds the emulator's link, removed with the device
  std::string path_;
  int baud_;
};

khepera::DriverOptions driver_options(const config::SerialConfig& serial);

}  // namespace coverd::daemon
