// The control socket's methods (PRODUCT.md, "Control socket"), but subscribe and unsubscribe,
// which the ControlServer answers itself.

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cmath>
#include <numbers>
#include <optional>

#include "daemon/service/base64.hpp"
#include "daemon/service/service.hpp"

namespace coverd::daemon {
namespace {

using nlohmann::json;

rpc::Error not_allowed(const PeerCredentials& peer) {
  return rpc::make_error(rpc::Code::not_allowed,
                         "not allowed for uid " + std::to_string(peer.uid) +
                             ": start, stop and reference are for root, the daemon's user and "
                             "members of the control socket's group");
}

}  // namespace

void Service::on_request(const PeerCredentials& peer, const rpc::Request& request,
                         const Responder& respond) {
  const std::string& m = request.method;
  if (m == "status") {
    method_status(respond);
  } else if (m == "start") {
    method_start(peer, request, respond);
  } else if (m == "stop") {
    method_stop(peer, respond);
  } else if (m == "map") {
    method_map(request, respond);
  } else if (m == "runs") {
    method_runs(request, respond);
  } else if (m == "reference") {
    method_reference(peer, respond);
  } else if (m == "graph") {
    method_graph(respond);
  } else if (m == "dashboard") {
    method_dashboard(peer, respond);
  } else {
    respond.error(rpc::make_error(rpc::Code::method_not_found,
                                  "unknown method '" + m +
                                      "'; methods: status, start, stop, subscribe, unsubscribe, "
                                      "map, runs, reference, graph, dashboard"));
  }
}

void Service::method_status(const Responder& respond) {
  const auto stats = server_->stats();
  const json record_errors = run_ && !run_->records_errors.empty() ? run_->records_errors : json();
  json r = {{"daemon", "coverd"},
            {"version", COVERD_VERSION},
            {"state", state_name()},
            {"run", run_ ? json(run_->id) : json()},
            {"name", run_ ? json(run_->name) : json()},
            {"t_s", run_ && run_->last ? json(run_->last->t_s) : json()},
            // Control cycles of the run so far: its cycle rate, for load tests and benches.
            {"cycles", run_ && run_->last ? json(run_->last->cycle) : json()},
            {"records_error", record_errors},
            {"paused", loop_ && loop_->paused()},
            {"metrics", run_ && !run_->last_metrics.is_null() ? run_->last_metrics : json()},
            {"link",
             {{"serial",
               {{"state", serial_up_ ? "up" : "down"},
                {"message", serial_message_},
                {"device", options_.config.serial.device},
                {"stats", link_stats_json(driver_->stats())}}},
              {"camera",
               {{"state", feed_->link_state()},
                {"message", camera_message_},
                {"source", options_.config.camera.source}}}}},
            {"clients", stats.clients},
            {"dropped", stats.dropped},
            {"disconnected", stats.disconnected},
            {"idle_closed", stats.idle_closed},
            {"records_dir", records_.dir().string()},
            {"arena", {{"width_m", arena_width_m_}, {"height_m", arena_height_m_}}},
            {"robot", {{"diameter_m", options_.config.robot.diameter_m}}},
            // The deskewed map's pixels: the top of the map PNG, above its caption strip.
            {"map", {{"size_px", options_.config.camera.map_size}}},
            {"http", http_json()}};
  respond.result(r);
}

json Service::http_json() const {
  if (!http_) return nullptr;
  const auto stats = http_->stats();
  return {{"url", http_->url()},
          {"clients", stats.clients},
          {"streams", stats.streams},
          {"dropped", stats.dropped}};
}

namespace {
// Who asked, for the log and a stop's reason: the HTTP page's token holder calls in-process
// (pid 0), as the daemon's own user.
std::string requester(const PeerCredentials& peer) {
  if (peer.pid == 0) return "the dashboard (HTTP, with the token)";
  return "a client (uid " + std::to_string(peer.uid) + ", pid " + std::to_string(peer.pid) + ")";
}
}  // namespace

void Service::method_start(const PeerCredentials& peer, const rpc::Request& request,
                           const Responder& respond) {
  if (!may_control(peer, ::geteuid(), control_group_)) return respond.error(not_allowed(peer));
  std::string name;
  if (const auto it = request.params.find("name"); it != request.params.end()) {
    if (!it->is_string() || it->get_ref<const std::string&>().size() > 200)
      return respond.error(rpc::make_error(rpc::Code::invalid_params,
                                           "\"name\" must be a string of at most 200 bytes"));
    name = it->get<std::string>();
  }
  start_or_wait(peer, name, respond);
}

void Service::start_or_wait(const PeerCredentials& peer, const std::string& name,
                            const Responder& respond) {
  if (first_connect_pending() || !waiting_starts_.empty()) {
    if (waiting_starts_.empty()) {
      first_connect_deadline_ = std::chrono::steady_clock::now() + kFirstConnectWait;
      poll_first_connect();
    }
    waiting_starts_.push_back({peer, name, respond});
    return;
  }
  answer_start(peer, name, respond);
}

void Service::answer_start(const PeerCredentials& peer, const std::string& name,
                           const Responder& respond) {
  std::string id;
  if (auto error = start_run(name, id)) return respond.error(*error);
  spdlog::info("run {} requested by {}", id, requester(peer));
  respond.result({{"run", id}});
}

bool Service::first_connect_pending() const {
  return driver_->state() != khepera::LinkState::up && driver_->last_error().empty() &&
         !shutting_down_ && !run_;
}

// The driver says when the link comes up, not when a first attempt fails: look every 50 ms.
void Service::poll_first_connect() {
  if (!first_connect_pending() || std::chrono::steady_clock::now() >= first_connect_deadline_)
    return answer_waiting_starts();
  first_connect_timer_.expires_after(std::chrono::milliseconds(50));
  first_connect_timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec) poll_first_connect();
  });
}

