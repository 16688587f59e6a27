// The driver against a scripted robot over in-memory links: framing, retries, resynchronisation,
// link-down detection, reconnection and the encoder plausibility check, byte for byte.

#include <gtest/gtest.h>

#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>

#include "khepera/driver.hpp"
#include "scripted_robot.hpp"
#include "support/run.hpp"

namespace coverd::khepera {
namespace {

using namespace std::chrono_literals;
using testing::ScriptedRobot;

using testing::fast_driver_options;

// A well-behaved robot whose encoders read `counts`.
struct GoodRobot {
  std::array<std::int32_t, 2> counts{0, 0};
  std::string operator()(const std::string& cmd) const {
    if (cmd.empty()) return "";
    switch (cmd[0]) {
      case 'D':
      case 'G':
      case 'L':
        return std::string(1, static_cast<char>(cmd[0] + 32)) + "\r\n";
      case 'H':
        return encode_reply('H', counts);
      case 'N':
        return "n,1,2,3,4,5,6,7,1023\r\n";
      case 'B':
        return "b,5.01,5.00\r\n";
    }
    return "Command not found\r\n";
  }
};

struct DriverFixture : ::testing::Test {
  boost::asio::io_context io;
  std::shared_ptr<GoodRobot> good = std::make_shared<GoodRobot>();
  std::function<std::string(const std::string&)> script = [this](const std::string& c) {
    return (*good)(c);
  };
  ScriptedRobot robot{io, [this](const std::string& c) { return script(c); }};
  Driver driver{io.get_executor(), robot.opener(), fast_driver_options()};

