#include "daemon/service/run_loop.hpp"

#include <spdlog/spdlog.h>

#include <boost/asio/post.hpp>
#include <cstdio>

namespace coverd::daemon {
namespace {

using Clock = std::chrono::steady_clock;

khepera::OdometryPose pose_of(const config::WorldPose& p) {
  return {{p.x_m, p.y_m}, p.theta_rad()};
}

Clock::duration wall_period(const RunLoopOptions& o) {
  return std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(o.period_s / o.speedup));
}

}  // namespace

const char* to_string(RunEndKind kind) {
  switch (kind) {
    case RunEndKind::finished:
      return "finished";
    case RunEndKind::stopped:
      return "stopped";
    case RunEndKind::failed:
      return "failed";
  }
  return "failed";
}

RunLoop::RunLoop(asio::any_io_executor ex, khepera::Driver& driver, RunLoopOptions options,
                 RunLoopEvents events)
    : ex_(std::move(ex)),
      driver_(driver),
      options_(std::move(options)),
      events_(std::move(events)),
      timer_(ex_),
      odometry_(options_.robot, pose_of(options_.start_pose)) {}

RunLoop::~RunLoop() = default;

void RunLoop::start() {
  asio::co_spawn(ex_, loop(), rethrow_failure);
}

bool RunLoop::begin_run() {
  if (phase_ != Phase::idle || quit_) return false;
  phase_ = Phase::starting;
  stop_request_.reset();
  wake();
  return true;
}

void RunLoop::request_stop(RunEndKind kind, std::string reason) {
  if (phase_ == Phase::idle || stop_request_) return;
  stop_request_.emplace(kind, std::move(reason));
  wake();
}

void RunLoop::shutdown(std::function<void()> done) {
  on_quit_ = std::move(done);
  quit_ = true;
  request_stop(RunEndKind::stopped, "the daemon is stopping");
  wake();
}

void RunLoop::wake() {
  timer_.cancel();
}

double RunLoop::run_time_s() const {
  if (options_.lockstep) return static_cast<double>(cycles_) * options_.step_s;
  return std::chrono::duration<double>(Clock::now() - t0_).count() * options_.speedup;
}

asio::awaitable<void> RunLoop::loop() {
  // Whatever goes wrong inside (a handler that throws, memory), the run ends failed, the robot
  // is told to stop and the loop goes on: the coroutine is detached, and nothing else would.
  for (bool first = true;; first = false) {
    std::string what;
    try {
      co_await run_until_quit(first);
    } catch (const std::exception& e) {
      what = e.what();
    }
    if (what.empty()) break;
    spdlog::error("run loop: {}", what);
    if (phase_ != Phase::idle) {
      try {
        co_await end_run(RunEndKind::failed, "the run loop failed: " + what);
      } catch (const std::exception&) {
        phase_ = Phase::idle;  // its end could not be told; the robot was stopped first
      }
    }
    if (quit_) break;
    // A fault that comes back at once must not spin the loop: a second before going on.
    timer_.expires_after(std::chrono::seconds(1));
    boost::system::error_code ignored;
    co_await timer_.async_wait(asio::redirect_error(asio::use_awaitable, ignored));
  }
  try {
    if (driver_.state() == khepera::LinkState::up) co_await stop_robot();
  } catch (const std::exception& e) {
    spdlog::error("run loop: the last stop: {}", e.what());
  }
  finished_ = true;
  if (on_quit_) std::exchange(on_quit_, nullptr)();
}

asio::awaitable<void> RunLoop::run_until_quit(bool first) {
  // A failure is a down link; the idle poll reconnects (with its backoff, after a restart).
  if (first) co_await driver_.connect();
  next_tick_ = Clock::now();
  while (!quit_) {
    ++progress_;
    if (phase_ == Phase::starting) {
      co_await start_run();
    } else if (phase_ == Phase::running) {
      if (stop_request_) {
        auto [kind, reason] = *stop_request_;
        co_await end_run(kind, std::move(reason));
      } else if (paused_) {
        co_await paused_cycle();
      } else {
        co_await cycle();
      }
    } else {
      co_await idle();
    }
    if (!quit_) co_await pause();
  }
  if (phase_ != Phase::idle) co_await end_run(RunEndKind::stopped, "the daemon is stopping");
}