void Service::answer_waiting_starts() {
  if (waiting_starts_.empty()) return;
  first_connect_timer_.cancel();
  // In the order asked: the first may start a run, the others are told one is active.
  auto waiting = std::move(waiting_starts_);
  waiting_starts_.clear();
  for (const auto& w : waiting) answer_start(w.peer, w.name, w.respond);
}

std::optional<rpc::Error> Service::start_run(const std::string& name, std::string& id) {
  if (shutting_down_)
    return rpc::make_error(rpc::Code::device_unavailable, "stopping", "the daemon is stopping");
  if (run_) return rpc::make_error(rpc::Code::run_active, "run " + run_->id + " is already active");
  if (driver_->state() != khepera::LinkState::up) {
    // Right after the start the first connection may not have been tried yet: no error then.
    const std::string why = driver_->last_error().empty()
                                ? "the link is still connecting; try again in a moment"
                                : driver_->last_error();
    return rpc::make_error(
        rpc::Code::device_unavailable,
        "the robot is not connected (" + options_.config.serial.device + "): " + why);
  }
  ActiveRun run;
  run.name = name;
  run.link_at_start = driver_->stats();
  run.started_at = utc_timestamp();
  std::string detail;
  const json first = {{"started_at", run.started_at},
                      {"serial", options_.config.serial.device},
                      {"camera", options_.config.camera.source}};
  if (records_.create(name, first, device_->emulator() != nullptr, run.id, run.files, detail)) {
    // Refused before the robot moves: a run that cannot have a record would be lost.
    records_error(nullptr, records_.dir().string(), "cannot start a run: " + detail);
    return rpc::make_error(rpc::Code::internal_error, "records", "no run record: " + detail);
  }
  run_ = std::move(run);
  id = run_->id;
  areas_.reset();  // the last run's; this run's come with its map
  if (feed_->configured() && !camera_up_) run_->camera_down_since_s = 0.0;
  // Replay mode: every run starts where the world file puts the robot, as a hand puts the real
  // one back; left where the last run ended, the emulated robot would start there while the
  // odometry starts at the world's start pose.
  if (auto* emu = device_->emulator()) {
    const auto& start = options_.world.start;
    emu->place({start.x_m, start.y_m, start.theta_rad()});
  }
  feed_->begin_run([this, id](std::error_code ec, const std::string& message) {
    if (!run_ || run_->id != id) return;
    if (ec) {
      areas_.reset();  // this run has no map: whatever came meanwhile was the last run's
      RunEnd end;
      end.kind = RunEndKind::failed;
      end.reason = "camera: " + message;
      on_run_end(end);
      return;
    }
    // What the reference shows as obstacles: a tray lit too dimly for its red to read as red
    // shows none, and every figure then counts the blocks as floor never covered.
    if (areas_ && areas_->total_px > 0)
      spdlog::info(
          "run {}: the camera's reference shows {:.1f} % of the map as obstacles (A_o "
          "{:.0f} px)",
          id, 100.0 * areas_->obstacle_px / areas_->total_px, areas_->obstacle_px);
    loop_->begin_run();
  });
  update_status();
  return std::nullopt;
}

