#include "daemon/service/service.hpp"

#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "daemon/sim_run.hpp"
#include "emulator/truth.hpp"
#include "metrics/equations.hpp"

namespace coverd::daemon {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

json number_or_null(double v) {
  return std::isfinite(v) ? json(v) : json();
}

double degrees(double rad) {
  return rad * 180.0 / std::numbers::pi;
}

json pose_json(const khepera::OdometryPose& p) {
  return {
      {"x_m", p.position_m.x()}, {"y_m", p.position_m.y()}, {"theta_deg", degrees(p.theta_rad)}};
}

}  // namespace

Service::Service(asio::io_context& io, ServiceOptions options, std::unique_ptr<CoverageFeed> feed)
    : io_(io),
      options_(std::move(options)),
      feed_(std::move(feed)),
      notifier_(Notifier::from_environment()),
      records_(options_.config.records_dir),
      watchdog_timer_(io),
      status_timer_(io),
      shutdown_timer_(io),
      first_connect_timer_(io) {}

Service::~Service() {
  if (http_) http_->stop();
  if (server_) server_->stop();
  if (feed_) feed_->stop();
}

void Service::start() {
  const config::Config& c = options_.config;
  if (std::string why; const auto ec = records_.lock(why)) {
    // Another daemon on the same folder: marking its live run interrupted would corrupt it.
    if (ec == std::errc::resource_unavailable_try_again) throw std::runtime_error(why);
    spdlog::warn("{}", why);
  }
  for (const auto& m : records_.mark_interrupted()) {
    if (!m.problem.empty())
      spdlog::error("run {} was found unfinished, and its record cannot be marked interrupted: {}",
                    m.id, m.problem);
    else
      spdlog::warn("run {} was cut short by the daemon's end; its record is marked interrupted{}",
                   m.id, m.note.empty() ? "" : " (" + m.note + ")");
  }

  DeviceOptions device;
  device.device = c.serial.device;
  device.baud = c.serial.baud;
  device.world = options_.world;
  device.robot = c.robot;
  device.emulator = c.emulator;
  device_ = std::make_unique<RobotDevice>(device);
  arena_width_m_ = c.arena.width_m;
  arena_height_m_ = c.arena.height_m;
  if (auto* emu = device_->emulator()) {
    spdlog::info("replay mode: the built-in emulator serves {} on {}", options_.world.name,
                 emu->tty());
    // The rendered camera films the world itself, and sees it where the emulator has it.
    arena_width_m_ = options_.world.width_m;
    arena_height_m_ = options_.world.height_m;
    feed_->set_true_position([emu]() -> std::optional<TruePosition> {
      const auto truth = emu->truth();
      return TruePosition{truth.time_s, truth.pose.x_m, truth.pose.y_m};
    });
  }

  arena_area_m2_ = arena_width_m_ * arena_height_m_;
  // Without the camera's areas, D_m comes from the world file: the emulator's world, or one
  // the lab gave for its real tray. A real robot with neither has no D_m (null), not the
  // built-in paper tray's.
  floor_area_m2_ =
      device_->emulator() || !c.world.empty()
          ? emu::TruthMap(options_.world, c.robot.radius_m(), 0.002).summary().floor_area_m2
          : std::nan("");

  const auto ex = io_.get_executor();
  driver_ = std::make_unique<khepera::Driver>(ex, device_->opener(ex), driver_options(c.serial));
  driver_->on_state([this](khepera::LinkState s, const std::string& m) { on_serial(s, m); });
  driver_->on_reset([this](const std::string& m) { on_robot_reset(m); });

  RunLoopOptions lo;
  lo.robot = c.robot;
  lo.start_pose = options_.world.start;
  lo.planner = planner_params(c.robot);
  lo.lockstep = c.emulator.clock == config::EmulatorClock::lockstep;
  lo.step_s = c.emulator.dt_ms / 1000.0;
  lo.speedup = c.emulator.speedup;
  lo.lockstep_max_speedup = options_.lockstep_max_speedup;
  if (lo.lockstep) lo.lockstep_hold = [this] { return feed_ && feed_->behind(); };
  lo.on_link_loss = c.serial.pause_on_link_loss ? LinkLossPolicy::pause : LinkLossPolicy::fail;
  lo.link_loss_timeout = std::chrono::milliseconds(
      static_cast<std::int64_t>(std::llround(c.serial.link_loss_timeout_s * 1000.0)));
  RunLoopEvents events;
  events.on_started = [this] { on_run_started(); };
  events.on_cycle = [this](const CycleSample& s) { on_cycle(s); };
  events.on_end = [this](const RunEnd& e) { on_run_end(e); };
  events.on_paused = [this](const std::string& reason) { on_run_paused(reason); };
  events.on_resumed = [this](double paused_s) { on_run_resumed(paused_s); };
  loop_ = std::make_unique<RunLoop>(ex, *driver_, lo, std::move(events));

  ControlServerOptions so;
  so.hello = {{"daemon", "coverd"},
              {"version", COVERD_VERSION},
              {"proto", {{"major", rpc::kProtoMajor}, {"minor", rpc::kProtoMinor}}}};
  so.idle_timeout = std::chrono::milliseconds(options_.config.control_idle_timeout_ms);
  so.max_clients = static_cast<std::size_t>(options_.config.control_max_clients);
  server_ = std::make_unique<ControlServer>(ex, *this, so);
  auto fds = listen_fds();
  if (fds.size() > 1)
    throw std::runtime_error("systemd handed over " + std::to_string(fds.size()) +
                             " sockets; coverd takes one (the control socket)");
  if (fds.size() == 1) {
    server_->adopt(fds.front().release());
    const std::string path = server_->local_path();
    spdlog::info("control socket {} handed over by systemd", path.empty() ? "(unnamed)" : path);
    if (!path.empty() && path != c.control_socket)
      spdlog::warn("control.socket {} is not used: systemd handed over {}", c.control_socket, path);
  } else {
    const std::string warning = server_->listen(c.control_socket, group_id("coverd"));
    if (!warning.empty()) spdlog::warn("{}", warning);
    spdlog::info("control socket {} (mode 0660)", c.control_socket);
  }
  // start, stop and reference: for members of the socket's group (and root, and our user).
  struct stat st {};
  if (const std::string path = server_->local_path();
      !path.empty() && ::stat(path.c_str(), &st) == 0)
    control_group_ = st.st_gid;
  FeedEvents feed_events;
  feed_events.on_areas = [this](const CoverageAreas& a) { areas_ = a; };
  feed_events.on_link = [this](bool up, const std::string& m) { on_camera(up, m); };
  feed_->start(std::move(feed_events));

  start_http();
  server_->start();
  loop_->start();

  notifier_.send("READY=1\nSTATUS=idle, serial connecting");
  if (const auto interval = notifier_.watchdog_interval()) {
    // A control cycle reads the encoders and the IR and sets the speeds: with a silent robot
    // each command takes all its attempts. Longer than the ping interval, the watchdog could
    // end a daemon that is only waiting.
    const auto& serial = options_.config.serial;
    const auto cycle = std::chrono::milliseconds(3 * (serial.retries + 1) * serial.timeout_ms);
    if (cycle >= *interval)
      spdlog::warn(
          "a control cycle with a silent robot may take {} ms (3 commands x (serial.retries + "
          "1) x serial.timeout_ms), past half of systemd's WatchdogSec ({} ms): lower them, or "
          "raise WatchdogSec",
          cycle.count(), std::chrono::duration_cast<std::chrono::milliseconds>(*interval).count());
    watchdog_tick();
  }
  update_status();
}

