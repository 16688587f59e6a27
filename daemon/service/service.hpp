#pragma once
// coverd daemon: the robot link, the run loop, the coverage feed, the control socket, the run
// records and systemd's notifications, wired together (daemon/service/THREADING.md).
//
// Events on the socket (each with a daemon-wide `seq`, increasing by one per event; a gap seen
// by a client is an event it was not sent):
//   metrics {seq, run, t_s, C, D_a, D_m, E, A_t, A_o, A_r, pose {x_m, y_m, theta_deg}, state}
//   run     {seq, run, state: "started" | "finished" | "stopped" | "failed", reason}
//   link    {seq, link: "serial" | "camera", state: "up" | "down", message}; a serial "up"
//           with reset: true when the robot was found to have rebooted mid-link
//   error   {seq, what: "records", run (or null), path, message}: a run record could not be
//           created (the start is refused) or written (the run goes on; that file stops, and
//           the summary lists it under records_error). Sent to subscribers of "run".
// C, E and the areas are null without a camera; C_stale is true while the camera is down and
// C is the last value it gave. A run paused by a lost serial link publishes one metrics event
// with state "paused" (and a reason); cycles after the reconnect publish "running" again.
// Metrics are published about every metrics_period of wall time and once more when a run ends
// (its final state); a subscriber's interval_ms (default 0) is the least time between two
// metrics events it is sent.
//
// Thread-bound: constructed, started and shut down on the io_context's thread.

#include <boost/asio/io_context.hpp>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include "config/config.hpp"
#include "config/world.hpp"
#include "daemon/robot_device.hpp"
#include "daemon/service/control_server.hpp"
#include "daemon/service/coverage_feed.hpp"
#include "daemon/service/http_server.hpp"
#include "daemon/service/notify.hpp"
#include "daemon/service/prometheus.hpp"
#include "daemon/service/records.hpp"
#include "daemon/service/run_loop.hpp"

namespace coverd::daemon {

struct ServiceOptions {
  config::Config config;
  config::World world;  // the replay world; its start pose starts every run
  std::chrono::milliseconds metrics_period{100};  // wall time between metrics events
  // Lockstep only: at most this many seconds of robot time per wall second (0: no limit), so
  // that a rendered camera keeps up (coverd demo).
  double lockstep_max_speedup = 0.0;
  // In-process watchers (coverd demo): every event as it is published ("metrics", "run",
  // "link"), then "record" {run, dir, map (path or null)} once a run's record is complete.
  std::function<void(const std::string& method, const nlohmann::json& params)> observer;
};

// The driver's counters as status and summary.json show them ("link").
nlohmann::json link_stats_json(const khepera::DriverStats& stats);

class Service final : public RequestHandler {
 public:
  Service(asio::io_context& io, ServiceOptions options, std::unique_ptr<CoverageFeed> feed);
  ~Service() override;
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Opens the robot (starting the built-in emulator in replay mode), marks interrupted records,
  // takes the socket from systemd or binds it, and tells systemd READY. Throws
  // std::runtime_error with a message for a person.
  void start();
  // Ends a run (stopped, robot commanded D,0,0, summary written), closes the socket; `done`
  // follows. Safe to call twice.
  void shutdown(std::function<void()> done);
  // After the io_context has stopped (shutdown's `done`): lets the cancelled socket and timer
  // operations complete, the run loop's too (a command it still waits on is cut short; the robot
  // was told to stop first), so that none outlives the service.
  void settle_after_stop();

  void on_request(const PeerCredentials& peer, const rpc::Request& request,
                  const Responder& respond) override;

  // The `start` method without the peer check (coverd demo): the run's id, or the error a
  // client would get.
  std::optional<rpc::Error> start_run(const std::string& name, std::string& id);
  bool serial_up() const { return serial_up_; }
  const std::string& control_socket() const { return options_.config.control_socket; }
  // The page's address ("" without http.listen) and the token that lets it start and stop.
  std::string http_url() const { return http_ ? http_->url() : std::string(); }
  std::string http_token() const { return http_ ? http_->token() : std::string(); }

 private:
  struct ActiveRun {
    std::string id;
    std::string name;
    RunFiles files;
    std::string started_at;
    bool started = false;  // the loop reset the counters
    std::optional<CycleSample> last;
    nlohmann::json last_metrics;
    std::chrono::steady_clock::time_point last_publish{};
    std::vector<Responder> stop_waiters;
    // One {file, path, message, t_s} per record file that failed; it is written no further.
    nlohmann::json records_errors = nlohmann::json::array();
    // Run time the camera was down (frames missed, so C undercounts): the stretches ended, and
    // when the open one began.
    double camera_down_s = 0.0;
    std::optional<double> camera_down_since_s;
    khepera::DriverStats link_at_start;  // the driver's totals when the run began
  };

