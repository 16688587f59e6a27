#include "daemon/service/control_server.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>
#include <cstring>
#include <deque>
#include <filesystem>
#include <optional>
#include <vector>

#include "daemon/service/outbound_queue.hpp"

namespace coverd::daemon {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
using stream = asio::local::stream_protocol;

// One client connection. Lives while its read loop or a write is pending, or the server lists
// it. Thread-bound like the server.
class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(ControlServer& server, stream::socket socket, PeerCredentials peer, std::size_t limit,
          std::chrono::milliseconds stuck_after)
      : server_(&server),
        socket_(std::move(socket)),
        peer_(std::move(peer)),
        queue_(limit, stuck_after) {}

  void begin(const std::string& hello, std::chrono::milliseconds idle_timeout) {
    send(std::make_shared<const std::string>(hello), false);
    if (idle_timeout.count() > 0) arm_idle_timer(idle_timeout);
    // The loop's frame holds the session from here: taken inside the coroutine, which starts
    // later, the reference could come after the session was gone (TSan: a hello whose write
    // failed closed and freed it first).
    asio::co_spawn(socket_.get_executor(), read_loop(shared_from_this()), asio::detached);
  }

  // Queues a line. A full queue drops its oldest metrics event; with none to drop, or with
  // the queue full for stuck_after without one line written, the client is not reading at all
  // and is disconnected.
  void send(std::shared_ptr<const std::string> line, bool droppable) {
    if (closed_ || closing_) return;
    const auto pushed = queue_.push(std::move(line), droppable, writing_);
    if (pushed == OutboundQueue::Push::overflow) {
      if (server_) ++server_->stats_.disconnected;
      asio::post(socket_.get_executor(), [self = shared_from_this()] { self->close(); });
      closing_ = true;
      return;
    }
    if (pushed == OutboundQueue::Push::dropped_one && server_)
      server_->stats_.dropped += queue_.dropped_by_last_push();
    if (!writing_) write_next();
  }

  // Sends what is queued, then closes.
  void close_after_flush() {
    closing_ = true;
    if (!writing_) close();
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    idle_timer_.cancel();
    hangup_timer_.cancel();
    boost::system::error_code ignored;
    socket_.shutdown(stream::socket::shutdown_both, ignored);
    socket_.close(ignored);
    queue_.clear();
    if (server_) {
      ControlServer* server = server_;
      server_ = nullptr;
      server->forget(this);
    }
  }

  // The client has sent all it will (a shutdown of its side, as `socat` does at the end of its
  // input): the session ends once every request it made is done with and the answers are
  // written, and not while it is subscribed (the events are what it is waiting for).
  void request_done() {
    if (unanswered_ > 0) --unanswered_;
    if (peer_done_ && unanswered_ == 0 && topics == 0) close_after_flush();
  }

  void detach() { server_ = nullptr; }
  const PeerCredentials& peer() const { return peer_; }
  bool closed() const { return closed_; }

  unsigned topics = 0;
  std::chrono::milliseconds interval{0};
  Clock::time_point last_metrics{};

 private:
  asio::awaitable<void> read_loop([[maybe_unused]] std::shared_ptr<Session> self) {
    std::array<char, 8192> buffer;
    boost::system::error_code ec;
    while (!closed_ && !closing_) {
      const std::size_t n = co_await socket_.async_read_some(
          asio::buffer(buffer), asio::redirect_error(asio::use_awaitable, ec));
      if (ec) break;
      pending_.append(buffer.data(), n);
      std::size_t begin = 0;
      for (std::size_t nl; !closing_ && (nl = pending_.find('\n', begin)) != std::string::npos;) {
        handle_line(std::string_view(pending_).substr(begin, nl - begin));
        begin = nl + 1;
      }
      pending_.erase(0, begin);
      if (!closing_ && pending_.size() > rpc::kMaxLineBytes + 1) reject_long_line();
    }
    if (closing_ || closed_) co_return;
    if (ec == asio::error::eof) {  // the client's side is shut: answer what it asked, then close
      peer_done_ = true;
      if (unanswered_ == 0 && topics == 0) {
        close_after_flush();
      } else if (topics != 0) {
        watch_hangup();
      }
      co_return;
    }
    close();
  }