void Service::shutdown(std::function<void()> done) {
  if (shut_down_) {
    if (done) done();
    return;
  }
  on_shutdown_ = std::move(done);
  if (shutting_down_) return;
  shutting_down_ = true;
  answer_waiting_starts();  // "the daemon is stopping"
  notifier_.send("STOPPING=1\nSTATUS=stopping");
  spdlog::info("stopping{}", run_ ? ": ending run " + run_->id : "");
  if (!loop_) {
    finish_shutdown();
    return;
  }
  loop_->shutdown([this] { finish_shutdown(); });
  // With the link down the loop may sit in a reconnect backoff: do not wait for it. With it up,
  // wait as long as a stop may take to be answered or given up (two commands, each with its
  // retries), from 1.5 s to 6 s, inside the unit's TimeoutStopSec=10s: past that the driver is
  // abandoned, with a blind stop, and the summary written.
  const auto& serial = options_.config.serial;
  shutdown_timer_.expires_after(
      std::clamp(std::chrono::milliseconds(2 * (serial.retries + 1) * serial.timeout_ms + 500),
                 std::chrono::milliseconds(1500), std::chrono::milliseconds(6000)));
  shutdown_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) finish_shutdown();
  });
}

void Service::settle_after_stop() {
  io_.restart();
  if (driver_) driver_->abandon();
  for (int i = 0; i < 200 && loop_ && !loop_->finished(); ++i)
    io_.run_one_for(std::chrono::milliseconds(10));
  for (int i = 0; i < 10 && io_.poll() > 0; ++i) {
  }
}