void Service::method_stop(const PeerCredentials& peer, const Responder& respond) {
  if (!may_control(peer, ::geteuid(), control_group_)) return respond.error(not_allowed(peer));
  if (!run_) return respond.error(rpc::make_error(rpc::Code::no_run, "no run is active"));
  run_->stop_waiters.push_back(respond);
  const std::string reason = "stopped by " + requester(peer);
  if (loop_->active()) {
    loop_->request_stop(RunEndKind::stopped, reason);
  } else {
    RunEnd end;  // the run was waiting for the camera: the robot never moved
    end.reason = reason;
    end.robot_stopped = true;
    on_run_end(end);
  }
}

namespace {

// What a reply to `request` may put in its result and still fit one line: the line less the
// envelope (`fixed` bytes of it, plus the echoed id). None when the id leaves under half the
// line; the request is then refused, naming `what` would not fit.
std::optional<std::size_t> reply_budget(const rpc::Request& request, std::size_t fixed,
                                        const char* what, const Responder& respond) {
  const std::size_t envelope = fixed + rpc::dump(request.id).size();
  if (envelope < rpc::kMaxLineBytes / 2) return rpc::kMaxLineBytes - envelope;
  respond.error(
      rpc::make_error(rpc::Code::invalid_request,
                      std::string("the request's id leaves no room for ") + what + " in one line"));
  return std::nullopt;
}

}  // namespace

// The map fits one reply line: its PNG, as base64 (4 characters for 3 bytes), within the line
// less room for the envelope. A larger map comes shrunk; "shrink" says by how much.
void Service::method_map(const rpc::Request& request, const Responder& respond) {
  const auto budget = reply_budget(request, 256, "a map", respond);
  if (!budget) return;
  const std::size_t max_png = *budget / 4 * 3;
  feed_->map_png(max_png, [respond](std::error_code ec, const std::string& message,
                                    std::vector<unsigned char> png, int shrink) {
    if (ec)
      return respond.error(
          rpc::make_error(rpc::Code::device_unavailable, "no coverage map: " + message));
    respond.result({{"png_base64", base64_encode(png)}, {"shrink", shrink}});
  });
}

void Service::method_reference(const PeerCredentials& peer, const Responder& respond) {
  if (!may_control(peer, ::geteuid(), control_group_)) return respond.error(not_allowed(peer));
  if (run_)
    return respond.error(rpc::make_error(
        rpc::Code::run_active, "run " + run_->id + " is active; a reference needs an empty tray"));
  feed_->capture_reference([respond](std::error_code ec, const std::string& message) {
    if (ec)
      return respond.error(
          rpc::make_error(rpc::Code::device_unavailable, "no reference captured: " + message));
    respond.result({{"reference", "captured"}});
  });
}

// The newest runs (older than params.before, a run id, when given) that fit one reply line,
// oldest first; "more" when older ones were left out, "next_before" to ask for them.
void Service::method_runs(const rpc::Request& request, const Responder& respond) {
  std::string before;
  if (const auto it = request.params.find("before"); it != request.params.end()) {
    if (!it->is_string())
      return respond.error(
          rpc::make_error(rpc::Code::invalid_params, "\"before\" must be a run id (a string)"));
    before = it->get<std::string>();
  }
  std::vector<std::string> ids = records_.ids();
  if (!before.empty())
    std::erase_if(ids, [&before](const std::string& id) { return id >= before; });
  // Newest first until the line's limit (less room for the envelope and the records dir) is
  // reached: only the page's summaries are read, and one more that did not fit.
  const auto budget = reply_budget(request, 1024 + records_.dir().string().size(), "runs", respond);
  if (!budget) return;
  std::size_t used = 0, first = ids.size();
  std::vector<json> page;
  while (first > 0) {
    json run = records_.summary(ids[first - 1]);
    const std::size_t size = rpc::dump(run).size() + 1;
    if (used + size > *budget && !page.empty()) break;  // one run a reply, whatever its size
    used += size;
    page.push_back(std::move(run));
    --first;
  }
  json runs = json::array();
  for (auto it = page.rbegin(); it != page.rend(); ++it) runs.push_back(std::move(*it));
  json result = {{"runs", runs}, {"records_dir", records_.dir().string()}, {"more", first > 0}};
  if (first > 0) result["next_before"] = ids[first];  // the folder, as "before" compares
  respond.result(result);
}

