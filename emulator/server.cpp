#include "emulator/server.hpp"

#include <array>
#include <boost/asio/write.hpp>

namespace coverd::emu {
namespace {

using namespace std::chrono_literals;

bool is_canceled(const boost::system::error_code& ec) {
  return ec == asio::error::operation_aborted;
}

}  // namespace

PtyServer::PtyServer(asio::any_io_executor ex, SimRobot& robot, CommandProcessor& processor,
                     ServerOptions options)
    : ex_(std::move(ex)),
      robot_(robot),
      processor_(processor),
      options_(std::move(options)),
      faults_(options_.faults, options_.seed),
      master_(ex_),
      sleep_timer_(ex_),
      tick_timer_(ex_) {}

PtyServer::~PtyServer() {
  *alive_ = false;
  stop();
}

void PtyServer::emit(const std::string& message) {
  if (on_event) on_event(message);
}

std::error_code PtyServer::open_pty(std::string& detail) {
  std::error_code ec;
  pty_ = PtyPair::open(options_.link_path, ec, detail);
  if (ec) return ec;
  boost::system::error_code bec;
  master_.assign(pty_.release_master(), bec);
  if (bec) {
    detail = "cannot serve " + pty_.slave_path() + ": " + bec.message();
    return {bec.value(), std::system_category()};
  }
  framer_.clear();
  return {};
}

std::error_code PtyServer::start(std::string& detail) {
  if (auto ec = open_pty(detail)) return ec;
  running_ = true;
  wall_start_ = Clock::now();
  rx_free_ = tx_free_ = wall_start_;
  if (on_step) on_step(robot_);
  asio::co_spawn(ex_, serve(), asio::detached);
  if (options_.clock == config::EmulatorClock::realtime)
    asio::co_spawn(ex_, tick(), asio::detached);
  return {};
}

void PtyServer::stop() {
  running_ = false;
  boost::system::error_code ignored;
  master_.close(ignored);
  sleep_timer_.cancel();
  tick_timer_.cancel();
  pty_.close();
}

PtyServer::Clock::duration PtyServer::byte_time(std::size_t bytes) const {
  if (options_.clock != config::EmulatorClock::realtime || options_.baud <= 0) return {};
  const double seconds = static_cast<double>(bytes) * 11.0 / options_.baud / options_.speedup;
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

void PtyServer::advance_to(Clock::time_point wall) {
  if (options_.clock != config::EmulatorClock::realtime) return;
  const double target_s =
      std::chrono::duration<double>(wall - wall_start_).count() * options_.speedup;
  const double dt = target_s - robot_.time_s();
  if (dt <= 0.0) return;
  robot_.step(dt);
  if (on_step && robot_.time_s() - last_trace_s_ >= options_.trace_period_s) {
    last_trace_s_ = robot_.time_s();
    on_step(robot_);
  }
}

asio::awaitable<void> PtyServer::sleep_until(Clock::time_point t) {
  if (t <= Clock::now()) co_return;
  sleep_timer_.expires_at(t);
  boost::system::error_code ignored;
  co_await sleep_timer_.async_wait(asio::redirect_error(asio::use_awaitable, ignored));
}

asio::awaitable<void> PtyServer::tick() {
  const auto alive = alive_;
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(options_.trace_period_s / options_.speedup));
  auto next = Clock::now();
  while (*alive && running_) {
    next += std::max<Clock::duration>(period, 1ms);
    tick_timer_.expires_at(next);
    boost::system::error_code ec;
    co_await tick_timer_.async_wait(asio::redirect_error(asio::use_awaitable, ec));
    if (!*alive || !running_) co_return;
    advance_to(Clock::now());
  }
}

asio::awaitable<void> PtyServer::serve() {
  const auto alive = alive_;
  std::array<char, 1024> buffer{};
  while (*alive && running_) {
    boost::system::error_code ec;
    const std::size_t n = co_await master_.async_read_some(
        asio::buffer(buffer), asio::redirect_error(asio::use_awaitable, ec));
    if (!*alive || !running_) co_return;
    if (ec) {
      if (is_canceled(ec)) continue;  // a disconnect fault reopened the pty
      emit("reading the pty failed: " + ec.message());
      co_return;
    }
    framer_.feed(std::string_view(buffer.data(), n));
    while (auto line = framer_.next()) {
      co_await handle(*line);
      if (!*alive || !running_) co_return;
    }
  }
}

asio::awaitable<void> PtyServer::disconnect(double away_s) {
  const auto alive = alive_;
  emit("disconnect: closing " + pty_.slave_path() + " for " + std::to_string(away_s) + " s");
  boost::system::error_code ignored;
  master_.close(ignored);
  pty_.close();
  co_await sleep_until(Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(away_s)));
  if (!*alive || !running_) co_return;
  std::string detail;
  if (open_pty(detail)) {
    emit("disconnect: cannot reopen: " + detail);
    running_ = false;
    co_return;
  }
  rx_free_ = tx_free_ = Clock::now();
  emit("disconnect: back on " + pty_.slave_path());
}

asio::awaitable<void> PtyServer::handle(const khepera::LineFramer::Line& line) {
  const auto alive = alive_;
  // The command's own bytes on the line, then the reply's, one direction at a time. The
  // simulation runs ahead to the moment the command's last byte would arrive; one sleep, for
  // the reply, keeps the timing without a second timer's latency.
  rx_free_ = std::max(rx_free_, Clock::now()) + byte_time(line.text.size() + 1);
  advance_to(rx_free_);
  ++commands_;
  if (on_command) on_command(line.text);

  if (auto away = faults_.disconnect_due(robot_.time_s())) {
    co_await disconnect(*away);
    co_return;
  }
  std::string reply;
  if (faults_.reset_due(robot_.time_s())) {
    // The command arrived as the robot rebooted: it is lost, and only the banner comes out.
    processor_.reset();
    emit("reset: the robot rebooted");
    reply = std::string(CommandProcessor::banner());
  } else if (line.overlong) {
    reply += CommandProcessor::overlong_reply();
  } else {
    if (options_.clock == config::EmulatorClock::lockstep && line.text == "H") {
      robot_.step(options_.dt_s);
      if (on_step) on_step(robot_);
    }
    reply += processor_.handle(line.text);
  }
  if (reply.empty()) co_return;

  const auto fate = faults_.on_reply(reply, robot_.time_s());
  if (fate.drop) co_return;
  tx_free_ = std::max(tx_free_, rx_free_) + byte_time(reply.size()) +
             std::chrono::duration_cast<Clock::duration>(
                 std::chrono::duration<double, std::milli>(fate.delay_ms));
  co_await sleep_until(tx_free_);
  if (!*alive || !running_) co_return;
  boost::system::error_code ec;
  co_await asio::async_write(master_, asio::buffer(reply),
                             asio::redirect_error(asio::use_awaitable, ec));
  if (ec && !is_canceled(ec)) emit("writing the pty failed: " + ec.message());
}

}  // namespace coverd::emu
