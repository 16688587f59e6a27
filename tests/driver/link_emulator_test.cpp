// The driver against the emulator over a real pty: the production serial path end to end.

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <boost/asio/io_context.hpp>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "config/world.hpp"
#include "emulator/emulator_thread.hpp"
#include "khepera/driver.hpp"
#include "khepera/moves.hpp"
#include "khepera/serial_link.hpp"
#include "support/run.hpp"

namespace coverd {
namespace {

using namespace std::chrono_literals;

double deg(double rad) {
  return rad * 180.0 / std::numbers::pi;
}

emu::EmulatorSetup lockstep_setup(double x, double y, double theta_deg) {
  emu::EmulatorSetup setup;
  setup.world = config::load_world(COVERD_SOURCE_DIR "/worlds/open-tray.json");
  setup.world.start = {x, y, theta_deg};
  setup.server.clock = config::EmulatorClock::lockstep;
  setup.server.dt_s = 0.01;
  // Through a symlink, as users open it; it follows the pty across disconnects.
  std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::replace(name.begin(), name.end(), '/', '_');
  setup.server.link_path = (std::filesystem::temp_directory_path() /
                            ("coverd-link-" + std::to_string(::getpid()) + "-" + name))
                               .string();
  return setup;
}

// One emulator, one driver on the test thread, one odometry started at the true start pose.
struct Rig {
  explicit Rig(emu::EmulatorSetup s) : setup(std::move(s)), emulator(setup) {}

  void start(khepera::DriverOptions options = {}, bool record = false) {
    emulator.record_commands = record;
    std::string detail;
    ASSERT_FALSE(emulator.start(detail)) << detail;
    driver = std::make_unique<khepera::Driver>(
        io.get_executor(),
        std::make_unique<khepera::SerialOpener>(io.get_executor(), emulator.link(), 38400),
        options);
    driver->on_state([this](khepera::LinkState s, const std::string&) { states.push_back(s); });
    ASSERT_FALSE(testing::run(io, driver->connect())) << driver->last_error();
  }

  khepera::Odometry odometry() const {
    const auto& s = setup.world.start;
    return khepera::Odometry(config::RobotParams{}, {{s.x_m, s.y_m}, s.theta_rad()});
  }

