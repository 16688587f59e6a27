#pragma once
// The optional HTTP listener (http.listen): the live page for people and /metrics for
// Prometheus, served by the daemon itself over TCP, bound to loopback unless configured
// otherwise. Every answer comes from the same RequestHandler as the control socket's, so the
// page sees what coverctl sees:
//   GET  /             the dashboard (one self-contained page, daemon/service/dashboard/)
//   GET  /events       Server-Sent Events: `status` first (the status result), then every
//                      metrics, run, link and error event with its seq as the SSE id
//   GET  /map.png      the current false-colour coverage map (503 without a camera)
//   GET  /metrics      Prometheus text format
//   GET  /api/status   the status result; /api/graph the planner's graph (method `graph`)
//   GET  /api/session  {"control": true} when the Authorization: Bearer token is right
//   POST /api/start, /api/stop   the start and stop methods, for the token's holder only
// The token stands for an allowed user of the control socket: requests that show it are made
// as the daemon's own user; without it the page is read-only. An event stream is a bounded
// queue (OutboundQueue: metrics dropped first, a stuck client disconnected); nothing here ever
// waits for a client, so the control loop never does either.
//
// Thread-bound: every function on the io_context's thread, handlers called there too.

#include <boost/asio/ip/tcp.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "daemon/service/control_server.hpp"
#include "khepera/asio.hpp"

namespace coverd::daemon {

struct HttpServerOptions {
  std::string listen;  // "HOST:PORT" (config::HttpConfig::listen)
  std::string token;   // never empty here: the caller makes one up when none is configured
  std::size_t max_clients = 32;    // connections at once, event streams included
  std::size_t queue_events = 256;  // events waiting to be sent to one stream
  std::chrono::milliseconds stuck_after{10000};
  std::chrono::milliseconds keepalive{15000};        // a comment line on a quiet stream
  std::chrono::milliseconds request_timeout{10000};  // a whole request must arrive in this
  std::string page;                                  // the dashboard; empty: the built-in one
};

struct HttpServerStats {
  std::size_t clients = 0;  // connections open, streams included
  std::size_t streams = 0;  // of which event streams
  std::uint64_t requests = 0;
  std::uint64_t refused = 0;       // over the connection cap
  std::uint64_t dropped = 0;       // metrics events dropped from full stream queues
  std::uint64_t disconnected = 0;  // streams dropped because their queue stayed full
};

// The built-in dashboard page (generated from daemon/service/dashboard/index.html).
std::string_view dashboard_page();

class HttpConnection;
class EventStream;

class HttpServer {
 public:
  // /metrics's body, asked for at each scrape.
  using MetricsText = std::function<std::string()>;

  HttpServer(asio::any_io_executor ex, RequestHandler& handler, MetricsText metrics,
             HttpServerOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds options.listen. Throws std::system_error with a message naming http.listen.
  void listen();
  // Accepting starts here; call after listen().
  void start();
  // Closes the acceptor, every connection and stream.
  void stop();

  // Hands an event to every stream ("metrics", "run", "link", "error"; params with seq).
  void publish(std::string_view method, const nlohmann::json& params);
  HttpServerStats stats() const;
  // "http://127.0.0.1:PORT/" once bound (the real port when 0 was asked for).
  std::string url() const;
  const std::string& token() const { return options_.token; }

 private:
  friend class HttpConnection;
  friend class EventStream;
  asio::awaitable<void> accept_loop();
  void forget(HttpConnection* connection);
  void forget(EventStream* stream);

  asio::any_io_executor ex_;
  RequestHandler& handler_;
  MetricsText metrics_;
  HttpServerOptions options_;
  asio::ip::tcp::acceptor acceptor_;
  std::list<std::shared_ptr<HttpConnection>> connections_;
  std::list<std::shared_ptr<EventStream>> streams_;
  HttpServerStats stats_;
  bool stopped_ = false;
  // Bound to a loopback address: requests must name a loopback host too (DNS rebinding).
  bool loopback_ = false;
};

// A fresh random token for http.token "" (32 hex digits from getrandom).
std::string random_token();

}  // namespace coverd::daemon
