#include "daemon/robot_device.hpp"

#include <stdlib.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>

#include "khepera/serial_link.hpp"

namespace coverd::daemon {

RobotDevice::RobotDevice(const DeviceOptions& options)
    : path_(options.device), baud_(options.baud) {
  if (options.device != "emulator") return;
  emu::EmulatorSetup setup;
  setup.world = options.world;
  setup.robot = options.robot;  // the body the odometry and the planner are told of
  setup.model = options.model;
  setup.server.clock = options.emulator.clock;
  setup.server.dt_s = options.emulator.dt_ms / 1000.0;
  setup.server.speedup = options.emulator.speedup;
  setup.server.baud = options.baud;
  setup.server.seed = options.seed;
  setup.trace_path = options.trace_path;
  // The emulator's pty comes back under another name after a disconnect; the link follows it.
  std::string dir = (std::filesystem::temp_directory_path() / "coverd-emu-XXXXXX").string();
  if (!::mkdtemp(dir.data())) throw std::runtime_error("cannot create a temporary directory");
  temp_dir_ = dir;
  setup.server.link_path = temp_dir_ + "/khepera";
  emulator_ = std::make_unique<emu::EmulatorThread>(std::move(setup));
  std::string detail;
  if (emulator_->start(detail)) throw std::runtime_error("cannot start the emulator: " + detail);
  path_ = emulator_->link();
}

RobotDevice::~RobotDevice() {
  emulator_.reset();
  if (!temp_dir_.empty()) {
    std::error_code ignored;
    std::filesystem::remove_all(temp_dir_, ignored);
  }
}

std::unique_ptr<khepera::LinkOpener> RobotDevice::opener(const asio::any_io_executor& ex) const {
  return std::make_unique<khepera::SerialOpener>(ex, path_, baud_);
}

khepera::DriverOptions driver_options(const config::SerialConfig& serial) {
  khepera::DriverOptions o;
  o.timeout = std::chrono::milliseconds(serial.timeout_ms);
  o.baud = serial.baud;
  o.retries = serial.retries;
  o.down_after_failures = serial.down_after_failures;
  o.backoff_min = std::chrono::milliseconds(serial.backoff_min_ms);
  o.backoff_max = std::chrono::milliseconds(serial.backoff_max_ms);
  return o;
}

}  // namespace coverd::daemon