  // A subscriber's end of input is either a shut sending side (`socat` at the end of what it
  // sends: it still reads the events) or the client gone (a `coverctl tail` stopped), which
  // reads the same. Gone, its socket is hung up: checked now and every second, so a gone
  // subscriber does not hold its client slot until the next event's write fails (an idle
  // daemon writes none, and the slots could all be held by clients long gone).
  void watch_hangup() {
    if (closed_ || closing_) return;
    pollfd p{socket_.native_handle(), POLLOUT, 0};
    if (::poll(&p, 1, 0) > 0 && (p.revents & (POLLHUP | POLLERR)) != 0) {
      close();
      return;
    }
    hangup_timer_.expires_after(std::chrono::seconds(1));
    hangup_timer_.async_wait([weak = weak_from_this()](const boost::system::error_code& ec) {
      const auto self = weak.lock();
      if (!ec && self) self->watch_hangup();
    });
  }

  void handle_line(std::string_view line) {
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) return;
    if (line.size() > rpc::kMaxLineBytes) {  // the same limit with or without a CR
      reject_long_line();
      return;
    }
    rpc::Parsed parsed = rpc::parse_request(line);
    if (parsed.error) {
      if (!parsed.notification)
        send(std::make_shared<const std::string>(rpc::error_line(parsed.id, *parsed.error)), false);
      return;
    }
    idle_timer_.cancel();  // a real client: from now on it may stay silent (a subscriber)
    if (!parsed.request->notification) ++unanswered_;  // until its Responder is let go
    if (server_) server_->dispatch(shared_from_this(), *parsed.request);
  }

  // Connections that never make a request would hold client slots for ever; the timer is
  // cancelled by the first valid request or by close(). The handler holds no strong reference,
  // so a closed session is not kept alive until the timer fires.
  void arm_idle_timer(std::chrono::milliseconds timeout) {
    idle_timer_.expires_after(timeout);
    idle_timer_.async_wait([weak = weak_from_this(), timeout](const boost::system::error_code& ec) {
      const auto self = weak.lock();
      if (ec || !self || self->closed_ || self->closing_) return;
      if (self->server_) ++self->server_->stats_.idle_closed;
      const auto error =
          rpc::make_error(rpc::Code::invalid_request, "idle_timeout",
                          "no request within " + std::to_string(timeout.count()) + " ms; closing");
      self->send(std::make_shared<const std::string>(rpc::error_line(nullptr, error)), false);
      self->pending_.clear();
      self->close_after_flush();
    });
  }

  void reject_long_line() {
    const auto error = rpc::make_error(rpc::Code::invalid_request, "line_too_long",
                                       "a request line may hold at most 65536 bytes; closing");
    send(std::make_shared<const std::string>(rpc::error_line(nullptr, error)), false);
    pending_.clear();
    close_after_flush();
  }

  void write_next() {
    if (queue_.empty()) {
      writing_ = false;
      if (closing_) close();
      return;
    }
    writing_ = true;
    auto line = queue_.front();
    asio::async_write(
        socket_, asio::buffer(*line),
        [self = shared_from_this(), line](const boost::system::error_code& ec, std::size_t) {
          if (self->closed_) return;
          if (ec) {
            self->close();
            return;
          }
          self->queue_.pop_written();
          self->write_next();
        });
  }

  ControlServer* server_;
  stream::socket socket_;
  asio::steady_timer idle_timer_{socket_.get_executor()};
  asio::steady_timer hangup_timer_{socket_.get_executor()};  // watch_hangup()
  PeerCredentials peer_;
  OutboundQueue queue_;
  std::string pending_;
  bool writing_ = false;
  bool closing_ = false;
  bool closed_ = false;
  int unanswered_ = 0;      // requests dispatched whose Responder is still held
  bool peer_done_ = false;  // the client shut its side of the connection
};

namespace {
// Held by a request's Responder: tells the session once the request is done with, answered or
// (never expected) dropped unanswered, so a session whose client has shut its side may close.
struct RequestDone {
  explicit RequestDone(std::weak_ptr<Session> s) : session(std::move(s)) {}
  RequestDone(const RequestDone&) = delete;  // one per request: its end is told once
  RequestDone& operator=(const RequestDone&) = delete;
  ~RequestDone() {
    if (auto s = session.lock()) s->request_done();
  }
  std::weak_ptr<Session> session;
};
}  // namespace

Responder::Responder(std::weak_ptr<Session> session, json id, bool notification)
    : Responder([done = notification ? nullptr : std::make_shared<RequestDone>(session), session,
                 id = std::move(id), notification](const json* result, const rpc::Error* error) {
        if (notification) return;
        if (auto s = session.lock())
          s->send(std::make_shared<const std::string>(result ? rpc::result_line(id, *result)
                                                             : rpc::error_line(id, *error)),
                  false);
      }) {}

Responder::Responder(Sink sink) : state_(std::make_shared<State>(State{std::move(sink)})) {}