namespace {

const char* mode_name(planner::Mode m) {
  switch (m) {
    case planner::Mode::Normal:
      return "normal";
    case planner::Mode::Boundary:
      return "boundary";
    case planner::Mode::Travel:
      return "travel";
  }
  return "normal";
}

const char* landmark_name(planner::LandmarkKind k) {
  switch (k) {
    case planner::LandmarkKind::StripEnd:
      return "strip_end";
    case planner::LandmarkKind::ConcaveCorner:
      return "concave_corner";
    case planner::LandmarkKind::ConvexCorner:
      return "convex_corner";
    case planner::LandmarkKind::Unexplored:
      return "unexplored";
  }
  return "strip_end";
}

const char* edge_name(planner::EdgeKind k) {
  switch (k) {
    case planner::EdgeKind::Strip:
      return "strip";
    case planner::EdgeKind::Boundary:
      return "boundary";
    case planner::EdgeKind::Travel:
      return "travel";
  }
  return "strip";
}

}  // namespace

// The planner's graph, in its own (odometry) frame, which starts at the world's start pose.
void Service::method_graph(const Responder& respond) {
  const planner::Planner* p = loop_ ? loop_->planner() : nullptr;
  if (!p) return respond.result({{"run", nullptr}});
  const planner::Snapshot s = p->snapshot();
  json landmarks = json::array();
  for (const auto& l : s.landmarks)
    landmarks.push_back(
        {{"kind", landmark_name(l.kind)}, {"x_m", l.x_m}, {"y_m", l.y_m}, {"visited", l.visited}});
  json edges = json::array();
  for (const auto& e : s.edges)
    edges.push_back(
        {{"from", e.from}, {"to", e.to}, {"kind", edge_name(e.kind)}, {"length_m", e.length_m}});
  json subregions = json::array();
  for (const auto& r : s.subregions)
    subregions.push_back(
        {{"strips", r.strips},
         {"x_min_m", r.x_min_m},
         {"x_max_m", r.x_max_m},
         {"y_min_m", r.y_min_m},
         {"y_max_m", r.y_max_m},
         {"area_m2", r.area_m2},
         {"state", r.state == planner::SubregionState::Covered ? "covered" : "active"}});
  respond.result(
      {{"run", run_ ? json(run_->id) : last_metrics_.value("run", json())},
       {"mode", mode_name(s.mode)},
       {"done", s.done},
       {"action", s.action},
       {"pose",
        {{"x_m", s.x_m}, {"y_m", s.y_m}, {"theta_deg", s.theta_rad * 180.0 / std::numbers::pi}}},
       {"landmarks", landmarks},
       {"edges", edges},
       {"subregions", subregions},
       {"stalls", s.stalls},
       {"heading_fixes", s.heading_fixes},
       // What the planner has learnt of the robot on the way (planner/DESIGN.md).
       {"calibration",
        {{"curvature_rad_per_m", s.curvature},
         {"turn_scale", s.turn_scale},
         {"ir_noise", s.ir_noise},
         {"spacing_m", s.spacing_m}}}});
}

// The page's address; with the token only for peers that may control runs.
void Service::method_dashboard(const PeerCredentials& peer, const Responder& respond) {
  if (!http_)
    return respond.error(rpc::make_error(
        rpc::Code::device_unavailable, "http_off",
        "no HTTP listener: set http.listen in " + (options_.config.source.empty()
                                                       ? std::string("the configuration")
                                                       : options_.config.source.string())));
  const bool control = may_control(peer, ::geteuid(), control_group_);
  const std::string url = http_->url();
  respond.result({{"url", url},
                  {"control", control},
                  {"control_url", control ? json(url + "#token=" + http_->token()) : json()}});
}