void Service::finish_shutdown() {
  if (shut_down_) return;
  shut_down_ = true;
  shutdown_timer_.cancel();
  if (run_) {
    // How the run was ending (a stop asked for, a failure underway), with its pauses; the loop
    // could not finish it, and the robot's stop went unacknowledged.
    // (A run exists only through the loop, which the constructor made.)
    const std::string unacknowledged = "the daemon stopped before the robot acknowledged";
    RunEnd end = loop_->end_so_far(RunEndKind::stopped, unacknowledged);
    if (end.reason != unacknowledged) end.reason += "; " + unacknowledged + " its stop";
    on_run_end(end);
  }
  watchdog_timer_.cancel();
  status_timer_.cancel();
  // The camera thread writes the maps it was asked for before it ends; what it answers then
  // no longer reaches us, so the runs still waiting for theirs end here, before the sockets
  // close (their clients still get the run's end).
  feed_->stop();
  while (!ending_.empty()) {
    const std::string id = ending_.begin()->first;
    const std::string map_path = (ending_.begin()->second.dir / "map.png").string();
    std::error_code ec;
    const bool written = std::filesystem::exists(map_path, ec);
    complete_run_end(
        id, written ? std::nullopt : std::optional<std::string>("the daemon stopped first"),
        feed_->written_areas(map_path));
  }
  if (http_) http_->stop();
  if (server_) server_->stop();
  if (on_shutdown_) std::exchange(on_shutdown_, nullptr)();
}

std::string Service::state_name() const {
  if (shutting_down_) return "stopping";
  return run_ ? "running" : "idle";
}

void Service::publish(Topic topic, const char* method, json params) {
  params["seq"] = ++seq_;
  if (server_) server_->publish(topic, method, params);
  if (http_) http_->publish(method, params);
  if (options_.observer) options_.observer(method, params);
}

namespace {

// One entry of a summary's records_error list.
json records_error_entry(const std::string& file, const std::string& path,
                         const std::string& message, const json& t_s) {
  return {{"file", file}, {"path", path}, {"message", message}, {"t_s", t_s}};
}

}  // namespace

void Service::record(ActiveRun& run, JsonLines& lines, const json& value, const char* file) {
  if (!lines) return;
  const auto ec = lines.append(value);
  if (!ec) return;
  // Stop the file here so that it stays a whole prefix of the run, with no gap inside.
  lines.close();
  const std::string path = (run.files.dir / file).string();
  run.records_errors.push_back(
      records_error_entry(file, path, ec.message(), run.last ? json(run.last->t_s) : json()));
  records_error(run.id, path,
                "cannot append to " + std::string(file) + ": " + ec.message() +
                    "; the run goes on, the file is written no further");
}

void Service::records_error(const json& run, const std::string& path, const std::string& message) {
  spdlog::error("records: {}: {}", path, message);
  publish(Topic::run, "error",
          {{"what", "records"}, {"run", run}, {"path", path}, {"message", message}});
}

json link_stats_json(const khepera::DriverStats& st) {
  return {{"commands", st.commands},
          {"retries", st.retries},
          {"timeouts", st.timeouts},
          {"failures", st.failures},
          {"bad_replies", st.bad_replies},
          {"stale_lines", st.stale_lines},
          {"syncs", st.syncs},
          {"rejected_encoder_reads", st.rejected_encoder_reads},
          {"resets", st.resets_detected},
          {"link_downs", st.link_downs},
          {"connects", st.connects}};
}