  emu::EmulatorSetup setup;
  emu::EmulatorThread emulator;
  boost::asio::io_context io;
  std::unique_ptr<khepera::Driver> driver;
  std::vector<khepera::LinkState> states;
};

class StraightAndTurn : public ::testing::TestWithParam<double> {};

TEST_P(StraightAndTurn, OdometryFollowsTheTruePose) {
  auto setup = lockstep_setup(0.30, 0.30, 0.0);
  setup.model.odometry_noise = GetParam();
  setup.server.seed = 7;
  Rig rig(setup);
  rig.start();
  auto odometry = rig.odometry();
  khepera::MoveOptions moves;

  ASSERT_FALSE(testing::run(rig.io, khepera::drive_straight(*rig.driver, odometry, 0.10, moves)));
  auto truth = rig.emulator.truth();
  const double true_travel = std::hypot(truth.pose.x_m - 0.30, truth.pose.y_m - 0.30);
  EXPECT_NEAR(true_travel, 0.10, 0.002);  // one cycle of travel is allowed for before it stops
  EXPECT_NEAR(odometry.distance_m(), truth.distance_m, 0.01 * truth.distance_m);
  EXPECT_NEAR(odometry.pose().position_m.x(), truth.pose.x_m, 0.001);
  EXPECT_NEAR(odometry.pose().position_m.y(), truth.pose.y_m, 0.001);

  ASSERT_FALSE(testing::run(
      rig.io, khepera::turn_in_place(*rig.driver, odometry, std::numbers::pi / 2, moves)));
  truth = rig.emulator.truth();
  EXPECT_NEAR(deg(truth.pose.theta_rad), 90.0, 2.0);
  EXPECT_NEAR(deg(odometry.pose().theta_rad), deg(truth.pose.theta_rad), 2.0);
}

INSTANTIATE_TEST_SUITE_P(Noise, StraightAndTurn, ::testing::Values(0.0, 0.003));

TEST(LinkEmulator, DrivingAtAWallRaisesTheFrontSensorsAndNeverCrossesIt) {
  auto setup = lockstep_setup(0.55, 0.40, 0.0);  // facing the wall at x = 0.75
  Rig rig(setup);
  const double radius = config::RobotParams{}.radius_m();
  // Written on the emulator's thread, read on this one: atomic (the pty is no synchronisation).
  std::atomic<double> max_x = 0.0;
  rig.emulator.observer = [&](const emu::SimRobot& robot) {
    max_x.store(std::max(max_x.load(), robot.pose().x_m));  // the one writer
  };
  rig.start();
  auto odometry = rig.odometry();
  std::vector<std::pair<double, int>> front;  // (true gap to the wall, max of sensors 2 and 3)
  khepera::MoveOptions moves;
  moves.read_ir = true;
  moves.on_cycle = [&](const khepera::Odometry&, const std::array<int, 8>* ir) {
    if (!ir) return;
    const double gap = 0.75 - radius - rig.emulator.truth().pose.x_m;
    front.emplace_back(gap, std::max((*ir)[2], (*ir)[3]));
  };
  // Odometry keeps counting while the wheels slip at the wall, so ask for more than the room.
  ASSERT_FALSE(testing::run(rig.io, khepera::drive_straight(*rig.driver, odometry, 0.20, moves)));
  ASSERT_GT(front.size(), 50u);
  EXPECT_LE(max_x.load(), 0.75 - radius + 1e-6);
  EXPECT_LT(front.front().second, 30) << "far from the wall";
  EXPECT_GT(front.back().second, 900) << "at the wall";
  EXPECT_TRUE(rig.emulator.truth().in_contact);
  // Readings grow as the gap closes: compare averages over 1 cm bands.
  auto band_mean = [&](double lo, double hi) {
    double sum = 0;
    int n = 0;
    for (auto [gap, v] : front)
      if (gap >= lo && gap < hi) sum += v, ++n;
    return n ? sum / n : -1.0;
  };
  EXPECT_LT(band_mean(0.03, 0.04), band_mean(0.02, 0.03));
  EXPECT_LT(band_mean(0.02, 0.03), band_mean(0.01, 0.02));
  EXPECT_LT(band_mean(0.01, 0.02), band_mean(0.0, 0.01));
}

// Two minutes of lockstep driving with 1 % of reply bytes garbled and 1 % of replies dropped.
TEST(LinkEmulator, NoisyLineTwoMinuteDriveCompletesAndOdometryNeverJumps) {
  auto setup = lockstep_setup(0.20, 0.375, 0.0);
  setup.server.faults = {emu::parse_fault("garble=0.01"), emu::parse_fault("drop=0.01")};
  setup.server.seed = 3;
  Rig rig(setup);
  khepera::DriverOptions options;
  // Long enough that the emulator's thread, descheduled on a loaded machine (CI runs four tests
  // at once on two cores), is not taken for a lost reply: at 20 ms, one run in three under such
  // load failed moves that the line's faults alone never fail. A dropped reply costs this much.
  options.timeout = 60ms;
  options.down_after_failures = 50;
  rig.start(options);
  auto odometry = rig.odometry();

  // The odometry is compared with the truth after every reading: a jump would show as a
  // sudden gap. (In lockstep the truth is the state at the latest H, the one just read.)
  double largest_gap_m = 0.0;
  double largest_gap_change_m = 0.0;
  double last_gap_m = 0.0;
  khepera::MoveOptions moves;
  moves.speed_units = 12;
  moves.on_cycle = [&](const khepera::Odometry& odo, const std::array<int, 8>*) {
    const auto truth = rig.emulator.truth();
    const double gap =
        (odo.pose().position_m - Eigen::Vector2d(truth.pose.x_m, truth.pose.y_m)).norm();
    largest_gap_m = std::max(largest_gap_m, gap);
    largest_gap_change_m = std::max(largest_gap_change_m, std::abs(gap - last_gap_m));
    last_gap_m = gap;
  };
  int failed_moves = 0;
  int moves_done = 0;
  auto drive = [&]() -> asio::awaitable<int> {
    // Out and back along the middle of the tray between x = 0.20 and 0.50, to absolute headings
    // and ends on odometry. (Driving a fixed 0.30 m each way, every failed move shifted the
    // swing by what it left undone, until the robot reached a wall: its wheels slipped there,
    // and the odometry drifted 0.14 to 0.59 m off the truth.)
    double heading = 0.0;
    while (rig.emulator.truth().time_s < 120.0) {
      const double x = odometry.pose().position_m.x();
      const double to_go = heading == 0.0 ? 0.50 - x : x - 0.20;
      if (co_await khepera::drive_straight(*rig.driver, odometry, to_go, moves)) ++failed_moves;
      heading = heading == 0.0 ? std::numbers::pi : 0.0;
      const double turn = std::remainder(heading - odometry.pose().theta_rad, 2 * std::numbers::pi);
      if (co_await khepera::turn_in_place(*rig.driver, odometry, turn, moves)) ++failed_moves;
      moves_done += 2;
    }
    co_return 0;
  };
  testing::run(rig.io, drive(), 600s);

  const auto& stats = rig.driver->stats();
  const auto faults = rig.emulator.faults();
  std::printf(
      "faults: %llu garbled bytes, %llu dropped replies; driver: %llu commands, %llu retries, "
      "%llu timeouts, %llu bad replies, %llu failures, %llu confirm reads, %llu rejected; "
      "largest odometry gap %.1f mm, largest change %.1f mm\n",
      static_cast<unsigned long long>(faults.garbled_bytes),
      static_cast<unsigned long long>(faults.dropped),
      static_cast<unsigned long long>(stats.commands),
      static_cast<unsigned long long>(stats.retries),
      static_cast<unsigned long long>(stats.timeouts),
      static_cast<unsigned long long>(stats.bad_replies),
      static_cast<unsigned long long>(stats.failures),
      static_cast<unsigned long long>(stats.confirm_reads),
      static_cast<unsigned long long>(stats.rejected_encoder_reads), largest_gap_m * 1000,
      largest_gap_change_m * 1000);
  EXPECT_GT(faults.garbled_bytes, 100u);
  EXPECT_GT(faults.dropped, 50u);
  EXPECT_GT(stats.retries, 100u);
  EXPECT_GT(stats.rejected_encoder_reads, 0u);
  // Every failure was retried into a success or reported: a failed move is a reported one.
  EXPECT_LE(static_cast<std::uint64_t>(failed_moves), stats.failures);
  EXPECT_GE(moves_done, 20);
  EXPECT_EQ(rig.emulator.truth().contacts, 0);
  EXPECT_LT(largest_gap_m, 0.01);
  EXPECT_LT(largest_gap_change_m, 0.003);
  EXPECT_EQ(rig.driver->state(), khepera::LinkState::up);
}

TEST(LinkEmulator, DisconnectIsReportedRecoveredAndFollowedByAStop) {
  auto setup = lockstep_setup(0.30, 0.375, 0.0);
  setup.server.faults = {emu::parse_fault("disconnect@1.5:0.3")};
  Rig rig(setup);
  khepera::DriverOptions options;
  options.backoff_min = 20ms;
  options.backoff_max = 200ms;
  rig.start(options, /*record=*/true);
  auto odometry = rig.odometry();
  khepera::MoveOptions moves;
  std::vector<std::error_code> errors;
  auto drive = [&]() -> asio::awaitable<int> {
    for (int i = 0; i < 40 && rig.emulator.truth().time_s < 4.0; ++i) {
      auto ec = co_await khepera::turn_in_place(*rig.driver, odometry, std::numbers::pi / 2, moves);
      if (ec) errors.push_back(ec);
    }
    co_return 0;
  };
  testing::run(rig.io, drive(), 120s);
  ASSERT_FALSE(errors.empty()) << "the disconnect reached the caller";
  EXPECT_EQ(errors.front(), khepera::LinkError::down);
  // Up (the first connect), down, then down again for each failed reconnect whose reason is
  // new, and up.
  ASSERT_GE(rig.states.size(), 3u);
  EXPECT_EQ(rig.states[0], khepera::LinkState::up);
  EXPECT_EQ(rig.states[1], khepera::LinkState::down);
  const auto up_again = std::find(rig.states.begin() + 2, rig.states.end(), khepera::LinkState::up);
  ASSERT_NE(up_again, rig.states.end());
  EXPECT_TRUE(std::all_of(rig.states.begin() + 1, up_again,
                          [](khepera::LinkState s) { return s == khepera::LinkState::down; }));
  EXPECT_EQ(rig.driver->state(), khepera::LinkState::up);
  EXPECT_GE(rig.emulator.truth().time_s, 4.0);

  const auto commands = rig.emulator.commands();
  const auto back = std::find_if(commands.begin(), commands.end(), [](const std::string& c) {
    return c.starts_with("# disconnect: back on");
  });
  ASSERT_NE(back, commands.end());
  ASSERT_NE(back + 1, commands.end());
  EXPECT_EQ(*(back + 1), "D,0,0");
}

TEST(LinkEmulator, RobotResetDoesNotMakeTheOdometryJump) {
  auto setup = lockstep_setup(0.20, 0.375, 0.0);
  setup.server.faults = {emu::parse_fault("reset@1.0")};
  Rig rig(setup);
  rig.start();
  auto odometry = rig.odometry();
  double largest_step_m = 0.0;
  Eigen::Vector2d last = odometry.pose().position_m;
  khepera::MoveOptions moves;
  moves.on_cycle = [&](const khepera::Odometry& odo, const std::array<int, 8>*) {
    largest_step_m = std::max(largest_step_m, (odo.pose().position_m - last).norm());
    last = odo.pose().position_m;
  };
  auto drive = [&]() -> asio::awaitable<int> {
    for (int i = 0; i < 3; ++i)
      co_await khepera::drive_straight(*rig.driver, odometry, 0.08, moves);
    co_return 0;
  };
  testing::run(rig.io, drive());
  EXPECT_EQ(rig.emulator.faults().resets, 1u);
  EXPECT_EQ(rig.driver->stats().resets_detected, 1u);
  // The command that met the reboot was lost, with only the banner for it: it timed out and
  // was sent again.
  EXPECT_GE(rig.driver->stats().timeouts, 1u);
  EXPECT_GE(rig.driver->stats().retries, 1u);
  EXPECT_LT(largest_step_m, 0.003);
}

TEST(LinkEmulator, RealtimeLineTimingFollowsTheBaudRate) {
  auto setup = lockstep_setup(0.30, 0.30, 0.0);
  setup.server.clock = config::EmulatorClock::realtime;
  setup.server.baud = 9600;
  Rig rig(setup);
  rig.start();
  const auto t0 = std::chrono::steady_clock::now();
  auto loop = [&]() -> asio::awaitable<int> {
    for (int i = 0; i < 20; ++i) co_await rig.driver->read_proximity();
    co_return 0;
  };
  testing::run(rig.io, loop());
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Each N is 2 bytes out and at least 18 back ("n,0,0,0,0,0,0,0,0\r\n"), 11 bits a byte.
  EXPECT_GE(elapsed, 20 * 20 * 11 / 9600.0);
  EXPECT_EQ(rig.driver->stats().timeouts, 0u);
}

}  // namespace
}  // namespace coverd

