// The run loop over the production serial path to the emulator on a pty: what the robot is
// told, in which order, when runs start, stop, finish and the daemon quits.

#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <filesystem>

#include "config/world.hpp"
#include "daemon/service/run_loop.hpp"
#include "daemon/sim_run.hpp"
#include "driver/scripted_robot.hpp"
#include "emulator/emulator_thread.hpp"
#include "khepera/serial_link.hpp"

namespace coverd::daemon {
namespace {

namespace fs = std::filesystem;

// As the daemon ends: the loop told to quit, the driver abandoned, the io_context run until the
// loop's coroutine has returned, so that none of its frames outlives the driver.
void finish_loop(boost::asio::io_context& io, RunLoop& loop, khepera::Driver& driver) {
  loop.shutdown([] {});
  driver.abandon();
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (!loop.finished() && std::chrono::steady_clock::now() < end)
    io.run_for(std::chrono::milliseconds(5));
  EXPECT_TRUE(loop.finished()) << "the run loop did not finish once the driver was abandoned";
}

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
    finish_loop(io_, *loop_, *driver_);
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

// The run loop against a scripted robot, for faults the emulator does not make: replies to
// one command lost while the others come back.
class ScriptedRunLoop : public ::testing::Test {
 protected:
  void SetUp() override {
    driver_ =
        std::make_unique<khepera::Driver>(io_.get_executor(), robot_.opener(), driver_options());
    RunLoopOptions o;
    o.planner = planner_params(o.robot);
    o.start_pose = {0.05, 0.05, 0.0};
    o.lockstep = true;
    o.step_s = 0.02;
    o.link_loss_timeout = std::chrono::milliseconds(1000);
    RunLoopEvents events;
    events.on_cycle = [this](const CycleSample&) { ++cycles_; };
    events.on_end = [this](const RunEnd& e) { end_ = e; };
    events.on_paused = [this](const std::string&) { ++pauses_; };
    events.on_paused = [this](const std::string&) { ++pauses_; };
    loop_ = std::make_unique<RunLoop>(io_.get_executor(), *driver_, o, std::move(events));
    loop_->start();
    run_for([this] { return driver_->state() == khepera::LinkState::up; }, 5);
  }
  void TearDown() override { finish_loop(io_, *loop_, *driver_); }
  virtual khepera::DriverOptions driver_options() const { return testing::fast_driver_options(); }
  template <class F>
  bool run_for(F done, int seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
    while (!done() && std::chrono::steady_clock::now() < end)
      io_.run_for(std::chrono::milliseconds(5));
    return done();
  }
  // A robot standing still in open floor; `mute_n` makes its proximity replies go missing, and
  // `marginal` all but the first D and H on each connection.
  std::string answer(const std::string& command) {
    if (command.empty()) return "";
    if (robot_.opens != opens_seen_) {
      opens_seen_ = robot_.opens;
      d_since_open_ = h_since_open_ = 0;
    }
    if (marginal_ && ((command[0] == 'D' && d_since_open_++ > 0) ||
                      (command[0] == 'H' && h_since_open_++ > 0) || command[0] == 'B'))
      return "";
    switch (command[0]) {
      case 'D':
        return mute_d_ || (mute_motion_ && command != "D,0,0") ? "" : "d\r\n";
      case 'G':
        return "g\r\n";
      case 'H':
        return khepera::encode_reply('H', std::array<std::int32_t, 2>{0, 0});
      case 'N':
        return mute_n_ ? "" : "n,0,0,0,0,0,0,0,0\r\n";
      case 'B':
        return "b,5.01,5.00\r\n";
    }
    return "Command not found\r\n";
  }

