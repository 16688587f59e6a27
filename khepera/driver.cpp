#include "khepera/driver.hpp"

#include <cassert>
#include <cstdlib>

namespace coverd::khepera {
namespace {

using Clock = std::chrono::steady_clock;

bool is_banner(std::string_view line) {
  return line.starts_with("ROM of minirobot") || line.starts_with("Serial Communication Protocol");
}

// In 64 bits: a step of exactly 2^31 pulses has no 32-bit magnitude.
std::int64_t largest_step(const std::array<std::int32_t, 2>& a,
                          const std::array<std::int32_t, 2>& b) {
  return std::max(std::abs(std::int64_t{counter_delta(a[0], b[0])}),
                  std::abs(std::int64_t{counter_delta(a[1], b[1])}));
}

struct BusyGuard {
  bool& busy;
  explicit BusyGuard(bool& b) : busy(b) {
    assert(!busy && "Driver: one operation at a time");
    busy = true;
  }
  ~BusyGuard() { busy = false; }
};

}  // namespace

DriverStats operator-(const DriverStats& now, const DriverStats& then) {
  DriverStats d;
  d.commands = now.commands - then.commands;
  d.attempts = now.attempts - then.attempts;
  d.retries = now.retries - then.retries;
  d.timeouts = now.timeouts - then.timeouts;
  d.stale_lines = now.stale_lines - then.stale_lines;
  d.syncs = now.syncs - then.syncs;
  d.bad_replies = now.bad_replies - then.bad_replies;
  d.failures = now.failures - then.failures;
  d.confirm_reads = now.confirm_reads - then.confirm_reads;
  d.rejected_encoder_reads = now.rejected_encoder_reads - then.rejected_encoder_reads;
  d.resets_detected = now.resets_detected - then.resets_detected;
  d.link_downs = now.link_downs - then.link_downs;
  d.connects = now.connects - then.connects;
  d.bytes_sent = now.bytes_sent - then.bytes_sent;
  d.bytes_received = now.bytes_received - then.bytes_received;
  return d;
}

Driver::Driver(asio::any_io_executor ex, std::unique_ptr<LinkOpener> opener, DriverOptions options)
    : ex_(std::move(ex)), opener_(std::move(opener)), options_(options), timer_(ex_) {}

Driver::~Driver() {
  close();
}

void Driver::last_word() {
  if (link_ && wheels_may_turn_)
    link_->write_now(encode_command('D', std::array<std::int32_t, 2>{0, 0}));
}

void Driver::abandon() {
  abandoned_ = true;
  last_word();
  wheels_may_turn_ = false;  // said once; the closes that follow need not say it again
  timer_.cancel();
  if (link_) link_->cancel();
}

void Driver::close() {
  if (link_) {
    last_word();
    link_->close();
    link_.reset();
  }
  framer_.clear();
  state_ = LinkState::down;
  counts_continuous_ = false;
}

std::chrono::milliseconds Driver::reply_allowance(std::size_t bytes) const {
  // 11 bits a byte on an 8N2 line, rounded up to whole milliseconds.
  const auto ms = (static_cast<long long>(bytes) * 11 * 1000 + options_.baud - 1) / options_.baud;
  return std::chrono::milliseconds(ms);
}

void Driver::link_failed(std::error_code ec, const std::string& why) {
  if (link_) {
    last_word();  // the replies may be lost while the commands still reach the robot
    link_->close();
    link_.reset();
  }
  framer_.clear();
  out_of_sync_ = false;
  consecutive_failures_ = 0;
  backoff_ =
      backoff_.count() == 0 ? options_.backoff_min : std::min(backoff_ * 2, options_.backoff_max);
  next_connect_ = Clock::now() + backoff_;
  last_error_ = why + ": " + ec.message();
  if (state_ == LinkState::up) {
    state_ = LinkState::down;
    ++stats_.link_downs;
    reported_error_ = last_error_;
    if (on_state_) on_state_(LinkState::down, last_error_);
  } else {
    report_still_down();
  }
}

void Driver::report_still_down() {
  // A link that has not come up (yet, or again) is reported too, once for each new reason: a
  // missing device, a port in use, a silent robot would otherwise show only as "connecting".
  if (last_error_ == reported_error_) return;
  reported_error_ = last_error_;
  if (on_state_) on_state_(LinkState::down, last_error_);
}

asio::awaitable<std::error_code> Driver::connect() {
  BusyGuard guard(busy_);
  next_connect_ = Clock::now();
  co_return co_await ensure_up();
}

asio::awaitable<std::error_code> Driver::ensure_up() {
  if (abandoned_) co_return make_error_code(LinkError::down);
  if (state_ == LinkState::up && link_) co_return std::error_code{};
  if (Clock::now() < next_connect_) {
    timer_.expires_at(next_connect_);
    boost::system::error_code ignored;
    co_await timer_.async_wait(asio::redirect_error(asio::use_awaitable, ignored));
    if (abandoned_) co_return make_error_code(LinkError::down);
  }
  co_return co_await open_link();
}

asio::awaitable<std::error_code> Driver::open_link() {
  std::error_code ec;
  std::string detail;
  link_ = opener_->open(ec, detail);
  if (!link_) {
    backoff_ =
        backoff_.count() == 0 ? options_.backoff_min : std::min(backoff_ * 2, options_.backoff_max);
    next_connect_ = Clock::now() + backoff_;
    last_error_ = detail;
    report_still_down();
    co_return ec;
  }
  framer_.clear();
  out_of_sync_ = false;
  if (auto drain_ec = co_await drain(options_.drain_quiet, options_.drain_max)) {
    link_failed(drain_ec, "lost " + opener_->describe() + " while draining");
    co_return make_error_code(LinkError::down);
  }
  // The first command on a fresh link stops the motors, whatever was commanded before.
  const std::string stop = encode_command('D', std::array<std::int32_t, 2>{0, 0});
  std::error_code stop_ec;
  for (int i = 0; i <= options_.retries && link_; ++i) {
    stop_ec = co_await attempt(stop, reply::ack('D'), {}, nullptr);
    if (!stop_ec) break;
  }
  if (!link_) co_return make_error_code(LinkError::down);
  if (stop_ec) {
    link_failed(stop_ec, "no answer to D,0,0 on " + opener_->describe());
    co_return stop_ec;
  }
  state_ = LinkState::up;
  reported_error_.clear();
  wheels_may_turn_ = false;
  backoff_ = std::chrono::milliseconds(0);
  consecutive_failures_ = 0;
  reset_seen_ = false;
  ++stats_.connects;
  if (on_state_) on_state_(LinkState::up, "connected to " + link_->describe());
  co_return std::error_code{};
}

asio::awaitable<std::error_code> Driver::read_chunk(Clock::time_point deadline, std::size_t& n) {
  n = 0;
  if (abandoned_ || !link_) co_return make_error_code(LinkError::down);
  if (Clock::now() >= deadline) co_return make_error_code(LinkError::timeout);
  arm_deadline(deadline);
  std::error_code ec;
  n = co_await link_->read_some(read_buffer_, ec);
  disarm_deadline();
  if (abandoned_) co_return make_error_code(LinkError::down);
  stats_.bytes_received += n;
  if (ec == std::errc::operation_canceled)
    co_return n > 0 ? std::error_code{} : make_error_code(LinkError::timeout);
  co_return ec;
}

asio::awaitable<std::error_code> Driver::read_line(Clock::time_point deadline,
                                                   LineFramer::Line& line) {
  for (;;) {
    if (auto next = framer_.next()) {
      line = std::move(*next);
      co_return std::error_code{};
    }
    std::size_t n = 0;
    if (auto ec = co_await read_chunk(deadline, n)) co_return ec;
    framer_.feed(std::string_view(read_buffer_.data(), n));
  }
}

asio::awaitable<std::error_code> Driver::drain(std::chrono::milliseconds quiet,
                                               std::chrono::milliseconds max) {
  const auto end = Clock::now() + max;
  for (;;) {
    std::size_t n = 0;
    const auto ec = co_await read_chunk(std::min(Clock::now() + quiet, end), n);
    if (ec == LinkError::timeout) break;
    if (ec) co_return ec;
    if (Clock::now() >= end) break;
  }
  framer_.clear();
  co_return std::error_code{};
}

void Driver::arm_deadline(Clock::time_point deadline) {
  const std::uint64_t generation = ++io_generation_;
  timer_.expires_at(deadline);
  timer_.async_wait([this, generation](const boost::system::error_code& ec) {
    if (!ec && generation == io_generation_ && link_) link_->cancel();
  });
}

void Driver::disarm_deadline() {
  ++io_generation_;
  timer_.cancel();
}

asio::awaitable<std::error_code> Driver::write_line(std::string_view bytes) {
  if (abandoned_ || !link_) co_return make_error_code(LinkError::down);
  stats_.bytes_sent += bytes.size();
  // A tty whose adapter stopped taking bytes would hold the write, and the control loop with
  // it, for ever: the write has the reply's deadline, and one that misses it takes the link
  // down like a hang-up.
  const auto allowed = options_.timeout + reply_allowance(bytes.size());
  arm_deadline(Clock::now() + allowed);
  std::error_code ec;
  co_await link_->write_all(bytes, ec);
  disarm_deadline();
  if (abandoned_) co_return make_error_code(LinkError::down);
  if (!ec) co_return ec;
  if (ec == std::errc::operation_canceled) {
    // Part of the line may be out ("D,8"): end it, so that the blind stop link_failed() writes
    // is a line of its own and not the tail of a garbled one.
    link_->write_now("\n");
    link_failed(make_error_code(LinkError::timeout), "write to " + opener_->describe() +
                                                         " did not complete within " +
                                                         std::to_string(allowed.count()) + " ms");
  } else {
    link_failed(ec, "write to " + opener_->describe() + " failed");
  }
  co_return make_error_code(LinkError::down);
}

asio::awaitable<std::error_code> Driver::attempt(std::string_view command, const ReplyShape& shape,
                                                 std::span<std::int32_t> out,
                                                 std::string* raw_reply) {
  ++stats_.attempts;
  std::error_code ec = co_await write_line(command);
  if (ec) co_return ec;
  const std::size_t longest_reply = 4 + shape.count * 12;
  const auto deadline =
      Clock::now() + options_.timeout + reply_allowance(command.size() + longest_reply);
  const char letter = static_cast<char>(shape.command - 'A' + 'a');
  for (;;) {
    LineFramer::Line line;
    ec = co_await read_line(deadline, line);
    if (ec == LinkError::timeout) {
      ++stats_.timeouts;
      out_of_sync_ = true;
      co_return ec;
    }
    if (ec) {
      link_failed(ec, "read from " + opener_->describe() + " failed");
      co_return make_error_code(LinkError::down);
    }
    if (line.overlong) {
      ++stats_.stale_lines;
      continue;
    }
    if (is_banner(line.text)) {
      reset_seen_ = true;
      ++stats_.stale_lines;
      continue;
    }
    if (raw_reply) {
      if (line.text.size() >= 2 && line.text[0] == letter && line.text[1] == ',') {
        *raw_reply = std::move(line.text);
        co_return std::error_code{};
      }
      ++stats_.stale_lines;
      continue;
    }
    const std::error_code parse_ec = parse_reply(line.text, shape, out);
    if (!parse_ec) co_return parse_ec;
    if (parse_ec == CodecError::wrong_letter) {
      // Most likely the late reply to an earlier attempt: skip it, keep waiting for ours.
      ++stats_.stale_lines;
      continue;
    }
    ++stats_.bad_replies;
    co_return parse_ec;
  }
}

// B is never sent by the control loop, so its reply cannot be confused with the reply to any
// command the loop waits for; once a "b," line is in, every command written before the probe
// has been answered (or its reply lost), and nothing stale of another letter than b is left.
asio::awaitable<std::error_code> Driver::resync() {
  static const std::string probe = encode_command('B');
  ++stats_.syncs;
  std::error_code ec = co_await write_line(probe);
  if (ec) co_return ec;
  const auto deadline = Clock::now() + options_.timeout + reply_allowance(probe.size() + 16);
  for (;;) {
    LineFramer::Line line;
    ec = co_await read_line(deadline, line);
    if (ec == LinkError::timeout) {
      ++stats_.timeouts;
      co_return ec;
    }
    if (ec) {
      link_failed(ec, "read from " + opener_->describe() + " failed");
      co_return make_error_code(LinkError::down);
    }
    if (!line.overlong && line.text.starts_with("b,")) {
      out_of_sync_ = false;
      co_return std::error_code{};
    }
    if (is_banner(line.text)) reset_seen_ = true;
    ++stats_.stale_lines;
  }
}

asio::awaitable<std::error_code> Driver::transact(std::string_view command, const ReplyShape& shape,
                                                  std::span<std::int32_t> out,
                                                  std::string* raw_reply, Delivery delivery) {
  if (auto ec = co_await ensure_up()) co_return ec;
  std::error_code ec;
  for (int i = 0; i <= options_.retries; ++i) {
    if (i > 0) ++stats_.retries;
    if (out_of_sync_) {
      // A late reply may still come: get back in step first; a probe that goes unanswered
      // spends this try. A stop is written all the same, with no reply waited for: the wire
      // from the robot may be down while the one to it works, and a reply read now could be a
      // late one of the same letter. (Other commands are not: a speed the caller is told failed
      // should not have reached the robot.)
      ec = co_await resync();
      if (!link_) co_return ec;
      if (ec) {
        if (delivery == Delivery::must_reach) {
          ++stats_.attempts;
          if (auto write_ec = co_await write_line(command)) co_return write_ec;
        }
        continue;
      }
    } else if (i > 0) {
      // The last reply was there but unusable: throw away whatever follows it before asking
      // again.
      if (auto drain_ec =
              co_await drain(std::chrono::milliseconds(2) + reply_allowance(8), options_.timeout)) {
        link_failed(drain_ec, "lost " + opener_->describe());
        co_return make_error_code(LinkError::down);
      }
    }
    ec = co_await attempt(command, shape, out, raw_reply);
    if (!ec) {
      consecutive_failures_ = 0;
      ++stats_.commands;
      co_return ec;
    }
    if (!link_) co_return ec;
  }
  ++stats_.failures;
  last_error_ = opener_->describe() + ": " + std::string(command.substr(0, command.size() - 1)) +
                ": " + ec.message();
  if (++consecutive_failures_ >= options_.down_after_failures)
    link_failed(ec, opener_->describe() + ": " + std::to_string(options_.down_after_failures) +
                        " commands in a row failed");
  co_return ec;
}

asio::awaitable<std::error_code> Driver::set_speed(int left, int right) {
  BusyGuard guard(busy_);
  const std::array<std::int32_t, 2> args{std::clamp(left, -127, 127), std::clamp(right, -127, 127)};
  const bool stop = args[0] == 0 && args[1] == 0;
  if (!stop) wheels_may_turn_ = true;  // even if no answer comes: the command may have arrived
  const auto ec = co_await transact(encode_command('D', args), reply::ack('D'), {}, nullptr,
                                    stop ? Delivery::must_reach : Delivery::answered);
  if (stop && !ec) wheels_may_turn_ = false;
  co_return ec;
}

asio::awaitable<std::error_code> Driver::set_counters(std::int32_t left, std::int32_t right) {
  BusyGuard guard(busy_);
  const std::array<std::int32_t, 2> args{left, right};
  const auto ec = co_await transact(encode_command('G', args), reply::ack('G'), {});
  if (!ec) counts_continuous_ = false;
  co_return ec;
}

asio::awaitable<std::error_code> Driver::set_led(int led, int action) {
  BusyGuard guard(busy_);
  const std::array<std::int32_t, 2> args{led, action};
  co_return co_await transact(encode_command('L', args), reply::ack('L'), {});
}

asio::awaitable<std::error_code> Driver::read_counts(std::array<std::int32_t, 2>& counts) {
  static const std::string command = encode_command('H');
  co_return co_await transact(command, reply::kEncoders, counts);
}

// A reading `next` taken right after `candidate` vouches for it when, on both wheels, the
// counts barely moved or kept moving the way they went from `last` to `candidate`. A garbled
// digit makes `candidate` stick out, and `next` then comes back the other way.
bool Driver::vouches(const std::array<std::int32_t, 2>& last,
                     const std::array<std::int32_t, 2>& candidate,
                     const std::array<std::int32_t, 2>& next) const {
  const std::int32_t small = options_.confirm_step_pulses;
  for (int w = 0; w < 2; ++w) {
    const std::int64_t d1 = counter_delta(last[w], candidate[w]);
    const std::int64_t d2 = counter_delta(candidate[w], next[w]);
    if (std::abs(d2) <= small) continue;
    if ((d1 > 0) != (d2 > 0) || std::abs(d2) > 2 * std::abs(d1) + small) return false;
  }
  return true;
}

asio::awaitable<Result<EncoderReading>> Driver::read_encoders() {
  BusyGuard guard(busy_);
  Result<EncoderReading> result;
  std::array<std::int32_t, 2> counts{};
  if ((result.error = co_await read_counts(counts))) co_return result;
  bool discontinuity = !counts_continuous_ || reset_seen_;
  // A step larger than a few millimetres is believed only when three readings in a row tell
  // the same story (each vouching for the one before): a garbled digit, even one repeated in
  // two replies, then sticks out. The newest of the three is kept.
  const std::int32_t small = options_.confirm_step_pulses;
  if (!discontinuity && largest_step(last_counts_, counts) > small) {
    std::array<std::array<std::int32_t, 2>, 3> window{counts};
    int have = 1;
    for (int reads = 0;; ++reads) {
      if (reads == 6) {
        ++stats_.rejected_encoder_reads;
        ++stats_.failures;
        last_error_ = opener_->describe() + ": H: the encoder counts jumped by more than " +
                      std::to_string(small) + " pulses and no two readings after agreed";
        result.error = make_error_code(CodecError::number_out_of_range);
        co_return result;
      }
      ++stats_.confirm_reads;
      if ((result.error = co_await read_counts(window[have]))) co_return result;
      ++have;
      // A small step from the last believed reading needs no witness (as on the fast path).
      if (largest_step(last_counts_, window[have - 1]) <= small) {
        stats_.rejected_encoder_reads += static_cast<std::uint64_t>(have - 1);
        window[2] = window[have - 1];
        break;
      }
      if (have < 3) continue;
      if (vouches(last_counts_, window[0], window[1]) && vouches(window[0], window[1], window[2]))
        break;
      ++stats_.rejected_encoder_reads;  // the oldest reading leaves the window
      window = {window[1], window[2], {}};
      have = 2;
    }
    // Counters back near zero after a long way: the robot was reset (its banner was lost).
    if (largest_step(last_counts_, window[2]) > 10 * small &&
        std::abs(std::int64_t{window[2][0]}) <= small &&
        std::abs(std::int64_t{window[2][1]}) <= small)
      reset_seen_ = true;
    counts = window[2];
    discontinuity = reset_seen_;
  }
  if (reset_seen_) {
    ++stats_.resets_detected;
    if (on_reset_)
      on_reset_("the robot reset (counters " + std::to_string(last_counts_[0]) + "," +
                std::to_string(last_counts_[1]) + " before, " + std::to_string(counts[0]) + "," +
                std::to_string(counts[1]) + " now); odometry re-based on the new counters");
  }
  reset_seen_ = false;
  last_counts_ = counts;
  counts_continuous_ = true;
  result.value = {counts, discontinuity};
  co_return result;
}

template <std::size_t N>
asio::awaitable<Result<std::array<int, N>>> Driver::read_values(const ReplyShape& shape) {
  BusyGuard guard(busy_);
  const std::string command = encode_command(shape.command);
  std::array<std::int32_t, N> raw{};
  Result<std::array<int, N>> result;
  result.error = co_await transact(command, shape, raw);
  std::copy(raw.begin(), raw.end(), result.value.begin());
  co_return result;
}

asio::awaitable<Result<std::array<int, 2>>> Driver::read_speeds() {
  return read_values<2>(reply::kSpeeds);
}

asio::awaitable<Result<std::array<int, 8>>> Driver::read_proximity() {
  return read_values<8>(reply::kProximity);
}

asio::awaitable<Result<std::array<int, 8>>> Driver::read_ambient() {
  return read_values<8>(reply::kAmbient);
}

asio::awaitable<Result<Version>> Driver::read_version() {
  BusyGuard guard(busy_);
  static const std::string command = encode_command('B');
  std::string line;
  Result<Version> result;
  if ((result.error = co_await transact(command, {'B', 0, 0, 0}, {}, &line))) co_return result;
  result.error = parse_version_reply(line, result.value);
  co_return result;
}

}  // namespace coverd::khepera
