#pragma once
// The control socket's server: a Unix stream acceptor (bound here, or handed over by systemd),
// up to `max_clients` sessions, each with the hello notification on connect, newline-framed
// requests of at most 64 KiB, an idle timeout until the first request, and a bounded queue of
// lines to send. Subscriptions are kept here: publish() hands an event to every subscribed
// session without ever waiting for one; a full queue drops its oldest metrics event (counted),
// and a client whose queue is full of lines that must not be dropped is disconnected.
//
// Thread-bound: every function on the io_context's thread, handlers called there too.

#include <boost/asio/local/stream_protocol.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <list>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>

#include "daemon/service/json_rpc.hpp"
#include "daemon/service/peer_access.hpp"
#include "khepera/asio.hpp"

namespace coverd::daemon {

enum class Topic : unsigned { metrics = 1, run = 2, link = 4 };

class Session;

// Answers one request, once. Copies share the answer: only the first call sends anything.
// Answering after the client went away is harmless.
class Responder {
 public:
  // Where an in-process caller (the HTTP server) takes the answer: exactly one of the two
  // pointers is set.
  using Sink = std::function<void(const nlohmann::json* result, const rpc::Error* error)>;

  Responder(std::weak_ptr<Session> session, nlohmann::json id, bool notification);
  explicit Responder(Sink sink);
  void result(const nlohmann::json& result) const;
  void error(const rpc::Error& error) const;

 private:
  struct State {
    Sink sink;
    bool answered = false;
  };
  std::shared_ptr<State> state_;
};

class RequestHandler {
 public:
  virtual ~RequestHandler() = default;
  // Every method but subscribe and unsubscribe, unknown ones included.
  virtual void on_request(const PeerCredentials& peer, const rpc::Request& request,
                          const Responder& respond) = 0;
};

struct ControlServerOptions {
  std::size_t max_clients = 64;   // control.max_clients
  std::size_t queue_lines = 256;  // lines waiting to be sent to one client
  // A client whose queue has stayed full this long without one line written is not reading at
  // all and is disconnected (a slow one only loses its oldest metrics). 0 = never.
  std::chrono::milliseconds stuck_after{10000};
  nlohmann::json hello;                           // params of the hello notification
  std::chrono::milliseconds default_interval{0};  // least time between metrics events
  // A client that has not sent one complete, valid request this long after connecting is told
  // so and closed (control.idle_timeout_ms; 0 = never). Afterwards it may stay silent.
  std::chrono::milliseconds idle_timeout{0};
};

struct ControlServerStats {
  std::size_t clients = 0;
  std::uint64_t accepted = 0;
  std::uint64_t refused = 0;       // over the client cap
  std::uint64_t dropped = 0;       // metrics events dropped from full queues
  std::uint64_t disconnected = 0;  // clients dropped because their queue stayed full
  std::uint64_t idle_closed = 0;   // clients closed for sending no request in time
};

class ControlServer {
 public:
  ControlServer(asio::any_io_executor ex, RequestHandler& handler, ControlServerOptions options);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // Binds `path` (a stale socket file is replaced; a live one is an error), mode 0660, group
  // `group` when given. Throws std::system_error with a message naming the path. Returns a
  // warning for the log when the group could not be set ("" otherwise).
  std::string listen(const std::string& path, std::optional<gid_t> group);
  // Adopts a listening socket handed over by systemd.
  void adopt(int fd);
  // The listening socket's path ("" when unknown, e.g. an abstract socket).
  std::string local_path() const;
  // Accepting starts here; call after listen() or adopt().
  void start();
  // Closes the acceptor and every session; removes the socket file bound by listen().
  void stop();

  void publish(Topic topic, std::string_view method, const nlohmann::json& params);
  ControlServerStats stats() const;

 private:
  friend class Session;
  asio::awaitable<void> accept_loop();
  void dispatch(const std::shared_ptr<Session>& session, const rpc::Request& request);
  void forget(Session* session);

  asio::any_io_executor ex_;
  RequestHandler& handler_;
  ControlServerOptions options_;
  asio::local::stream_protocol::acceptor acceptor_;
  std::string bound_path_;
  std::list<std::shared_ptr<Session>> sessions_;
  ControlServerStats stats_;
  bool stopped_ = false;
};

}  // namespace coverd::daemon