  std::error_code connect() { return testing::run(io, driver.connect()); }
};

TEST_F(DriverFixture, ConnectDrainsBootNoiseAndStopsTheMotorsFirst) {
  robot.on_open = "ROM of minirobot KHEPERA\r\nSerial Communication Protocol\r\npartial gar";
  ASSERT_FALSE(connect());
  EXPECT_EQ(driver.state(), LinkState::up);
  ASSERT_GE(robot.received.size(), 2u);
  EXPECT_EQ(robot.received[0], "#open");
  EXPECT_EQ(robot.received[1], "D,0,0");
}

TEST_F(DriverFixture, ReadsProximityAndVersion) {
  ASSERT_FALSE(connect());
  auto ir = testing::run(io, driver.read_proximity());
  ASSERT_FALSE(ir.error);
  EXPECT_EQ(ir.value[0], 1);
  EXPECT_EQ(ir.value[7], 1023);
  auto version = testing::run(io, driver.read_version());
  ASSERT_FALSE(version.error) << version.error.message();
  EXPECT_EQ(version.value.bios, "5.01");
  EXPECT_EQ(version.value.protocol, "5.00");
}

TEST_F(DriverFixture, SkipsStaleLinesOfOtherLettersBeforeTheReply) {
  ASSERT_FALSE(connect());
  script = [this](const std::string& c) {
    return c == "N" ? "h,5,5\r\nd\r\n" + (*good)(c) : (*good)(c);
  };
  auto ir = testing::run(io, driver.read_proximity());
  ASSERT_FALSE(ir.error);
  EXPECT_EQ(driver.stats().stale_lines, 2u);
  EXPECT_EQ(driver.stats().retries, 0u);
}

TEST_F(DriverFixture, RetriesAfterSilenceAndAfterAGarbledReply) {
  ASSERT_FALSE(connect());
  int n = 0;
  script = [&](const std::string& c) -> std::string {
    if (c != "N") return (*good)(c);
    ++n;
    if (n == 1) return "";                       // dropped
    if (n == 2) return "n,1,2,3,x,5,6,7,8\r\n";  // garbled
    return (*good)(c);
  };
  auto ir = testing::run(io, driver.read_proximity());
  ASSERT_FALSE(ir.error) << ir.error.message();
  EXPECT_EQ(n, 3);
  EXPECT_EQ(driver.stats().retries, 2u);
  EXPECT_EQ(driver.stats().timeouts, 1u);
  EXPECT_EQ(driver.stats().bad_replies, 1u);
}

TEST_F(DriverFixture, ReportsFailureAfterBoundedRetriesThenTheLinkGoesDown) {
  ASSERT_FALSE(connect());
  std::vector<std::pair<LinkState, std::string>> states;
  driver.on_state([&](LinkState s, const std::string& m) { states.emplace_back(s, m); });
  script = [this](const std::string& c) { return c == "N" ? std::string() : (*good)(c); };
  const auto opts = fast_driver_options();
  for (int i = 0; i < opts.down_after_failures; ++i) {
    auto ir = testing::run(io, driver.read_proximity());
    EXPECT_EQ(ir.error, LinkError::timeout);
  }
  EXPECT_EQ(driver.stats().attempts - 1,
            static_cast<std::uint64_t>(opts.down_after_failures * (opts.retries + 1)));
  EXPECT_EQ(driver.state(), LinkState::down);
  ASSERT_EQ(states.size(), 1u);
  EXPECT_EQ(states[0].first, LinkState::down);
  EXPECT_NE(states[0].second.find("in a row"), std::string::npos) << states[0].second;
}

TEST_F(DriverFixture, HangUpIsDetectedAndReconnectStartsWithAStop) {
  ASSERT_FALSE(connect());
  ASSERT_FALSE(testing::run(io, driver.read_encoders()).error);  // the counters' baseline
  ASSERT_FALSE(testing::run(io, driver.set_speed(20, 20)));
  std::vector<LinkState> states;
  driver.on_state([&](LinkState s, const std::string&) { states.push_back(s); });
  robot.hang_up();
  auto lost = testing::run(io, driver.read_encoders());
  EXPECT_EQ(lost.error, LinkError::down);
  EXPECT_EQ(driver.state(), LinkState::down);
  // The next command reconnects (after the backoff) and the robot first hears D,0,0.
  auto again = testing::run(io, driver.read_encoders());
  ASSERT_FALSE(again.error) << again.error.message();
  // The robot's counters went on counting while the link was out: no re-baselining.
  EXPECT_FALSE(again.value.discontinuity);
  ASSERT_EQ(states, (std::vector<LinkState>{LinkState::down, LinkState::up}));
  const auto last_open = std::find(robot.received.rbegin(), robot.received.rend(), "#open");
  ASSERT_NE(last_open, robot.received.rend());
  EXPECT_EQ(*(last_open.base()), "D,0,0");
  EXPECT_EQ(robot.opens, 2);
}

// A link that never came up is reported down with its reason, once per reason, not only a
// link that was up and went: a missing device or a port in use showed only as "connecting".
TEST_F(DriverFixture, ALinkThatNeverComesUpIsReportedOncePerReason) {
  std::vector<std::pair<LinkState, std::string>> states;
  driver.on_state([&](LinkState s, const std::string& m) { states.emplace_back(s, m); });
  robot.refuse_open = true;
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(static_cast<bool>(connect()));
  ASSERT_EQ(states.size(), 1u);
  EXPECT_EQ(states[0].first, LinkState::down);
  EXPECT_EQ(states[0].second, "scripted robot: refused");
  robot.refuse_open = false;
  ASSERT_FALSE(connect());
  ASSERT_EQ(states.size(), 2u);
  EXPECT_EQ(states[1].first, LinkState::up);
}

TEST_F(DriverFixture, ReconnectBacksOffWhileTheDeviceIsAbsent) {
  ASSERT_FALSE(connect());
  robot.hang_up();
  robot.refuse_open = true;
  (void)testing::run(io, driver.read_encoders());  // notices the hang-up
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(testing::run(io, driver.read_encoders()).error);
  const auto waited = std::chrono::steady_clock::now() - t0;
  // 5 + 10 + 20 + 40 ms of backoff, at least.
  EXPECT_GE(waited, 70ms);
  robot.refuse_open = false;
  EXPECT_FALSE(testing::run(io, driver.read_encoders()).error);
  EXPECT_EQ(driver.state(), LinkState::up);
}

TEST_F(DriverFixture, ALargeEncoderStepIsBelievedOnlyWhenConfirmed) {
  ASSERT_FALSE(connect());
  good->counts = {1000, 1000};
  auto first = testing::run(io, driver.read_encoders());
  ASSERT_FALSE(first.error);
  EXPECT_TRUE(first.value.discontinuity);  // first reading after connect: a baseline

  // A corrupt reading (a digit changed) followed by the true one: the corrupt one is dropped.
  int n = 0;
  script = [&](const std::string& c) -> std::string {
    if (c == "H" && n++ == 0) return "h,9000,1000\r\n";
    return (*good)(c);
  };
  good->counts = {1010, 1010};
  auto second = testing::run(io, driver.read_encoders());
  ASSERT_FALSE(second.error);
  EXPECT_FALSE(second.value.discontinuity);
  EXPECT_EQ(second.value.counts, (std::array<std::int32_t, 2>{1010, 1010}));
  EXPECT_EQ(driver.stats().rejected_encoder_reads, 1u);

  // A genuine large step (two readings agree) is believed.
  script = [this](const std::string& c) { return (*good)(c); };
  good->counts = {5000, 5000};
  auto third = testing::run(io, driver.read_encoders());
  ASSERT_FALSE(third.error);
  EXPECT_FALSE(third.value.discontinuity);
  EXPECT_EQ(third.value.counts[0], 5000);
  EXPECT_EQ(driver.stats().confirm_reads, 3u);  // one for the corrupt step, two for the true
}

TEST_F(DriverFixture, ARobotResetIsADiscontinuityNotAJump) {
  ASSERT_FALSE(connect());
  good->counts = {50000, 52000};
  (void)testing::run(io, driver.read_encoders());
  (void)testing::run(io, driver.read_encoders());
  // The robot reboots: banner, then counters from zero.
  int n = 0;
  script = [&](const std::string& c) -> std::string {
    if (c == "H" && n++ == 0) return "ROM of minirobot KHEPERA\r\n" + (*good)(c);
    return (*good)(c);
  };
  good->counts = {3, 4};
  auto after = testing::run(io, driver.read_encoders());
  ASSERT_FALSE(after.error);
  EXPECT_TRUE(after.value.discontinuity);
  EXPECT_EQ(driver.stats().resets_detected, 1u);
}

TEST_F(DriverFixture, ALateReplyIsNeverTakenForTheAnswerToTheRetry) {
  ASSERT_FALSE(connect());
  good->counts = {100, 100};
  ASSERT_FALSE(testing::run(io, driver.read_encoders()).error);  // the baseline
  // The robot answers the next H too late: its reply (110) comes only once the driver has
  // asked again, by which time the counters read 120. A driver that takes the first h line
  // after its retry would report 110, and stay one reply behind.
  std::string late;
  int h = 0;
  script = [&](const std::string& c) -> std::string {
    std::string out = std::exchange(late, "");
    if (c == "H" && h++ == 0) {
      late = encode_reply('H', std::array<std::int32_t, 2>{110, 110});
      good->counts = {120, 120};
      return out;
    }
    return out + (*good)(c);
  };
  auto reading = testing::run(io, driver.read_encoders());
  ASSERT_FALSE(reading.error) << reading.error.message();
  EXPECT_EQ(reading.value.counts, (std::array<std::int32_t, 2>{120, 120}));
  EXPECT_EQ(driver.stats().syncs, 1u);
  EXPECT_EQ(driver.stats().stale_lines, 1u);  // the late h, skipped while getting back in step
  // And the next command is answered by its own reply, not by one left over.
  good->counts = {130, 130};
  auto next = testing::run(io, driver.read_encoders());
  ASSERT_FALSE(next.error);
  EXPECT_EQ(next.value.counts, (std::array<std::int32_t, 2>{130, 130}));
}

TEST_F(DriverFixture, AStopIsNotAcknowledgedByTheLateReplyOfAnEarlierSpeed) {
  ASSERT_FALSE(connect());
  // D,40,40 goes unanswered on every try; its replies all come late, just before the robot
  // answers the next line. D,0,0 must then wait for a d that answers it.
  int late_d = 0;
  bool silent = true;
  script = [&](const std::string& c) -> std::string {
    std::string out;
    for (; late_d > 0; --late_d) out += "d\r\n";
    if (c == "D,40,40") {
      ++late_d;
      return out;
    }
    if (c == "D,0,0" && silent) return out;  // the stop's own reply is lost
    return out + (*good)(c);
  };
  EXPECT_EQ(testing::run(io, driver.set_speed(40, 40)), LinkError::timeout);
  const auto before = robot.received.size();
  const auto stop = testing::run(io, driver.set_speed(0, 0));
  // Only a d after a B probe's b counts, so the lost reply shows as a failure or a retry that
  // the robot answered, never as an early success.
  const std::vector<std::string> sent(robot.received.begin() + before, robot.received.end());
  EXPECT_EQ(sent.front(), "B") << "the stop waited for the robot to be in step";
  EXPECT_EQ(stop, LinkError::timeout);
  silent = false;
  EXPECT_FALSE(testing::run(io, driver.set_speed(0, 0)));
}

TEST_F(DriverFixture, AStopIsWrittenEvenWhenNoReplyComesBack) {
  ASSERT_FALSE(connect());
  // The wire from the robot breaks: every reply is lost, the probes' too. The robot still hears
  // the host, so the stop must reach it, not only the probes that try to get back in step.
  script = [](const std::string&) { return std::string(); };
  EXPECT_EQ(testing::run(io, driver.set_speed(40, 40)), LinkError::timeout);
  const auto before = robot.received.size();
  EXPECT_EQ(testing::run(io, driver.set_speed(0, 0)), LinkError::timeout);
  const std::vector<std::string> sent(robot.received.begin() + before, robot.received.end());
  EXPECT_EQ(sent.front(), "B");
  EXPECT_NE(std::find(sent.begin(), sent.end(), "D,0,0"), sent.end())
      << "the stop was never written";
  EXPECT_NE(driver.last_error().find("scripted robot"), std::string::npos) << driver.last_error();
}

// Replies lost while commands still reach the robot: the link given up on, the wheels turning
// at the last speed. The driver's last word on that link is a stop, written blind.
TEST_F(DriverFixture, ALinkGivenUpOnWhileTheWheelsTurnGetsABlindStop) {
  ASSERT_FALSE(connect());
  ASSERT_FALSE(testing::run(io, driver.set_speed(40, 40)));
  script = [this](const std::string& c) { return c == "N" ? std::string() : (*good)(c); };
  for (int i = 0; i < fast_driver_options().down_after_failures; ++i)
    EXPECT_TRUE(testing::run(io, driver.read_proximity()).error);
  ASSERT_EQ(driver.state(), LinkState::down);
  io.run_for(20ms);  // the robot's side reads what came before the close
  ASSERT_FALSE(robot.received.empty());
  EXPECT_EQ(robot.received.back(), "D,0,0");
}

// The driver's end (a daemon exiting, say) with the wheels turning: a stop, written blind. Not
// once a stop has been answered.
TEST_F(DriverFixture, ADriverThatGoesWhileTheWheelsTurnStopsThemFirst) {
  for (const bool stopped_first : {false, true}) {
    ScriptedRobot other(io, [this](const std::string& c) { return (*good)(c); });
    {
      Driver d(io.get_executor(), other.opener(), fast_driver_options());
      ASSERT_FALSE(testing::run(io, d.connect()));
      ASSERT_FALSE(testing::run(io, d.set_speed(-30, 30)));
      if (stopped_first) {
        ASSERT_FALSE(testing::run(io, d.set_speed(0, 0)));
      }
    }
    io.run_for(20ms);
    // Connect's stop, then the blind one or the answered one, and no other.
    EXPECT_EQ(std::count(other.received.begin(), other.received.end(), "D,0,0"), 2)
        << (stopped_first ? "stopped first" : "turning");
    EXPECT_EQ(other.received.back(), "D,0,0");
  }
}

// A program ending mid-command (the robot silent, seconds of timeouts and retries to go): the
// command in flight is cut short and every later one fails at once, with the wheels told to
// stop, so nothing is left waiting on the driver when it goes.
TEST_F(DriverFixture, AbandonCutsTheCommandInFlightShort) {
  auto slow = fast_driver_options();
  slow.timeout = 2s;
  ScriptedRobot silent(
      io, [this](const std::string& c) { return c.starts_with("D") ? (*good)(c) : ""; });
  Driver d(io.get_executor(), silent.opener(), slow);
  ASSERT_FALSE(testing::run(io, d.connect()));
  ASSERT_FALSE(testing::run(io, d.set_speed(20, 20)));
  std::optional<std::error_code> result;
  asio::co_spawn(io, d.read_proximity(),
                 [&](std::exception_ptr, Result<std::array<int, 8>> r) { result = r.error; });
  io.restart();
  io.run_for(50ms);
  ASSERT_FALSE(result) << "the silent robot answered";
  const auto t0 = std::chrono::steady_clock::now();
  d.abandon();
  while (!result && std::chrono::steady_clock::now() - t0 < 1s) io.run_for(5ms);
  ASSERT_TRUE(result) << "still waiting on the robot";
  EXPECT_EQ(*result, LinkError::down);
  EXPECT_EQ(testing::run(io, d.read_encoders()).error, LinkError::down);
  io.run_for(20ms);
  EXPECT_EQ(silent.received.back(), "D,0,0") << "the wheels were turning";
}

// A link whose writes can stall (a USB adapter that stopped taking bytes): each line written
// is answered with its letter in lower case until `stalled`, then writes never complete.
struct StallingLinkState {
  bool stalled = false;
  std::vector<std::string> written;  // lines written, and "!" + the bytes of each write_now()
};

class StallingLink final : public ByteLink {
 public:
  StallingLink(const asio::any_io_executor& ex, std::shared_ptr<StallingLinkState> state)
      : state_(std::move(state)), wake_(ex) {}
  asio::awaitable<std::size_t> read_some(std::span<char> buffer, std::error_code& ec) override {
    co_await wait_until_cancelled_or(!pending_.empty());
    if (pending_.empty()) {
      ec = std::make_error_code(std::errc::operation_canceled);
      co_return 0;
    }
    const std::size_t n = std::min(buffer.size(), pending_.size());
    std::copy_n(pending_.begin(), n, buffer.begin());
    pending_.erase(0, n);
    ec.clear();
    co_return n;
  }
  asio::awaitable<void> write_all(std::string_view bytes, std::error_code& ec) override {
    if (state_->stalled) {
      co_await wait_until_cancelled_or(false);
      ec = std::make_error_code(std::errc::operation_canceled);
      co_return;
    }
    state_->written.emplace_back(bytes.substr(0, bytes.find_first_of("\r\n")));
    pending_ += std::string(1, static_cast<char>(bytes[0] + 32)) + "\r\n";
    ec.clear();
  }
  void write_now(std::string_view bytes) noexcept override {
    state_->written.push_back("!" + std::string(bytes.substr(0, bytes.find_first_of("\r\n"))));
  }
  void cancel() override {
    cancelled_ = true;
    wake_.cancel();
  }
  void close() override { cancel(); }
  std::string describe() const override { return "stalling link"; }