  // A run that has ended and waits for its map.png, which the camera thread writes, before
  // its summary is written and its end announced: a record that says it is complete is.
  struct EndingRun {  // in ending_, by run id
    std::filesystem::path dir;
    nlohmann::json summary;
    nlohmann::json result;  // the stop reply; its state and reason go in the run event
    bool failed = false;
    std::vector<Responder> stop_waiters;
  };
  // The second half of a run's end, once its map is written or has failed (`map_problem`).
  void complete_run_end(const std::string& id, const std::optional<std::string>& map_problem,
                        const std::optional<CoverageAreas>& final_areas = std::nullopt);
  // C, D_a, D_m, E and the areas (null without them) into `m`.
  void put_figures(nlohmann::json& m, double d_a_m,
                   const std::optional<CoverageAreas>& areas) const;

  void method_status(const Responder& respond);
  void method_start(const PeerCredentials& peer, const rpc::Request& request,
                    const Responder& respond);
  void method_stop(const PeerCredentials& peer, const Responder& respond);
  void method_map(const rpc::Request& request, const Responder& respond);
  void method_reference(const PeerCredentials& peer, const Responder& respond);
  void method_runs(const rpc::Request& request, const Responder& respond);
  void method_graph(const Responder& respond);
  void method_dashboard(const PeerCredentials& peer, const Responder& respond);
  void start_http();
  // status's "http": the page's address and the listener's clients (null when off).
  nlohmann::json http_json() const;
  // GET /metrics: the Prometheus text.
  std::string metrics_text() const;

  void on_run_started();
  void on_cycle(const CycleSample& sample);
  void on_run_end(const RunEnd& end);
  void on_serial(khepera::LinkState state, const std::string& message);
  void on_camera(bool up, const std::string& message);
  void on_robot_reset(const std::string& message);
  void on_run_paused(const std::string& reason);
  void on_run_resumed(double paused_s);
  nlohmann::json metrics_params(const CycleSample& sample, const std::string& state);
  void publish(Topic topic, const char* method, nlohmann::json params);
  void record(ActiveRun& run, JsonLines& lines, const nlohmann::json& value, const char* file);
  // The `error` event {what: "records", run, path, message} and the log line.
  void records_error(const nlohmann::json& run, const std::string& path,
                     const std::string& message);
  void update_status();
  // A start asked for while the link's first connection attempt is still going waits for it,
  // up to kFirstConnectWait: a client started with the daemon has nothing to retry on.
  void start_or_wait(const PeerCredentials& peer, const std::string& name,
                     const Responder& respond);
  bool first_connect_pending() const;
  void poll_first_connect();
  void answer_waiting_starts();
  // Starts a run now and answers `respond` (the run's id, or why not).
  void answer_start(const PeerCredentials& peer, const std::string& name, const Responder& respond);
  static constexpr std::chrono::milliseconds kFirstConnectWait{3000};
  void watchdog_tick();
  void finish_shutdown();
  std::string state_name() const;

  asio::io_context& io_;
  ServiceOptions options_;
  std::unique_ptr<CoverageFeed> feed_;
  Notifier notifier_;
  RunRecords records_;
  std::unique_ptr<RobotDevice> device_;
  std::unique_ptr<khepera::Driver> driver_;
  std::unique_ptr<RunLoop> loop_;
  std::unique_ptr<ControlServer> server_;
  std::unique_ptr<HttpServer> http_;  // http.listen
  asio::steady_timer watchdog_timer_;
  asio::steady_timer status_timer_;
  asio::steady_timer shutdown_timer_;
  asio::steady_timer first_connect_timer_;
  struct WaitingStart {
    PeerCredentials peer;
    std::string name;
    Responder respond;
  };
  std::vector<WaitingStart> waiting_starts_;
  std::chrono::steady_clock::time_point first_connect_deadline_;
  std::optional<ActiveRun> run_;
  std::map<std::string, EndingRun> ending_;
  std::optional<CoverageAreas> areas_;
  double floor_area_m2_ = 0.0;  // for D_m without a camera: the world's free floor
  double arena_area_m2_ = 0.0;  // what the camera's map spans: the world in replay mode
  double arena_width_m_ = 0.0, arena_height_m_ = 0.0;
  // For /metrics: every control cycle's wall time, and runs by how they ended, since start.
  Histogram cycle_durations_{{0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.25, 1.0}};
  std::uint64_t cycles_total_ = 0;
  std::map<std::string, std::uint64_t> runs_ended_;
  nlohmann::json last_metrics_;  // the last metrics event of the last run
  std::uint64_t seq_ = 0;
  std::uint64_t last_progress_ = 0;
  bool serial_up_ = false;
  std::string serial_message_ = "connecting";
  bool camera_up_ = false;
  std::string camera_message_;
  std::optional<gid_t> control_group_;
  std::string last_status_;
  bool shutting_down_ = false;
  bool shut_down_ = false;
  std::function<void()> on_shutdown_;
};

}  // namespace coverd::daemon
