#pragma once
// The robot API over a byte link: lock-step commands with a deadline, bounded retries that
// re-synchronise on wrong or missing replies, link-down detection and reconnection with
// backoff. After every (re)connect the first command sent is D,0,0; an old motion command is
// never replayed.
//
// Thread-bound: all calls on the executor's thread, and one operation at a time (the daemon's
// control loop is the only caller). Expected failures are values (std::error_code), never
// exceptions.

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "khepera/codec.hpp"
#include "khepera/link.hpp"

namespace coverd::khepera {

struct DriverOptions {
  std::chrono::milliseconds timeout{100};  // serial.timeout_ms; the line's byte time is added
  int baud = 38400;                        // serial.baud, for the byte-time allowance
  int retries = 3;                         // serial.retries: extra attempts per command
  int down_after_failures = 3;             // serial.down_after_failures: failed commands in a row
  std::chrono::milliseconds backoff_min{100};   // serial.backoff_min_ms
  std::chrono::milliseconds backoff_max{5000};  // serial.backoff_max_ms
  std::chrono::milliseconds drain_quiet{30};    // boot noise: silence that ends the drain
  std::chrono::milliseconds drain_max{500};     // boot noise: longest drain
  // Encoder steps above this (pulses, either wheel; 40 is 3.2 mm) are believed only when two
  // fresh H readings bear them out: a garbled digit must not make the odometry jump.
  std::int32_t confirm_step_pulses = 40;
};

enum class LinkState { down, up };

struct DriverStats {
  std::uint64_t commands = 0;       // commands completed successfully
  std::uint64_t attempts = 0;       // lines written
  std::uint64_t retries = 0;        // attempts after the first
  std::uint64_t timeouts = 0;       // attempts with no reply in time
  std::uint64_t stale_lines = 0;    // lines skipped: wrong letter, overlong, banner
  std::uint64_t syncs = 0;          // B probes sent to get back in step after a timeout
  std::uint64_t bad_replies = 0;    // right letter but unparsable, or an error reply
  std::uint64_t failures = 0;       // commands that failed after all retries
  std::uint64_t confirm_reads = 0;  // extra H reads to confirm a large encoder step
  std::uint64_t rejected_encoder_reads = 0;
  std::uint64_t resets_detected = 0;
  std::uint64_t link_downs = 0;
  std::uint64_t connects = 0;
  std::uint64_t bytes_sent = 0;
  std::uint64_t bytes_received = 0;
};

// The counts of `now` since `then` (an earlier copy of the same driver's), member by member: a
// run's own, from the daemon's totals at its start and end.
DriverStats operator-(const DriverStats& now, const DriverStats& then);

struct EncoderReading {
  std::array<std::int32_t, 2> counts{};  // left, right
  // The counters are not continuous with the previous reading (first reading, a reconnect,
  // a robot reset): odometry must re-baseline instead of integrating the step.
  bool discontinuity = false;
};

template <class T>
struct Result {
  std::error_code error;
  T value{};
  explicit operator bool() const { return !error; }
};

class Driver {
 public:
  using StateHandler = std::function<void(LinkState, const std::string& message)>;
  using ResetHandler = std::function<void(const std::string& message)>;

  Driver(asio::any_io_executor ex, std::unique_ptr<LinkOpener> opener, DriverOptions options);
  ~Driver();
  Driver(const Driver&) = delete;
  Driver& operator=(const Driver&) = delete;

  // Called when the link comes up, when it goes down, and while it is down (or has never been
  // up) each time a connect fails for another reason than the last one reported.
  void on_state(StateHandler handler) { on_state_ = std::move(handler); }
  // Called (from read_encoders) when the robot was found to have reset: its counters restarted
  // and the reading that shows it is a discontinuity, not a step.
  void on_reset(ResetHandler handler) { on_reset_ = std::move(handler); }

  // Opens the link now (no backoff wait), drains boot noise, sends D,0,0.
  asio::awaitable<std::error_code> connect();
  // Closes the link; if a speed was sent and no stop answered since, D,0,0 is written blind
  // first (callers stop the robot themselves before, as far as the link lets them).
  void close();
  // From now on every operation fails at once as on a down link, and the one in progress is cut
  // short: for a program ending before its last command has been answered, so that no
  // coroutine is left waiting on the driver when it goes.
  void abandon();