asio::awaitable<void> RunLoop::pause() {
  boost::system::error_code ignored;
  if (phase_ == Phase::running && paused_) {
    // Sleep here, not in the driver's backoff, so that a stop request wakes the loop at once.
    if (stop_request_ || quit_) co_return;
    // At most a poll at a time, however long the backoff: the loop keeps turning, and systemd's
    // watchdog sees it.
    const auto due =
        std::min({driver_.next_connect_at(), last_good_cycle_ + options_.link_loss_timeout,
                  Clock::now() + options_.idle_poll});
    timer_.expires_at(std::max(due, Clock::now() + std::chrono::milliseconds(1)));
    co_await timer_.async_wait(asio::redirect_error(asio::use_awaitable, ignored));
    co_return;
  }
  if (phase_ == Phase::running && options_.lockstep && !stop_request_) {
    if (options_.lockstep_hold) {
      const auto until = Clock::now() + options_.lockstep_hold_max;
      while (!stop_request_ && !quit_ && Clock::now() < until && options_.lockstep_hold()) {
        timer_.expires_after(std::chrono::milliseconds(1));
        co_await timer_.async_wait(asio::redirect_error(asio::use_awaitable, ignored));
      }
    }
    if (options_.lockstep_max_speedup > 0) {
      const auto due =
          t0_ +
          std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(
              static_cast<double>(cycles_) * options_.step_s / options_.lockstep_max_speedup));
      if (Clock::now() < due) {
        timer_.expires_at(due);
        co_await timer_.async_wait(asio::redirect_error(asio::use_awaitable, ignored));
        co_return;
      }
    }
    // Back to back, yet the socket's handlers get their turn between two cycles.
    co_await asio::post(ex_, asio::use_awaitable);
    co_return;
  }
  if (phase_ != Phase::idle) {
    const auto period = wall_period(options_);
    next_tick_ += period;
    const auto now = Clock::now();
    if (next_tick_ < now - period) next_tick_ = now;  // overrun: no burst to catch up
    timer_.expires_at(next_tick_);
  } else {
    timer_.expires_at(next_poll_);
  }
  if (stop_request_ || phase_ == Phase::starting || quit_) co_return;
  co_await timer_.async_wait(asio::redirect_error(asio::use_awaitable, ignored));
}

asio::awaitable<void> RunLoop::idle() {
  const auto now = Clock::now();
  if (now < next_poll_) co_return;
  next_poll_ = now + options_.idle_poll;
  // A lost link is retried once its backoff (up to serial.backoff_max_ms) is over; the loop
  // waits for that here, a poll at a time, not inside the driver: it keeps turning, and
  // systemd's watchdog sees it.
  if (driver_.state() == khepera::LinkState::down && now < driver_.next_connect_at()) co_return;
  // A keep-alive read: it notices a lost link and, once lost, reconnects with backoff.
  co_await driver_.read_encoders();
}

asio::awaitable<void> RunLoop::start_run() {
  std::error_code ec = co_await driver_.set_speed(0, 0);
  const char* failed = "cannot stop the robot before the run";
  wheels_may_turn_ = static_cast<bool>(ec);
  if (!ec) {
    ec = co_await driver_.set_counters(0, 0);
    failed = "cannot reset the robot's counters";
  }
  cycles_ = 0;
  failed_cycles_ = 0;
  paused_ = false;
  pauses_ = 0;
  paused_total_ = {};
  t0_ = Clock::now();
  next_tick_ = t0_;
  last_good_cycle_ = t0_;
  odometry_.reset(pose_of(options_.start_pose));
  phase_ = Phase::running;
  if (ec) {
    co_await end_run(RunEndKind::failed, std::string(failed) + ": " + driver_.last_error());
    co_return;
  }
  std::string why;
  try {
    planner_.emplace(options_.planner);
  } catch (const std::exception& e) {
    why = std::string("planner: ") + e.what();
  }
  if (!why.empty()) {
    co_await end_run(RunEndKind::failed, why);
    co_return;
  }
  if (events_.on_started) events_.on_started();
}