void Responder::result(const json& result) const {
  if (state_->answered) return;
  state_->answered = true;
  state_->sink(&result, nullptr);
}

void Responder::error(const rpc::Error& error) const {
  if (state_->answered) return;
  state_->answered = true;
  state_->sink(nullptr, &error);
}

ControlServer::ControlServer(asio::any_io_executor ex, RequestHandler& handler,
                             ControlServerOptions options)
    : ex_(std::move(ex)), handler_(handler), options_(std::move(options)), acceptor_(ex_) {}

ControlServer::~ControlServer() {
  stop();
}

std::string ControlServer::listen(const std::string& path, std::optional<gid_t> group) {
  namespace fs = std::filesystem;
  auto fail = [&](int err, const std::string& what) {
    throw std::system_error(err, std::system_category(), "control socket " + path + ": " + what);
  };
  const fs::path parent = fs::path(path).parent_path();
  std::error_code fec;
  if (!parent.empty()) {
    // Under a permissive umask (000) a folder made here would be world-writable, and anyone
    // could put their own socket in the daemon's place.
    const mode_t dir_mask = ::umask(0022);
    fs::create_directories(parent, fec);
    ::umask(dir_mask);
  }
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) fail(EEXIST, "exists and is not a socket");
    stream::socket probe(ex_);
    boost::system::error_code ec;
    probe.connect(stream::endpoint(path), ec);
    if (!ec) fail(EADDRINUSE, "another daemon is listening there");
    ::unlink(path.c_str());
  }
  boost::system::error_code ec;
  acceptor_.open(stream(), ec);
  if (ec) fail(ec.value(), "cannot create a socket");
  const mode_t old_mask = ::umask(0117);  // the socket appears as 0660, never wider
  acceptor_.bind(stream::endpoint(path), ec);
  ::umask(old_mask);
  if (ec) fail(ec.value(), "cannot bind");
  bound_path_ = path;
  if (::chmod(path.c_str(), 0660) != 0) fail(errno, "cannot set mode 0660");
  std::string warning;
  if (group && ::chown(path.c_str(), static_cast<uid_t>(-1), *group) != 0)
    warning = "control socket " + path + ": cannot give it to group " + std::to_string(*group) +
              ": " + std::strerror(errno) + "; only root and the daemon's user may control runs";
  acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) fail(ec.value(), "cannot listen");
  return warning;
}

std::string ControlServer::local_path() const {
  boost::system::error_code ec;
  const auto endpoint = acceptor_.local_endpoint(ec);
  if (ec) return {};
  const std::string path = endpoint.path();
  return !path.empty() && path[0] == '/' ? path : std::string();
}

void ControlServer::adopt(int fd) {
  // Only a listening Unix stream socket: a mis-edited coverd.socket (ListenStream=8000) would
  // hand over a TCP listener, and the control socket would be served on the network.
  int domain = 0, type = 0, listening = 0;
  socklen_t len = sizeof domain;
  const bool is_unix =
      ::getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &domain, &len) == 0 && domain == AF_UNIX;
  len = sizeof type;
  const bool is_stream =
      ::getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &len) == 0 && type == SOCK_STREAM;
  len = sizeof listening;
  const bool is_listening =
      ::getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &len) == 0 && listening == 1;
  if (!is_unix || !is_stream || !is_listening) {
    ::close(fd);
    throw std::runtime_error(
        "the socket handed over by systemd is not a listening Unix stream socket (coverd.socket "
        "must say ListenStream=/run/coverd/control.sock)");
  }
  boost::system::error_code ec;
  acceptor_.assign(stream(), fd, ec);
  if (ec)
    throw std::system_error(ec.value(), std::system_category(),
                            "cannot use the socket handed over by systemd");
}

void ControlServer::start() {
  asio::co_spawn(ex_, accept_loop(), rethrow_failure);
}

void ControlServer::stop() {
  if (stopped_) return;
  stopped_ = true;
  boost::system::error_code ignored;
  acceptor_.close(ignored);
  if (!bound_path_.empty()) ::unlink(bound_path_.c_str());
  auto sessions = std::move(sessions_);
  sessions_.clear();
  for (auto& s : sessions) {
    s->detach();
    s->close();
  }
  stats_.clients = 0;
}