  asio::awaitable<std::error_code> set_speed(int left, int right);  // D, clamped to +-127
  asio::awaitable<Result<EncoderReading>> read_encoders();          // H
  asio::awaitable<Result<std::array<int, 2>>> read_speeds();        // E
  asio::awaitable<Result<std::array<int, 8>>> read_proximity();     // N
  asio::awaitable<Result<std::array<int, 8>>> read_ambient();       // O
  asio::awaitable<Result<Version>> read_version();                  // B
  asio::awaitable<std::error_code> set_counters(std::int32_t left, std::int32_t right);  // G
  asio::awaitable<std::error_code> set_led(int led, int action);  // L: 0 off, 1 on, 2 toggle

  LinkState state() const { return state_; }
  const DriverStats& stats() const { return stats_; }
  const std::string& last_error() const { return last_error_; }
  // While the link is down: when the next command will try to reconnect (the backoff's end).
  // A caller that must stay responsive waits for this itself instead of inside a command.
  std::chrono::steady_clock::time_point next_connect_at() const { return next_connect_; }

 private:
  asio::awaitable<std::error_code> ensure_up();
  asio::awaitable<std::error_code> open_link();
  // How hard a command is pushed through a link that is out of step: `answered` commands
  // count only when their reply is read; a `must_reach` one (the stop) is also written when
  // the probe that should bring the link back in step goes unanswered.
  enum class Delivery { answered, must_reach };
  asio::awaitable<std::error_code> transact(std::string_view command, const ReplyShape& shape,
                                            std::span<std::int32_t> out,
                                            std::string* raw_reply = nullptr,
                                            Delivery delivery = Delivery::answered);
  asio::awaitable<std::error_code> attempt(std::string_view command, const ReplyShape& shape,
                                           std::span<std::int32_t> out, std::string* raw_reply);
  asio::awaitable<std::error_code> read_chunk(std::chrono::steady_clock::time_point deadline,
                                              std::size_t& n);
  asio::awaitable<std::error_code> read_line(std::chrono::steady_clock::time_point deadline,
                                             LineFramer::Line& line);
  asio::awaitable<std::error_code> drain(std::chrono::milliseconds quiet,
                                         std::chrono::milliseconds max);
  asio::awaitable<std::error_code> resync();
  // The read or write in progress is cancelled at `deadline` (timer_, one operation at a time).
  void arm_deadline(std::chrono::steady_clock::time_point deadline);
  void disarm_deadline();
  // Writes one command line; a failed write, or one not done by the reply's deadline, takes
  // the link down (LinkError::down).
  asio::awaitable<std::error_code> write_line(std::string_view bytes);
  asio::awaitable<std::error_code> read_counts(std::array<std::int32_t, 2>& counts);
  template <std::size_t N>
  asio::awaitable<Result<std::array<int, N>>> read_values(const ReplyShape& shape);
  bool vouches(const std::array<std::int32_t, 2>& last,
               const std::array<std::int32_t, 2>& candidate,
               const std::array<std::int32_t, 2>& next) const;
  void link_failed(std::error_code ec, const std::string& why);
  std::chrono::milliseconds reply_allowance(std::size_t bytes) const;

  asio::any_io_executor ex_;
  std::unique_ptr<LinkOpener> opener_;
  DriverOptions options_;
  std::unique_ptr<ByteLink> link_;
  LineFramer framer_;
  asio::steady_timer timer_;
  LinkState state_ = LinkState::down;
  StateHandler on_state_;
  ResetHandler on_reset_;
  DriverStats stats_;
  std::string last_error_;
  std::string reported_error_;  // the last reason given to on_state_ for the link being down
  void report_still_down();
  bool busy_ = false;
  int consecutive_failures_ = 0;
  std::chrono::milliseconds backoff_{0};
  std::chrono::steady_clock::time_point next_connect_{};
  bool reset_seen_ = false;  // the boot banner went by since the last H
  // last_counts_ is a baseline for the next H. It survives a reconnect: the robot's counters
  // keep counting while the cable is out, so the step across the gap is real motion (checked
  // like any large step), and a robot reset meanwhile is caught by the counters' return to 0.
  bool counts_continuous_ = false;
  // A reply may still be on its way (an attempt timed out): the next command first sends a B
  // probe and skips everything up to its reply, so that a late reply with the same letter is
  // never taken for the answer to a later command (the robot answers strictly in order).
  bool out_of_sync_ = false;
  // A non-zero speed was sent, and no stop has been answered since: a close (a failed link,
  // the driver's end) first writes D,0,0 blind, for a wire to the robot that may still work.
  bool wheels_may_turn_ = false;
  bool abandoned_ = false;
  // Written blind before closing a link the wheels may be turning on.
  void last_word();
  std::array<std::int32_t, 2> last_counts_{};
  std::uint64_t io_generation_ = 0;  // guards the deadline timer against stale firings
  std::array<char, 512> read_buffer_{};
};

}  // namespace coverd::khepera