 private:
  asio::awaitable<void> wait_until_cancelled_or(bool ready) {
    cancelled_ = false;
    if (ready) co_return;
    wake_.expires_at(asio::steady_timer::time_point::max());
    boost::system::error_code ignored;
    co_await wake_.async_wait(asio::redirect_error(asio::use_awaitable, ignored));
  }
  std::shared_ptr<StallingLinkState> state_;
  asio::steady_timer wake_;
  std::string pending_;
  bool cancelled_ = false;
};

class StallingOpener final : public LinkOpener {
 public:
  StallingOpener(asio::any_io_executor ex, std::shared_ptr<StallingLinkState> state)
      : ex_(std::move(ex)), state_(std::move(state)) {}
  std::unique_ptr<ByteLink> open(std::error_code& ec, std::string&) override {
    ec.clear();
    return std::make_unique<StallingLink>(ex_, state_);
  }
  std::string describe() const override { return "stalling link"; }

 private:
  asio::any_io_executor ex_;
  std::shared_ptr<StallingLinkState> state_;
};

// A write that never completes is a dead link, found by the reply's deadline: the control loop
// is not held, and wheels that may be turning are told to stop blind.
TEST_F(DriverFixture, AWriteThatNeverCompletesTakesTheLinkDown) {
  auto state = std::make_shared<StallingLinkState>();
  Driver d(io.get_executor(), std::make_unique<StallingOpener>(io.get_executor(), state),
           fast_driver_options());
  ASSERT_FALSE(testing::run(io, d.connect()));
  ASSERT_FALSE(testing::run(io, d.set_speed(30, 30)));
  ASSERT_EQ(state->written.back(), "D,30,30");
  state->stalled = true;
  const auto t0 = std::chrono::steady_clock::now();
  const auto ec = testing::run(io, d.read_proximity(), 5s).error;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
  EXPECT_EQ(ec, LinkError::down);
  EXPECT_EQ(d.state(), LinkState::down);
  EXPECT_NE(d.last_error().find("write to stalling link did not complete within"),
            std::string::npos)
      << d.last_error();
  // The cut line is ended first, so that the stop is a line of its own.
  ASSERT_GE(state->written.size(), 2u);
  EXPECT_EQ(state->written[state->written.size() - 2], "!");
  EXPECT_EQ(state->written.back(), "!D,0,0");
  // A connection whose very first write stalls fails the same way.
  Driver fresh(io.get_executor(), std::make_unique<StallingOpener>(io.get_executor(), state),
               fast_driver_options());
  EXPECT_TRUE(testing::run(io, fresh.connect(), 5s));
  EXPECT_EQ(fresh.state(), LinkState::down);
}

TEST_F(DriverFixture, SpeedsAreClampedToTheProtocolRange) {
  ASSERT_FALSE(connect());
  ASSERT_FALSE(testing::run(io, driver.set_speed(500, -500)));
  EXPECT_EQ(robot.received.back(), "D,127,-127");
}

TEST_F(DriverFixture, CommandNotFoundAndProtocolErrorsAreRetriedThenReported) {
  ASSERT_FALSE(connect());
  script = [this](const std::string& c) {
    return c[0] == 'L' ? std::string("z,Protocol error\r\n") : (*good)(c);
  };
  const auto ec = testing::run(io, driver.set_led(0, 1));
  EXPECT_EQ(ec, CodecError::protocol_error);
  EXPECT_EQ(driver.stats().bad_replies, 4u);
  EXPECT_EQ(driver.state(), LinkState::up);
}

}  // namespace
}  // namespace coverd::khepera