namespace coverd {
namespace {

TEST(LinkEmulator, TheWholeRobotApiAnswers) {
  auto setup = lockstep_setup(0.30, 0.30, 0.0);
  Rig rig(setup);
  rig.start();
  auto& d = *rig.driver;
  auto api = [&]() -> asio::awaitable<int> {
    auto ambient = co_await d.read_ambient();
    EXPECT_FALSE(ambient.error);
    for (int v : ambient.value) EXPECT_NEAR(v, 500, 60);  // dark tray

    EXPECT_FALSE(co_await d.set_speed(20, -20));
    for (int i = 0; i < 120; ++i) co_await d.read_encoders();  // 1.2 s: past the 0.8 s ramp
    auto speeds = co_await d.read_speeds();
    EXPECT_FALSE(speeds.error);
    EXPECT_NEAR(speeds.value[0], 20, 1);
    EXPECT_NEAR(speeds.value[1], -20, 1);
    EXPECT_FALSE(co_await d.set_speed(0, 0));

    EXPECT_FALSE(co_await d.set_counters(1000, -1000));
    auto enc = co_await d.read_encoders();
    EXPECT_FALSE(enc.error);
    EXPECT_TRUE(enc.value.discontinuity) << "counters set: odometry must re-baseline";
    EXPECT_NEAR(enc.value.counts[0], 1000, 200);
    EXPECT_NEAR(enc.value.counts[1], -1000, 200);

    EXPECT_FALSE(co_await d.set_led(1, 1));
    EXPECT_FALSE(co_await d.set_led(0, 2));
    co_return 0;
  };
  testing::run(rig.io, api());
  EXPECT_EQ(rig.driver->stats().failures, 0u);
}

}  // namespace
}  // namespace coverd