void Service::put_figures(json& m, double d_a_m, const std::optional<CoverageAreas>& areas) const {
  double floor_m2 = floor_area_m2_;
  double c = std::nan("");
  // A map that has taken no frame yet (a camera that has delivered none this run) measured
  // nothing: no C, rather than 0 %. Its reference still gives the floor.
  const bool measured = areas && areas->frames > 0;
  if (areas) {
    if (measured)
      c = metrics::coverage_percent(areas->total_px, areas->obstacle_px, areas->covered_px);
    if (areas->total_px > 0)
      floor_m2 = arena_area_m2_ * (areas->total_px - areas->obstacle_px) / areas->total_px;
  }
  const double d_m = metrics::minimum_path_m(floor_m2, options_.config.robot.diameter_m);
  m["C"] = number_or_null(c);
  m["D_a"] = d_a_m;
  m["D_m"] = number_or_null(d_m);
  m["E"] = number_or_null(metrics::efficiency(d_a_m, d_m, c));
  m["A_t"] = areas ? json(areas->total_px) : json();
  m["A_o"] = areas ? json(areas->obstacle_px) : json();
  m["A_r"] = measured ? json(areas->covered_px) : json();
}

json Service::metrics_params(const CycleSample& s, const std::string& state) {
  json m;
  m["run"] = run_ ? json(run_->id) : json();
  m["t_s"] = s.t_s;
  put_figures(m, s.d_a_m, areas_);
  m["pose"] = pose_json(s.pose);
  m["state"] = state;
  // C is the last value the camera gave: frozen while the camera is down.
  m["C_stale"] = areas_.has_value() && feed_->configured() && !camera_up_;
  return m;
}

void Service::on_run_started() {
  if (!run_) return;
  run_->started = true;
  spdlog::info("run {} started{}", run_->id, run_->name.empty() ? "" : " (" + run_->name + ")");
  publish(Topic::run, "run",
          {{"run", run_->id}, {"state", "started"}, {"reason", "started by a client"}});
  update_status();
}

void Service::on_cycle(const CycleSample& s) {
  ++cycles_total_;
  cycle_durations_.observe(s.duration_s);
  if (!run_) return;
  run_->last = s;
  record(*run_, run_->files.odometry,
         {{"t_s", s.t_s},
          {"x_m", s.pose.position_m.x()},
          {"y_m", s.pose.position_m.y()},
          {"theta_deg", degrees(s.pose.theta_rad)},
          {"left", s.counts[0]},
          {"right", s.counts[1]},
          {"D_a", s.d_a_m}},
         "odometry.jsonl");
  if (auto* emu = device_->emulator()) {
    // t_s is the run's time, as in odometry.jsonl, so the two files line up line by line; the
    // emulator's own clock, which runs on from the daemon's start, is emulator_s.
    const auto truth = emu->truth();
    record(*run_, run_->files.trace,
           {{"t_s", s.t_s},
            {"emulator_s", truth.time_s},
            {"x_m", truth.pose.x_m},
            {"y_m", truth.pose.y_m},
            {"theta_deg", degrees(truth.pose.theta_rad)},
            {"left", truth.counts[0]},
            {"right", truth.counts[1]}},
           "trace.jsonl");
  }
  const auto now = Clock::now();
  if (now - run_->last_publish < options_.metrics_period) return;
  run_->last_publish = now;
  json m = metrics_params(s, "running");
  publish(Topic::metrics, "metrics", m);
  m["seq"] = seq_;
  record(*run_, run_->files.metrics, m, "metrics.jsonl");
  run_->last_metrics = std::move(m);
}