asio::awaitable<void> RunLoop::cycle() {
  const auto began = Clock::now();
  const auto encoders = co_await driver_.read_encoders();
  if (stop_request_) co_return;
  if (!encoders) {
    co_await cycle_failed("reading the encoders", encoders.error);
    co_return;
  }
  odometry_.update(encoders.value.counts, encoders.value.discontinuity);
  const auto ir = co_await driver_.read_proximity();
  if (stop_request_) co_return;
  if (!ir) {
    co_await cycle_failed("reading the IR sensors", ir.error);
    co_return;
  }
  ++cycles_;
  CycleSample sample;
  sample.cycle = cycles_;
  sample.t_s = run_time_s();
  sample.pose = odometry_.pose();
  sample.d_a_m = odometry_.distance_m();
  sample.counts = encoders.value.counts;
  sample.ir = ir.value;
  planner::Readings in;
  in.time_s = sample.t_s;
  in.x_m = sample.pose.position_m.x();
  in.y_m = sample.pose.position_m.y();
  in.theta_rad = sample.pose.theta_rad;
  in.ir = ir.value;
  std::string why;
  try {
    sample.speeds = planner_->step(in);
  } catch (const std::exception& e) {
    why = std::string("planner: ") + e.what();
  }
  if (!why.empty()) {
    co_await end_run(RunEndKind::failed, why);
    co_return;
  }
  if (planner_->done()) {
    sample.duration_s = std::chrono::duration<double>(Clock::now() - began).count();
    if (events_.on_cycle) events_.on_cycle(sample);
    co_await end_run(RunEndKind::finished, "the planner has covered all the floor it found");
    co_return;
  }
  // From the moment a speed is sent, the wheels may turn, whatever the reply (or its absence).
  const bool moving = sample.speeds.left != 0 || sample.speeds.right != 0;
  if (moving) wheels_may_turn_ = true;
  if (const auto ec = co_await driver_.set_speed(sample.speeds.left, sample.speeds.right)) {
    co_await cycle_failed("setting the wheel speeds", ec);
    co_return;
  }
  if (!moving) wheels_may_turn_ = false;
  failed_cycles_ = 0;
  last_good_cycle_ = Clock::now();
  sample.duration_s = std::chrono::duration<double>(Clock::now() - began).count();
  if (events_.on_cycle) events_.on_cycle(sample);
}

asio::awaitable<void> RunLoop::cycle_failed(const char* what, std::error_code ec) {
  // Unsure now what the robot heard: stop it first (a stop is written even when no answer comes)
  // rather than let it drive on at the last speed while the link is judged: after the first
  // failed cycle, and after any later one that sent a speed (it may have been heard while its
  // reply was lost) or whose stop before went unanswered. The stop may itself take the link
  // down, which is then handled below.
  const bool first = ++failed_cycles_ == 1;
  if (driver_.state() == khepera::LinkState::up && (first || wheels_may_turn_) && !stop_request_) {
    wheels_may_turn_ = true;  // until the stop is answered
    if (!co_await driver_.set_speed(0, 0)) wheels_may_turn_ = false;
  }
  if (driver_.state() == khepera::LinkState::down) {
    if (options_.on_link_loss == LinkLossPolicy::fail) {
      co_await end_run(RunEndKind::failed, "serial link down: " + driver_.last_error() +
                                               " (serial.on_link_loss is \"fail\")");
      co_return;
    }
    // The robot cannot be told anything now; the reconnect's first command stops it.
    paused_ = true;
    ++pauses_;
    paused_at_ = Clock::now();
    failed_cycles_ = 0;
    if (events_.on_paused) events_.on_paused("serial link down: " + driver_.last_error());
    co_return;
  }
  if (failed_cycles_ >= options_.max_failed_cycles)
    co_await end_run(RunEndKind::failed, std::to_string(failed_cycles_) +
                                             " control cycles in a row failed; last: " + what +
                                             ": " + ec.message());
}