asio::awaitable<void> ControlServer::accept_loop() {
  const std::string hello = rpc::notification_line("hello", options_.hello);
  asio::steady_timer pause(ex_);
  while (!stopped_) {
    boost::system::error_code ec;
    stream::socket socket =
        co_await acceptor_.async_accept(asio::redirect_error(asio::use_awaitable, ec));
    if (stopped_) break;
    if (ec) {
      if (ec == asio::error::operation_aborted) break;
      // Out of descriptors or memory: wait a little instead of spinning.
      pause.expires_after(std::chrono::milliseconds(100));
      co_await pause.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      continue;
    }
    ++stats_.accepted;
    if (sessions_.size() >= options_.max_clients) {
      ++stats_.refused;
      const std::string line = rpc::error_line(
          nullptr, rpc::make_error(rpc::Code::internal_error, "too_many_clients",
                                   "too many clients (at most " +
                                       std::to_string(options_.max_clients) + "); closing"));
      ::send(socket.native_handle(), line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      socket.close(ec);
      continue;
    }
    PeerCredentials peer = peer_credentials(socket.native_handle());
    auto session = std::make_shared<Session>(*this, std::move(socket), std::move(peer),
                                             options_.queue_lines, options_.stuck_after);
    session->interval = options_.default_interval;
    sessions_.push_back(session);
    stats_.clients = sessions_.size();
    session->begin(hello, options_.idle_timeout);
  }
}

void ControlServer::forget(Session* session) {
  sessions_.remove_if([session](const std::shared_ptr<Session>& s) { return s.get() == session; });
  stats_.clients = sessions_.size();
}

namespace {

std::optional<Topic> topic_named(const json& name) {
  if (name == "metrics") return Topic::metrics;
  if (name == "run") return Topic::run;
  if (name == "link") return Topic::link;
  return std::nullopt;
}

json topic_names(unsigned topics) {
  json names = json::array();
  for (auto [t, name] : {std::pair{Topic::metrics, "metrics"}, std::pair{Topic::run, "run"},
                         std::pair{Topic::link, "link"}})
    if (topics & static_cast<unsigned>(t)) names.push_back(name);
  return names;
}

// The topics named in params (all of them when absent), or an error message.
std::optional<std::string> read_topics(const json& params, unsigned& topics) {
  topics = 7;
  const auto it = params.find("topics");
  if (it == params.end()) return std::nullopt;
  if (!it->is_array()) return "\"topics\" must be an array of \"metrics\", \"run\", \"link\"";
  topics = 0;
  for (const auto& name : *it) {
    const auto t = topic_named(name);
    if (!t) return "unknown topic " + rpc::dump(name) + "; topics are metrics, run and link";
    topics |= static_cast<unsigned>(*t);
  }
  return std::nullopt;
}

}  // namespace

void ControlServer::dispatch(const std::shared_ptr<Session>& session, const rpc::Request& request) {
  const Responder respond(session, request.id, request.notification);
  if (request.method == "subscribe") {
    unsigned topics = 0;
    if (auto why = read_topics(request.params, topics)) {
      respond.error(rpc::make_error(rpc::Code::invalid_params, *why));
      return;
    }
    auto interval = options_.default_interval;
    if (const auto it = request.params.find("interval_ms"); it != request.params.end()) {
      if (!it->is_number_integer() || *it < 0 || *it > 3600000) {
        respond.error(rpc::make_error(rpc::Code::invalid_params,
                                      "\"interval_ms\" must be an integer within 0..3600000"));
        return;
      }
      interval = std::chrono::milliseconds(it->get<std::int64_t>());
    }
    session->topics = topics;
    session->interval = interval;
    respond.result({{"topics", topic_names(topics)}, {"interval_ms", interval.count()}});
  } else if (request.method == "unsubscribe") {
    unsigned topics = 0;
    if (auto why = read_topics(request.params, topics)) {
      respond.error(rpc::make_error(rpc::Code::invalid_params, *why));
      return;
    }
    session->topics &= ~topics;
    respond.result({{"topics", topic_names(session->topics)}});
  } else {
    handler_.on_request(session->peer(), request, respond);
  }
}

void ControlServer::publish(Topic topic, std::string_view method, const json& params) {
  if (sessions_.empty()) return;
  const auto line = std::make_shared<const std::string>(rpc::notification_line(method, params));
  const auto now = Clock::now();
  const auto sessions = sessions_;  // a send may end a session
  for (const auto& s : sessions) {
    if (!(s->topics & static_cast<unsigned>(topic))) continue;
    const bool metrics = topic == Topic::metrics;
    if (metrics && s->interval.count() > 0) {
      if (now - s->last_metrics < s->interval) continue;
      s->last_metrics = now;
    }
    s->send(line, metrics);
  }
}

ControlServerStats ControlServer::stats() const {
  return stats_;
}

}  // namespace coverd::daemon
