#pragma once
// The control loop of a coverage run, as coverd sim runs it but over the robot link: every
// cycle reads the encoders (H) and the IR sensors (N), feeds odometry and the planner, and
// sends the planner's wheel speeds (D). Between runs it keeps the link alive (H every
// idle_poll) so that link changes are seen. Run lifecycle: begin_run() (D,0,0 and G,0,0 at the
// next cycle, odometry at the start pose, a fresh planner), cycles, then the run ends as
// finished (the planner is done), stopped (request_stop) or failed (the link went down, the
// planner threw); the robot is told D,0,0 as soon as the current command completes.
//
// Link loss during a run (on_link_loss): "fail" ends the run at once; "pause" (the default)
// holds it, planner and odometry untouched, while the driver reconnects (its first command on
// the new link is D,0,0, so the robot is at rest before anything else), then resumes it; when
// no cycle has gone through for link_loss_timeout (counted across pauses) the run fails. A
// cycle that fails with the link still up is followed by D,0,0. Run time (t_s) does not
// advance while paused.
//
// Pacing: realtime, a cycle every period_s of robot time, i.e. period_s / speedup of wall
// time, with t_s the wall time since the start times speedup; lockstep (an emulator that
// advances step_s per H), cycles back to back with t_s = cycles x step_s (or, with
// lockstep_max_speedup, no faster than that many robot seconds per wall second).
//
// Thread-bound: constructed, called and calling back on the io_context's thread. Independent
// of the socket and the records, so that coverd demo can reuse it.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "config/robot_params.hpp"
#include "config/world.hpp"
#include "khepera/driver.hpp"
#include "khepera/odometry.hpp"
#include "planner/planner.hpp"

namespace coverd::daemon {

enum class LinkLossPolicy { pause, fail };

struct RunLoopOptions {
  config::RobotParams robot;
  config::WorldPose start_pose;  // where odometry starts a run
  planner::PlannerParams planner;
  bool lockstep = false;
  double step_s = 0.01;    // lockstep: robot time per cycle
  double period_s = 0.02;  // realtime: the control cycle in robot time (50 Hz)
  double speedup = 1.0;    // realtime: robot seconds per wall second
  // Lockstep: at most this many robot seconds per wall second (0: none, back to back).
  double lockstep_max_speedup = 0.0;
  // Lockstep: while this says so (the rendered camera behind), the next cycle waits, in 1 ms
  // steps, up to lockstep_hold_max a cycle (a camera that no longer moves slows the run, never
  // stops it).
  std::function<bool()> lockstep_hold;
  std::chrono::milliseconds lockstep_hold_max{100};
  std::chrono::milliseconds idle_poll{200};
  int max_failed_cycles = 5;  // cycles in a row that fail with the link still up
  LinkLossPolicy on_link_loss = LinkLossPolicy::pause;  // serial.on_link_loss
  std::chrono::milliseconds link_loss_timeout{30000};   // serial.link_loss_timeout_s
};

struct CycleSample {
  std::uint64_t cycle = 0;
  double t_s = 0.0;
  khepera::OdometryPose pose;
  double d_a_m = 0.0;
  std::array<std::int32_t, 2> counts{};
  std::array<int, 8> ir{};
  planner::WheelSpeeds speeds;
  double duration_s = 0.0;  // wall time of the cycle: H and N asked and answered, planner, D
};

enum class RunEndKind { finished, stopped, failed };
const char* to_string(RunEndKind kind);

struct RunEnd {
  RunEndKind kind = RunEndKind::stopped;
  std::string reason;
  double t_s = 0.0;
  double d_a_m = 0.0;
  khepera::OdometryPose pose;
  std::uint64_t cycles = 0;
  bool robot_stopped = false;  // D,0,0 was acknowledged
  int pauses = 0;              // times the run was paused by a lost link
  double paused_s = 0.0;       // wall time spent paused
};

struct RunLoopEvents {
  std::function<void()> on_started;  // counters reset; cycles follow
  std::function<void(const CycleSample&)> on_cycle;
  std::function<void(const RunEnd&)> on_end;
  // The link was lost and the run holds (policy "pause"); `reason` says why.
  std::function<void(const std::string& reason)> on_paused;
  // The link is back, the robot was told D,0,0 first, and cycles follow.
  std::function<void(double paused_s)> on_resumed;
};

class RunLoop {
 public:
  RunLoop(asio::any_io_executor ex, khepera::Driver& driver, RunLoopOptions options,
          RunLoopEvents events);
  ~RunLoop();
  RunLoop(const RunLoop&) = delete;
  RunLoop& operator=(const RunLoop&) = delete;