asio::awaitable<void> RunLoop::paused_cycle() {
  const auto now = Clock::now();
  if (now - last_good_cycle_ >= options_.link_loss_timeout) {
    const auto waited_s = std::chrono::duration<double>(now - last_good_cycle_).count();
    char text[160];
    std::snprintf(text, sizeof text,
                  "no control cycle through for %.1f s (the serial link down), longer than "
                  "serial.link_loss_timeout_s: ",
                  waited_s);
    co_await end_run(RunEndKind::failed, text + driver_.last_error());
    co_return;
  }
  if (now < driver_.next_connect_at()) co_return;  // pause() sleeps until the backoff ends
  // Reconnects: the driver drains the new link and sends D,0,0 before this H.
  const auto encoders = co_await driver_.read_encoders();
  if (stop_request_ || driver_.state() != khepera::LinkState::up) co_return;
  if (encoders) odometry_.update(encoders.value.counts, encoders.value.discontinuity);
  resume();
}

void RunLoop::resume() {
  const auto gap = Clock::now() - paused_at_;
  paused_ = false;
  paused_total_ += gap;
  wheels_may_turn_ = false;  // the reconnect's first command was D,0,0
  // Run time stands still while paused: the planner sees no gap in its clock.
  t0_ += gap;
  next_tick_ = Clock::now();
  if (events_.on_resumed) events_.on_resumed(std::chrono::duration<double>(gap).count());
}

asio::awaitable<bool> RunLoop::stop_robot() {
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (driver_.state() != khepera::LinkState::up) co_return false;
    if (!co_await driver_.set_speed(0, 0)) {
      wheels_may_turn_ = false;
      co_return true;
    }
  }
  co_return false;
}

RunEnd RunLoop::end_so_far(RunEndKind kind, std::string reason) const {
  RunEnd end;
  const auto& why = ending_ ? ending_ : stop_request_;
  end.kind = why ? why->first : kind;
  end.reason = why ? why->second : std::move(reason);
  end.t_s = run_time_s();
  end.d_a_m = odometry_.distance_m();
  end.pose = odometry_.pose();
  end.cycles = cycles_;
  end.pauses = pauses_;
  auto paused = paused_total_;
  if (paused_) paused += Clock::now() - paused_at_;
  end.paused_s = std::chrono::duration<double>(paused).count();
  return end;
}

asio::awaitable<void> RunLoop::end_run(RunEndKind kind, std::string reason) {
  ending_ = {kind, reason};
  RunEnd end;
  end.kind = kind;
  end.reason = std::move(reason);
  end.robot_stopped = co_await stop_robot();
  ending_.reset();
  if (paused_) {
    const auto gap = Clock::now() - paused_at_;
    paused_total_ += gap;
    t0_ += gap;
    paused_ = false;
  }
  end.t_s = run_time_s();
  end.d_a_m = odometry_.distance_m();
  end.pose = odometry_.pose();
  end.cycles = cycles_;
  end.pauses = pauses_;
  end.paused_s = std::chrono::duration<double>(paused_total_).count();
  phase_ = Phase::idle;
  stop_request_.reset();
  next_poll_ = Clock::now() + options_.idle_poll;
  if (events_.on_end) events_.on_end(end);
}

}  // namespace coverd::daemon