void Service::start_http() {
  const config::HttpConfig& h = options_.config.http;
  if (h.listen.empty()) return;
  HttpServerOptions ho;
  ho.listen = h.listen;
  ho.token = h.token.empty() ? random_token() : h.token;
  http_ = std::make_unique<HttpServer>(
      io_.get_executor(), *this, [this] { return metrics_text(); }, ho);
  http_->listen();
  http_->start();
  spdlog::info(
      "http: {} (the page, /events, /map.png, /metrics){}", http_->url(),
      h.token.empty() ? "; coverctl dashboard prints the page's address with its token" : "");
}

std::string Service::metrics_text() const {
  Exposition x;
  x.family("coverd_info", "gauge", "The daemon's version (always 1).");
  x.sample("coverd_info", 1, {{"version", COVERD_VERSION}});
  x.family("coverd_run_active", "gauge", "1 while a coverage run is active.");
  x.sample("coverd_run_active", run_ ? 1 : 0);
  // The figures of the active run (absent until its first metrics: the last run's would be read
  // as this one's), else of the last run; absent before any.
  const json& m = run_ ? run_->last_metrics : last_metrics_;
  const auto figure = [&](const char* name, const char* key, const char* help) {
    x.family(name, "gauge", help);
    if (m.is_object() && m.contains(key) && m[key].is_number())
      x.sample(name, m[key].get<double>());
  };
  figure("coverd_coverage_percent", "C", "Coverage C from the camera (percent, 0..100).");
  figure("coverd_distance_metres", "D_a", "Distance D_a driven, from the encoders (metres).");
  figure("coverd_efficiency", "E", "Efficiency E = D_a / (D_m x C).");
  figure("coverd_run_seconds", "t_s", "Run time t (seconds).");
  x.family("coverd_link_up", "gauge", "1 when the link is up.");
  x.sample("coverd_link_up", serial_up_ ? 1 : 0, {{"link", "serial"}});
  x.sample("coverd_link_up", feed_->link_state() == std::string("up") ? 1 : 0,
           {{"link", "camera"}});
  x.family("coverd_control_cycles_total", "counter", "Control cycles run, all runs.");
  x.sample("coverd_control_cycles_total", static_cast<double>(cycles_total_));
  x.histogram("coverd_control_cycle_duration_seconds",
              "Wall time of a control cycle: encoders and IR read, planner, speeds sent.",
              cycle_durations_);
  x.family("coverd_runs_total", "counter", "Runs ended, by how they ended.");
  for (const char* state : {"finished", "stopped", "failed"}) {
    const auto it = runs_ended_.find(state);
    x.sample("coverd_runs_total", it == runs_ended_.end() ? 0.0 : static_cast<double>(it->second),
             {{"state", state}});
  }
  const auto socket = server_->stats();
  const auto web = http_->stats();
  x.family("coverd_events_dropped_total", "counter",
           "Metrics events dropped from slow clients' queues.");
  x.sample("coverd_events_dropped_total", static_cast<double>(socket.dropped),
           {{"sink", "socket"}});
  x.sample("coverd_events_dropped_total", static_cast<double>(web.dropped), {{"sink", "http"}});
  x.family("coverd_clients_disconnected_total", "counter",
           "Clients disconnected because they stopped reading.");
  x.sample("coverd_clients_disconnected_total", static_cast<double>(socket.disconnected),
           {{"sink", "socket"}});
  x.sample("coverd_clients_disconnected_total", static_cast<double>(web.disconnected),
           {{"sink", "http"}});
  x.family("coverd_clients", "gauge", "Clients connected.");
  x.sample("coverd_clients", static_cast<double>(socket.clients), {{"sink", "socket"}});
  x.sample("coverd_clients", static_cast<double>(web.clients), {{"sink", "http"}});
  const auto link = driver_->stats();
  x.family("coverd_serial_retries_total", "counter", "Serial commands sent again.");
  x.sample("coverd_serial_retries_total", static_cast<double>(link.retries));
  x.family("coverd_serial_timeouts_total", "counter", "Serial replies that did not come in time.");
  x.sample("coverd_serial_timeouts_total", static_cast<double>(link.timeouts));
  return x.text();
}

}  // namespace coverd::daemon