  void start();  // spawns the loop: connect, then idle until begin_run
  // False when a run is active or the loop is shutting down.
  bool begin_run();
  // Ends the active run as `kind` (stopped or failed) with `reason`; no-op when idle.
  void request_stop(RunEndKind kind, std::string reason);
  // Ends any run, commands D,0,0, ends the loop; `done` runs once the robot was told to stop
  // (or could not be: link down).
  void shutdown(std::function<void()> done);
  // The run's end as far as it has come, for an end the loop cannot finish (the daemon's stop
  // past its wait): the kind and reason of the end underway or asked for (the given ones if
  // neither), run time, distance, pose, cycles and pauses; robot_stopped false.
  RunEnd end_so_far(RunEndKind kind, std::string reason) const;

  bool active() const { return phase_ != Phase::idle; }
  // The loop's coroutine has returned (after shutdown): nothing of it waits on the io_context.
  bool finished() const { return finished_; }
  bool paused() const { return paused_; }
  std::uint64_t progress() const { return progress_; }  // loop iterations, for the watchdog
  const khepera::Driver& driver() const { return driver_; }
  // The planner of the active run, or of the last one until the next starts (null before any).
  const planner::Planner* planner() const { return planner_ ? &*planner_ : nullptr; }

 private:
  enum class Phase { idle, starting, running };
  asio::awaitable<void> loop();
  asio::awaitable<void> run_until_quit(bool first);
  asio::awaitable<void> start_run();
  asio::awaitable<void> cycle();
  asio::awaitable<void> idle();
  asio::awaitable<void> end_run(RunEndKind kind, std::string reason);
  asio::awaitable<bool> stop_robot();
  asio::awaitable<void> cycle_failed(const char* what, std::error_code ec);
  asio::awaitable<void> pause();
  asio::awaitable<void> paused_cycle();
  void resume();
  double run_time_s() const;
  void wake();

  asio::any_io_executor ex_;
  khepera::Driver& driver_;
  RunLoopOptions options_;
  RunLoopEvents events_;
  asio::steady_timer timer_;
  khepera::Odometry odometry_;
  std::optional<planner::Planner> planner_;
  Phase phase_ = Phase::idle;
  std::optional<std::pair<RunEndKind, std::string>> stop_request_;
  std::optional<std::pair<RunEndKind, std::string>> ending_;  // end_run() underway
  bool quit_ = false;
  bool finished_ = false;
  std::function<void()> on_quit_;
  std::uint64_t progress_ = 0;
  std::uint64_t cycles_ = 0;
  int failed_cycles_ = 0;
  // A speed other than 0 was sent (or a stop went unanswered) since the last answered stop: a
  // failed cycle must stop the robot again.
  bool wheels_may_turn_ = false;
  bool paused_ = false;
  int pauses_ = 0;
  std::chrono::steady_clock::time_point paused_at_{};
  // The last control cycle that went through: serial.link_loss_timeout_s counts from it, so a
  // link that comes up and fails again at once cannot keep a run going by pausing anew.
  std::chrono::steady_clock::time_point last_good_cycle_{};
  std::chrono::steady_clock::duration paused_total_{};
  std::chrono::steady_clock::time_point t0_{};
  std::chrono::steady_clock::time_point next_tick_{};
  std::chrono::steady_clock::time_point next_poll_{};
};

}  // namespace coverd::daemon
