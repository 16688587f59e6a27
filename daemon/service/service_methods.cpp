// The control socket's methods (PRODUCT.md, "Control socket"), but subscribe and unsubscribe,
// which the ControlServer answers itself.

#include <spdlog/spdlog.h>
#include <unistd.h>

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
    method_map(respond);
  } else if (m == "runs") {
    method_runs(respond);
  } else if (m == "reference") {
    method_reference(peer, respond);
  } else {
    respond.error(rpc::make_error(rpc::Code::method_not_found,
                                  "unknown method '" + m +
                                      "'; methods: status, start, stop, subscribe, unsubscribe, "
                                      "map, runs, reference"));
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
            {"records_dir", records_.dir().string()}};
  respond.result(r);
}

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
  std::string id;
  if (auto error = start_run(name, id)) return respond.error(*error);
  spdlog::info("run {} requested by uid {} (pid {})", id, peer.uid, peer.pid);
  respond.result({{"run", id}});
}

std::optional<rpc::Error> Service::start_run(const std::string& name, std::string& id) {
  if (shutting_down_)
    return rpc::make_error(rpc::Code::device_unavailable, "stopping", "the daemon is stopping");
  if (run_) return rpc::make_error(rpc::Code::run_active, "run " + run_->id + " is already active");
  if (driver_->state() != khepera::LinkState::up)
    return rpc::make_error(rpc::Code::device_unavailable, "the robot is not connected (" +
                                                              options_.config.serial.device +
                                                              "): " + driver_->last_error());
  ActiveRun run;
  run.name = name;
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
  feed_->begin_run([this, id](std::error_code ec, const std::string& message) {
    if (!run_ || run_->id != id) return;
    if (ec) {
      RunEnd end;
      end.kind = RunEndKind::failed;
      end.reason = "camera: " + message;
      on_run_end(end);
      return;
    }
    loop_->begin_run();
  });
  update_status();
  return std::nullopt;
}

void Service::method_stop(const PeerCredentials& peer, const Responder& respond) {
  if (!may_control(peer, ::geteuid(), control_group_)) return respond.error(not_allowed(peer));
  if (!run_) return respond.error(rpc::make_error(rpc::Code::no_run, "no run is active"));
  run_->stop_waiters.push_back(respond);
  const std::string reason = "stopped by a client (uid " + std::to_string(peer.uid) + ")";
  if (loop_->active()) {
    loop_->request_stop(RunEndKind::stopped, reason);
  } else {
    RunEnd end;  // the run was waiting for the camera: the robot never moved
    end.reason = reason;
    end.robot_stopped = true;
    on_run_end(end);
  }
}

void Service::method_map(const Responder& respond) {
  feed_->map_png(
      [respond](std::error_code ec, const std::string& message, std::vector<unsigned char> png) {
        if (ec)
          return respond.error(
              rpc::make_error(rpc::Code::device_unavailable, "no coverage map: " + message));
        respond.result({{"png_base64", base64_encode(png)}});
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

void Service::method_runs(const Responder& respond) {
  json runs = json::array();
  for (auto& r : records_.list()) runs.push_back(std::move(r));
  respond.result({{"runs", runs}, {"records_dir", records_.dir().string()}});
}

}  // namespace coverd::daemon
