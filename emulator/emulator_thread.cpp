#include "emulator/emulator_thread.hpp"

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <future>

#include "emulator/command_processor.hpp"
#include "emulator/trace.hpp"

namespace coverd::emu {
namespace {

EmulatorTruth truth_of(const SimRobot& robot) {
  return {robot.pose(),       robot.time_s(),   robot.counters(),
          robot.in_contact(), robot.contacts(), robot.distance_m()};
}

}  // namespace

struct EmulatorThread::State {
  explicit State(const EmulatorSetup& setup)
      : robot(setup.world, setup.robot, setup.model, setup.server.seed),
        processor(robot),
        server(io.get_executor(), robot, processor, setup.server) {}
  boost::asio::io_context io;
  SimRobot robot;
  CommandProcessor processor;
  PtyServer server;
  std::unique_ptr<TraceWriter> trace;
};

EmulatorThread::EmulatorThread(EmulatorSetup setup) : setup_(std::move(setup)) {}

EmulatorThread::~EmulatorThread() {
  stop();
}

std::error_code EmulatorThread::start(std::string& detail) {
  state_ = std::make_unique<State>(setup_);
  State& s = *state_;
  if (!setup_.trace_path.empty()) {
    try {
      s.trace = std::make_unique<TraceWriter>(setup_.trace_path);
    } catch (const std::system_error& e) {
      detail = e.what();
      return e.code();
    }
  }
  s.server.on_step = [this](const SimRobot& robot) {
    if (state_->trace) state_->trace->write(robot);
    if (observer) observer(robot);
    std::lock_guard lock(mutex_);
    truth_ = truth_of(robot);
    faults_ = state_->server.fault_counts();
  };
  s.server.on_command = [this](std::string_view line) {
    if (!record_commands) return;
    std::lock_guard lock(mutex_);
    commands_.emplace_back(line);
  };
  s.server.on_event = [this](const std::string& message) {
    std::lock_guard lock(mutex_);
    events_.push_back(message);
    if (record_commands) commands_.push_back("# " + message);
    tty_ = state_->server.tty();
    faults_ = state_->server.fault_counts();
  };
  std::promise<std::pair<std::error_code, std::string>> started;
  auto ready = started.get_future();
  thread_ = std::thread([this, &started] {
    State& st = *state_;
    std::string why;
    const auto ec = st.server.start(why);
    {
      std::lock_guard lock(mutex_);
      tty_ = st.server.tty();
    }
    started.set_value({ec, why});
    if (ec) return;
    auto work = boost::asio::make_work_guard(st.io);
    st.io.run();
  });
  auto [ec, why] = ready.get();
  if (ec) {
    thread_.join();
    state_.reset();
    detail = why;
  }
  return ec;
}

void EmulatorThread::place(const TruePose& pose) {
  if (!state_) return;
  boost::asio::post(state_->io, [this, pose] {
    SimRobot& robot = state_->robot;
    robot.place(pose);
    std::lock_guard lock(mutex_);
    truth_ = truth_of(robot);
  });
}

void EmulatorThread::stop() {
  if (!thread_.joinable()) return;
  boost::asio::post(state_->io, [this] {
    state_->server.stop();
    state_->io.stop();
  });
  thread_.join();
  if (state_->trace) state_->trace->flush();
  std::lock_guard lock(mutex_);
  faults_ = state_->server.fault_counts();
}

std::string EmulatorThread::tty() const {
  std::lock_guard lock(mutex_);
  return tty_;
}

EmulatorTruth EmulatorThread::truth() const {
  std::lock_guard lock(mutex_);
  return truth_;
}

std::vector<std::string> EmulatorThread::commands() const {
  std::lock_guard lock(mutex_);
  return commands_;
}

FaultCounts EmulatorThread::faults() const {
  std::lock_guard lock(mutex_);
  return faults_;
}

std::vector<std::string> EmulatorThread::events() const {
  std::lock_guard lock(mutex_);
  return events_;
}

}  // namespace coverd::emu