  boost::asio::io_context io_;
  bool mute_n_ = false;
  bool mute_d_ = false;
  bool mute_motion_ = false;  // D commands other than D,0,0 go unanswered
  bool marginal_ = false;
  int opens_seen_ = 0, d_since_open_ = 0, h_since_open_ = 0;
  testing::ScriptedRobot robot_{io_, [this](const std::string& c) { return answer(c); }};
  std::unique_ptr<khepera::Driver> driver_;
  std::unique_ptr<RunLoop> loop_;
  int cycles_ = 0;
  int pauses_ = 0;
  std::optional<RunEnd> end_;
};

// A driver that gives the link up after two failed commands.
class ScriptedRunLoopDownAfterTwo : public ScriptedRunLoop {
 protected:
  khepera::DriverOptions driver_options() const override {
    auto o = testing::fast_driver_options();
    o.down_after_failures = 2;
    return o;
  }
};

// A cycle that fails with the link still up (its proximity reply lost) is followed by a stop,
// before anything else moves: the robot was driving on at its last speed while the link was
// judged (some 10 cm at the defaults before it was declared down).
TEST_F(ScriptedRunLoop, AFailedCycleStopsTheRobotAtOnce) {
  ASSERT_TRUE(loop_->begin_run());
  ASSERT_TRUE(run_for([this] { return cycles_ >= 20; }, 10));
  const std::size_t from = robot_.received.size();
  mute_n_ = true;
  ASSERT_TRUE(run_for([this, from] { return robot_.received.size() > from + 12; }, 10));
  const std::vector<std::string> sent(robot_.received.begin() + static_cast<long>(from),
                                      robot_.received.end());
  const auto first_n = std::find(sent.begin(), sent.end(), "N");
  ASSERT_NE(first_n, sent.end());
  const auto next_d =
      std::find_if(first_n, sent.end(), [](const std::string& c) { return c.starts_with("D"); });
  std::string all;
  for (const auto& c : sent) all += c + " ";
  SCOPED_TRACE(all);
  // The failed N's retries (each after a B probe), then the stop, before the next cycle's H.
  const auto next_h = std::find(first_n, sent.end(), "H");
  ASSERT_NE(next_d, sent.end());
  EXPECT_EQ(*next_d, "D,0,0");
  EXPECT_LT(next_d - sent.begin(), next_h - sent.begin()) << "the stop comes before the next cycle";
  loop_->request_stop(RunEndKind::stopped, "test");
  run_for([this] { return end_.has_value(); }, 10);
}

// A driver that never gives the link up: failed cycles follow one another with the link up.
class ScriptedRunLoopNeverDown : public ScriptedRunLoop {
 protected:
  khepera::DriverOptions driver_options() const override {
    auto o = testing::fast_driver_options();
    o.down_after_failures = 1000;
    return o;
  }
};

// Not only the first failed cycle in a row stops the robot: a later one whose speed went out
// unanswered (heard, perhaps, with its reply lost) is followed by a stop too, before the next
// cycle. Only the first was, and the robot drove on at that speed for up to four cycles more.
TEST_F(ScriptedRunLoopNeverDown, EveryFailedCycleThatSentASpeedIsFollowedByAStop) {
  ASSERT_TRUE(loop_->begin_run());
  ASSERT_TRUE(run_for([this] { return cycles_ >= 20; }, 10));
  const std::size_t from = robot_.received.size();
  mute_n_ = true;  // one failed cycle: its stop is answered
  ASSERT_TRUE(run_for(
      [&] {
        return std::find(robot_.received.begin() + static_cast<long>(from), robot_.received.end(),
                         "D,0,0") != robot_.received.end();
      },
      10));
  mute_n_ = false;
  mute_motion_ = true;  // the next cycle's speed goes unanswered
  const std::size_t second = robot_.received.size();
  ASSERT_TRUE(run_for([&] { return robot_.received.size() > second + 20 || end_; }, 10));
  const std::vector<std::string> sent(robot_.received.begin() + static_cast<long>(second),
                                      robot_.received.end());
  std::string all;
  for (const auto& c : sent) all += c + " ";
  SCOPED_TRACE(all);
  const auto moving = std::find_if(sent.begin(), sent.end(), [](const std::string& c) {
    return c.starts_with("D") && c != "D,0,0";
  });
  ASSERT_NE(moving, sent.end());
  const auto stop = std::find(moving, sent.end(), "D,0,0");
  const auto next_h = std::find(moving, sent.end(), "H");
  ASSERT_NE(stop, sent.end()) << "no stop after the unanswered speed";
  EXPECT_LT(stop - sent.begin(), next_h - sent.begin()) << "the stop comes before the next cycle";
  loop_->request_stop(RunEndKind::stopped, "test");
  run_for([this] { return end_.has_value(); }, 10);
}

// A driver whose reconnects wait 3 s.
class ScriptedRunLoopSlowBackoff : public ScriptedRunLoop {
 protected:
  khepera::DriverOptions driver_options() const override {
    auto o = testing::fast_driver_options();
    o.backoff_min = o.backoff_max = std::chrono::milliseconds(3000);
    return o;
  }
};

// A run paused on a lost link waits out the reconnect backoff a poll (0.2 s) at a time: the
// loop keeps turning, and systemd's watchdog is fed from its progress. (Here the run then fails
// at the fixture's 1 s serial.link_loss_timeout_s.)
TEST_F(ScriptedRunLoopSlowBackoff, APausedRunKeepsTheLoopTurningThroughTheBackoff) {
  ASSERT_TRUE(loop_->begin_run());
  ASSERT_TRUE(run_for([this] { return cycles_ >= 5; }, 10));
  robot_.refuse_open = true;
  robot_.hang_up();
  ASSERT_TRUE(run_for([this] { return pauses_ >= 1; }, 10)) << "the run never paused";
  const auto before = loop_->progress();
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(700))
    io_.run_for(std::chrono::milliseconds(5));
  EXPECT_GE(loop_->progress(), before + 2) << "the loop stood still in the backoff";
  ASSERT_TRUE(run_for([this] { return end_.has_value(); }, 10));
  EXPECT_EQ(end_->kind, RunEndKind::failed);
}

// The stop after a failed cycle may itself take the link down (its reply lost too, the driver's
// second failure in a row): the run pauses, as for any link down, and does not fail.
TEST_F(ScriptedRunLoopDownAfterTwo, AStopThatTakesTheLinkDownPausesTheRun) {
  ASSERT_TRUE(loop_->begin_run());
  ASSERT_TRUE(run_for([this] { return cycles_ >= 20; }, 10));
  const std::size_t from = robot_.received.size();
  mute_n_ = mute_d_ = true;
  ASSERT_TRUE(run_for([this] { return pauses_ >= 1; }, 10)) << "the run never paused";
  EXPECT_FALSE(end_.has_value()) << end_->reason;
  // The failed command may be the cycle's N or its D: either way a stop followed it.
  const std::vector<std::string> sent(robot_.received.begin() + static_cast<long>(from),
                                      robot_.received.end());
  EXPECT_NE(std::find(sent.begin(), sent.end(), "D,0,0"), sent.end()) << "no stop";
  mute_n_ = mute_d_ = false;  // the link comes back, and the run goes on
  const int cycles_then = cycles_;
  ASSERT_TRUE(run_for([this, cycles_then] { return cycles_ > cycles_then + 5; }, 10));
  EXPECT_FALSE(end_.has_value());
  loop_->request_stop(RunEndKind::stopped, "test");
  run_for([this] { return end_.has_value(); }, 10);
}

// A link that comes back and fails again at once (a marginal cable: short replies through, long
// ones garbled) pauses the run anew each time; serial.link_loss_timeout_s counts from the last
// cycle that went through, so the run still ends.
TEST_F(ScriptedRunLoop, ALinkThatKeepsFailingAfterEachReconnectEndsTheRunAtItsTimeout) {
  ASSERT_TRUE(loop_->begin_run());
  ASSERT_TRUE(run_for([this] { return cycles_ >= 5; }, 10));
  marginal_ = true;  // each reconnect's D and H go through, nothing after them
  ASSERT_TRUE(run_for([this] { return end_.has_value(); }, 15)) << "the run never ended";
  EXPECT_EQ(end_->kind, RunEndKind::failed);
  EXPECT_NE(end_->reason.find("serial.link_loss_timeout_s"), std::string::npos) << end_->reason;
  EXPECT_GE(end_->pauses, 2) << "the link came back in between";
}

}  // namespace
}  // namespace coverd::daemon