void Service::on_run_end(const RunEnd& end) {
  if (!run_) return;
  ActiveRun run = std::move(*run_);
  const std::string state = to_string(end.kind);
  CycleSample last = run.last.value_or(CycleSample{});
  last.t_s = end.t_s;
  last.d_a_m = end.d_a_m;
  last.pose = end.pose;
  json m = metrics_params(last, state);
  m["run"] = run.id;  // run_ still holds the run, but its id has moved out
  publish(Topic::metrics, "metrics", m);
  m["seq"] = seq_;
  last_metrics_ = m;
  ++runs_ended_[state];
  record(run, run.files.metrics, m, "metrics.jsonl");
  // On the disk before the summary (itself synced) says the record is complete: a power cut
  // after the end would leave a "finished" run with short series.
  for (auto [lines, file] : {std::pair{&run.files.metrics, "metrics.jsonl"},
                             std::pair{&run.files.odometry, "odometry.jsonl"},
                             std::pair{&run.files.trace, "trace.jsonl"}}) {
    if (const auto ec = lines->sync()) {
      const std::string path = (run.files.dir / file).string();
      run.records_errors.push_back(records_error_entry(file, path, ec.message(), end.t_s));
      records_error(run.id, path, "cannot sync " + std::string(file) + ": " + ec.message());
    }
  }

  json summary = m;
  summary.erase("seq");
  summary["run"] = run.id;
  summary["name"] = run.name;
  summary["reason"] = end.reason;
  summary["started_at"] = run.started_at;
  summary["ended_at"] = utc_timestamp();
  summary["cycles"] = end.cycles;
  summary["robot_stopped"] = end.robot_stopped;
  summary["serial"] = options_.config.serial.device;
  summary["camera"] = options_.config.camera.source;
  // Run time without camera frames: C undercounts what the robot covered meanwhile (and C_stale
  // says only whether the camera was down at the end).
  if (feed_->configured())
    summary["camera_down_s"] =
        run.camera_down_s +
        (run.camera_down_since_s ? std::max(0.0, end.t_s - *run.camera_down_since_s) : 0.0);
  summary["link"] = link_stats_json(driver_->stats() - run.link_at_start);  // this run's
  summary["pauses"] = end.pauses;
  summary["paused_s"] = end.paused_s;
  if (!run.records_errors.empty()) summary["records_error"] = run.records_errors;
  run_.reset();
  EndingRun ending;
  ending.dir = run.files.dir;
  ending.summary = std::move(summary);
  ending.result = {{"run", run.id},
                   {"state", state},
                   {"reason", end.reason},
                   {"t_s", end.t_s},
                   {"D_a", end.d_a_m}};
  ending.failed = end.kind == RunEndKind::failed;
  ending.stop_waiters = std::move(run.stop_waiters);
  ending_[run.id] = std::move(ending);
  update_status();
  const std::string map_path = (run.files.dir / "map.png").string();
  feed_->end_run(map_path, [this, id = run.id](std::error_code ec, const std::string& message,
                                               std::optional<CoverageAreas> final_areas) {
    complete_run_end(id, ec ? std::optional<std::string>(message) : std::nullopt, final_areas);
  });
}

void Service::complete_run_end(const std::string& id, const std::optional<std::string>& map_problem,
                               const std::optional<CoverageAreas>& final_areas) {
  const auto it = ending_.find(id);
  if (it == ending_.end()) return;
  EndingRun e = std::move(it->second);
  ending_.erase(it);
  // The summary's figures are those of the map as written: frames that came in after the last
  // metrics (the robot at rest) are in map.png, so they are in C too.
  if (final_areas) put_figures(e.summary, e.summary.value("D_a", 0.0), final_areas);
  const std::string map_path = (e.dir / "map.png").string();
  if (map_problem && feed_->configured()) {
    // The map is the record's too: its failure is listed as any file's.
    if (!e.summary.contains("records_error")) e.summary["records_error"] = json::array();
    e.summary["records_error"].push_back(
        records_error_entry("map.png", map_path, *map_problem, e.result["t_s"]));
    records_error(id, map_path, "no map.png: " + *map_problem);
  }
  // On failure summary.json still says "running" (no temporary is left): the next start marks
  // the record interrupted, never complete.
  if (auto ec = records_.write_summary(id, e.summary)) {
    records_error(id, (e.dir / "summary.json").string(),
                  "cannot write the run's summary: " + ec.message() +
                      "; the record stays unfinished and is marked interrupted at the next start");
    // Its end (the reason, D_a, C, the link's figures) is nowhere else: the journal keeps it.
    spdlog::error("run {}: the summary that could not be written: {}", id, rpc::dump(e.summary));
  }
  const std::string& state = e.result["state"].get_ref<const std::string&>();
  const std::string& reason = e.result["reason"].get_ref<const std::string&>();
  publish(Topic::run, "run", {{"run", id}, {"state", state}, {"reason", reason}});
  if (e.failed)
    spdlog::warn("run {} failed: {}", id, reason);
  else
    spdlog::info("run {} {}: {}", id, state, reason);
  for (const auto& waiter : e.stop_waiters) waiter.result(e.result);
  if (options_.observer)
    options_.observer(
        "record",
        {{"run", id}, {"dir", e.dir.string()}, {"map", map_problem ? json() : json(map_path)}});
  update_status();
}

