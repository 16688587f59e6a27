// The run loop over the production serial path to the emulator on a pty: what the robot is
// told, in which order, when runs start, stop, finish and the daemon quits.

#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <filesystem>

#include "config/world.hpp"
#include "daemon/service/run_loop.hpp"
#include "daemon/sim_run.hpp"
#include "emulator/emulator_thread.hpp"
#include "khepera/serial_link.hpp"

namespace coverd::daemon {
namespace {

namespace fs = std::filesystem;

class RunLoopTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("coverd-loop-" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    emu::EmulatorSetup setup;
    setup.world = config::load_world(COVERD_SOURCE_DIR "/tests/daemon/small-tray.json");
    setup.server.clock = config::EmulatorClock::lockstep;
    setup.server.dt_s = 0.02;
    setup.server.link_path = (dir_ / "khepera").string();
    emulator_ = std::make_unique<emu::EmulatorThread>(setup);
    emulator_->record_commands = true;
    std::string detail;
    ASSERT_FALSE(emulator_->start(detail)) << detail;
    driver_ = std::make_unique<khepera::Driver>(
        io_.get_executor(),
        std::make_unique<khepera::SerialOpener>(io_.get_executor(), emulator_->link(), 38400),
        khepera::DriverOptions{});
    RunLoopOptions o;
    o.start_pose = setup.world.start;
    o.planner = planner_params(o.robot);
    o.lockstep = true;
    o.step_s = 0.02;
    o.lockstep_hold = [this] { return hold_; };
    RunLoopEvents events;
    events.on_started = [this] { ++started_; };
    events.on_cycle = [this](const CycleSample& s) {
      last_ = s;
      if (on_cycle_) on_cycle_(s);
    };
    events.on_end = [this](const RunEnd& e) { end_ = e; };
    loop_ = std::make_unique<RunLoop>(io_.get_executor(), *driver_, o, std::move(events));
    loop_->start();
    run_until([this] { return driver_->state() == khepera::LinkState::up; });
  }
  void TearDown() override {
    loop_.reset();
    driver_.reset();
    emulator_->stop();
    fs::remove_all(dir_);
  }
  template <class F>
  bool run_until(F done, std::chrono::seconds limit = std::chrono::seconds(30)) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (!done() && std::chrono::steady_clock::now() < end)
      io_.run_for(std::chrono::milliseconds(5));
    return done();
  }
  // The motion and counter commands the robot received, from `from` on.
  std::vector<std::string> motion(std::size_t from = 0) const {
    std::vector<std::string> out;
    const auto all = emulator_->commands();
    for (std::size_t i = from; i < all.size(); ++i)
      if (all[i].starts_with("D") || all[i].starts_with("G")) out.push_back(all[i]);
    return out;
  }

  boost::asio::io_context io_;
  fs::path dir_;
  std::unique_ptr<emu::EmulatorThread> emulator_;
  std::unique_ptr<khepera::Driver> driver_;
  std::unique_ptr<RunLoop> loop_;
  int started_ = 0;
  std::optional<CycleSample> last_;
  std::optional<RunEnd> end_;
  std::function<void(const CycleSample&)> on_cycle_;
  bool hold_ = false;  // what the lockstep hold (the rendered camera behind) says
};

TEST_F(RunLoopTest, ARunStartsWithStopAndCounterResetAndEndsFinishedAtRest) {
  const std::size_t before = emulator_->commands().size();
  ASSERT_TRUE(loop_->begin_run());
  EXPECT_FALSE(loop_->begin_run());  // one at a time
  ASSERT_TRUE(run_until([this] { return end_.has_value(); }));
  EXPECT_EQ(started_, 1);
  EXPECT_EQ(end_->kind, RunEndKind::finished) << end_->reason;
  EXPECT_TRUE(end_->robot_stopped);
  EXPECT_GT(end_->d_a_m, 0.4);
  EXPECT_NEAR(end_->t_s, static_cast<double>(end_->cycles) * 0.02, 1e-9);
  const auto m = motion(before);
  ASSERT_GE(m.size(), 3u);
  EXPECT_EQ(m[0], "D,0,0");
  EXPECT_EQ(m[1], "G,0,0");
  EXPECT_EQ(m.back(), "D,0,0");
  EXPECT_FALSE(loop_->active());
  EXPECT_LT(emulator_->truth().distance_m, end_->d_a_m + 0.05);
}

TEST_F(RunLoopTest, ALockstepCycleWaitsWhileTheHoldLastsButAtMostItsMaximum) {
  // Held from cycle 20 on: each cycle waits lockstep_hold_max (100 ms), so 0.6 s of wall time
  // sees a handful of cycles (a camera that no longer moves slows the run, never stops it);
  // released, the run goes back to back to its end.
  std::uint64_t cycles = 0;
  on_cycle_ = [&](const CycleSample& s) {
    cycles = s.cycle;
    if (s.cycle == 20) hold_ = true;
  };
  ASSERT_TRUE(loop_->begin_run());
  ASSERT_TRUE(run_until([&] { return cycles >= 20; }));
  const auto held_from = cycles;
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(600);
  run_until([&] { return std::chrono::steady_clock::now() >= until; });
  const auto while_held = cycles - held_from;
  EXPECT_GE(while_held, 1u);
  EXPECT_LE(while_held, 7u);
  hold_ = false;
  ASSERT_TRUE(run_until([this] { return end_.has_value(); }));
  EXPECT_EQ(end_->kind, RunEndKind::finished) << end_->reason;
  EXPECT_GT(end_->cycles, held_from + while_held + 100);
}

TEST_F(RunLoopTest, AStopRequestIsTheNextMotionCommand) {
  std::size_t at_request = 0;
  on_cycle_ = [&](const CycleSample& s) {
    if (s.cycle == 200) {
      at_request = emulator_->commands().size();
      loop_->request_stop(RunEndKind::stopped, "test");
    }
  };
  ASSERT_TRUE(loop_->begin_run());
  ASSERT_TRUE(run_until([this] { return end_.has_value(); }));
  EXPECT_EQ(end_->kind, RunEndKind::stopped);
  EXPECT_EQ(end_->reason, "test");
  EXPECT_EQ(end_->cycles, 200u);
  const auto all = emulator_->commands();
  // Nothing but the stop after the request: the cycle's own D was already sent.
  ASSERT_GT(all.size(), at_request);
  EXPECT_EQ(all[at_request], "D,0,0");
  EXPECT_EQ(motion(at_request), std::vector<std::string>{"D,0,0"});
}

TEST_F(RunLoopTest, ShutdownEndsTheRunAndStopsTheRobotLast) {
  bool done = false;
  on_cycle_ = [&](const CycleSample& s) {
    if (s.cycle == 50) loop_->shutdown([&] { done = true; });
  };
  ASSERT_TRUE(loop_->begin_run());
  ASSERT_TRUE(run_until([&] { return done; }));
  ASSERT_TRUE(end_);
  EXPECT_EQ(end_->kind, RunEndKind::stopped);
  EXPECT_EQ(motion().back(), "D,0,0");
  EXPECT_FALSE(loop_->begin_run());
}

}  // namespace
}  // namespace coverd::daemon