void Service::on_serial(khepera::LinkState s, const std::string& message) {
  serial_up_ = s == khepera::LinkState::up;
  serial_message_ = message;
  if (serial_up_)
    spdlog::info("serial link up: {}", message);
  else
    spdlog::warn("serial link down: {}", message);
  publish(Topic::link, "link",
          {{"link", "serial"}, {"state", serial_up_ ? "up" : "down"}, {"message", message}});
  update_status();
}

void Service::on_robot_reset(const std::string& message) {
  spdlog::warn("{}", message);
  publish(Topic::link, "link",
          {{"link", "serial"}, {"state", "up"}, {"reset", true}, {"message", message}});
}

void Service::on_run_paused(const std::string& reason) {
  if (!run_) return;
  spdlog::warn("run {} paused: {}; it fails if no control cycle goes through for {} s", run_->id,
               reason, options_.config.serial.link_loss_timeout_s);
  json m = metrics_params(run_->last.value_or(CycleSample{}), "paused");
  m["reason"] = reason;
  publish(Topic::metrics, "metrics", m);
  m["seq"] = seq_;
  record(*run_, run_->files.metrics, m, "metrics.jsonl");
  run_->last_metrics = std::move(m);  // status shows the pause and why until the run goes on
  update_status();
}

void Service::on_run_resumed(double paused_s) {
  if (!run_) return;
  spdlog::info("run {} resumes after {:.1f} s paused", run_->id, paused_s);
  update_status();
}

void Service::on_camera(bool up, const std::string& message) {
  if (run_) {
    const double t = run_->last ? run_->last->t_s : 0.0;
    if (!up && !run_->camera_down_since_s) run_->camera_down_since_s = t;
    if (up && run_->camera_down_since_s) {
      run_->camera_down_s += t - *run_->camera_down_since_s;
      run_->camera_down_since_s.reset();
    }
  }
  camera_up_ = up;
  camera_message_ = message;
  if (up)
    spdlog::info("camera up: {}", message);
  else
    spdlog::warn("camera down: {}", message);
  publish(Topic::link, "link",
          {{"link", "camera"}, {"state", up ? "up" : "down"}, {"message", message}});
  update_status();
}

void Service::update_status() {
  std::string text = state_name();
  if (run_) text += " run " + run_->id;
  text += ", serial " + std::string(serial_up_ ? "up" : "down") + ", camera " + feed_->link_state();
  if (run_ && !run_->last_metrics.is_null() && run_->last_metrics["C"].is_number()) {
    char c[32];
    std::snprintf(c, sizeof c, ", C=%.1f%%", run_->last_metrics["C"].get<double>());
    text += c;
  }
  if (text != last_status_) {
    last_status_ = text;
    notifier_.send("STATUS=" + text);
  }
  if (shut_down_) return;
  status_timer_.expires_after(std::chrono::seconds(1));
  status_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) update_status();
  });
}

void Service::watchdog_tick() {
  // Pinged only while the control loop turns: a loop stuck in one await starves systemd's
  // watchdog and gets the daemon restarted.
  const auto progress = loop_->progress();
  if (progress != last_progress_) notifier_.send("WATCHDOG=1");
  last_progress_ = progress;
  watchdog_timer_.expires_after(*notifier_.watchdog_interval());
  watchdog_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) watchdog_tick();
  });
}

}  // namespace coverd::daemon
