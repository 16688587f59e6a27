#include "daemon/service/http_server.hpp"

#include <sys/random.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <cstdio>
#include <system_error>

#include "daemon/service/base64.hpp"
#include "daemon/service/outbound_queue.hpp"

namespace coverd::daemon {

namespace beast = boost::beast;
namespace http = beast::http;
using nlohmann::json;
using tcp = asio::ip::tcp;

namespace {

constexpr std::size_t kHeaderLimit = 8 * 1024;
constexpr std::size_t kBodyLimit = 16 * 1024;
constexpr std::chrono::seconds kAnswerTimeout{30};

std::string_view view(beast::string_view s) {
  return {s.data(), s.size()};
}

// HOST:PORT as config::HttpConfig checked it: an IPv4 address, [an IPv6 one] or localhost.
tcp::endpoint parse_listen(const std::string& listen) {
  const auto colon = listen.rfind(':');
  std::string host = listen.substr(0, colon);
  const auto port = static_cast<unsigned short>(std::stoi(listen.substr(colon + 1)));
  if (host == "localhost") host = "127.0.0.1";
  if (host.size() > 2 && host.front() == '[') host = host.substr(1, host.size() - 2);
  return {asio::ip::make_address(host), port};
}

http::status status_for(rpc::Code code) {
  switch (code) {
    case rpc::Code::not_allowed:
      return http::status::forbidden;
    case rpc::Code::run_active:
    case rpc::Code::no_run:
      return http::status::conflict;
    case rpc::Code::parse_error:
    case rpc::Code::invalid_request:
    case rpc::Code::invalid_params:
      return http::status::bad_request;
    case rpc::Code::method_not_found:
      return http::status::not_found;
    case rpc::Code::device_unavailable:
      return http::status::service_unavailable;
    case rpc::Code::internal_error:
      break;
  }
  return http::status::internal_server_error;
}

json error_body(const rpc::Error& e) {
  return {
      {"error", {{"code", static_cast<int>(e.code)}, {"class", e.cls}, {"message", e.message}}}};
}

// The token compared in time that does not depend on where the first difference is.
bool same_token(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

std::string sse_frame(std::string_view event, const json& data, const json& id) {
  std::string frame;
  if (id.is_number()) frame.append("id: ").append(std::to_string(id.get<std::uint64_t>()) + "\n");
  frame.append("event: ").append(event).append("\ndata: ");
  frame.append(rpc::dump(data)).append("\n\n");
  return frame;
}

// What a request's path names; the methods each takes are in HttpConnection::handle.
enum class Route { none, page, events, map, metrics, status, graph, session, start, stop };

Route route_of(std::string_view path) {
  static constexpr std::pair<std::string_view, Route> kRoutes[] = {
      {"/", Route::page},           {"/index.html", Route::page},
      {"/events", Route::events},   {"/map.png", Route::map},
      {"/metrics", Route::metrics}, {"/api/status", Route::status},
      {"/api/graph", Route::graph}, {"/api/session", Route::session},
      {"/api/start", Route::start}, {"/api/stop", Route::stop},
  };
  for (const auto& [name, route] : kRoutes)
    if (name == path) return route;
  return Route::none;
}

struct Answer {
  bool done = false;
  json result;
  std::optional<rpc::Error> error;
};

}  // namespace

std::string random_token() {
  std::array<unsigned char, 16> bytes{};
  std::size_t got = 0;
  while (got < bytes.size()) {
    const ssize_t n = ::getrandom(bytes.data() + got, bytes.size() - got, 0);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::system_error(errno, std::system_category(), "getrandom for http.token");
    }
    got += static_cast<std::size_t>(n);
  }
  std::string hex;
  for (const unsigned char b : bytes) {
    char two[3];
    std::snprintf(two, sizeof two, "%02x", b);
    hex += two;
  }
  return hex;
}

// An event stream: the socket of a GET /events after its header, written from a bounded queue.
// Lives while the server lists it or a write or read is pending.
class EventStream : public std::enable_shared_from_this<EventStream> {
 public:
  EventStream(HttpServer& server, tcp::socket socket)
      : server_(&server),
        socket_(std::move(socket)),
        keepalive_(socket_.get_executor()),
        queue_(server.options_.queue_events, server.options_.stuck_after) {}

  void begin(std::string head) {
    send(std::make_shared<const std::string>(std::move(head)), false);
    arm_keepalive();
    watch_close();
  }

  void send(std::shared_ptr<const std::string> frame, bool droppable) {
    if (closed_ || closing_) return;
    const auto pushed = queue_.push(std::move(frame), droppable, writing_);
    if (pushed == OutboundQueue::Push::overflow) {
      if (server_) ++server_->stats_.disconnected;
      asio::post(socket_.get_executor(), [self = shared_from_this()] { self->close(); });
      closing_ = true;  // counted once; the close runs outside the publisher's loop
      return;
    }
    if (pushed == OutboundQueue::Push::dropped_one && server_)
      server_->stats_.dropped += queue_.dropped_by_last_push();
    if (!writing_) write_next();
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    keepalive_.cancel();
    boost::system::error_code ignored;
    socket_.shutdown(tcp::socket::shutdown_both, ignored);
    socket_.close(ignored);
    queue_.clear();
    if (HttpServer* server = std::exchange(server_, nullptr)) server->forget(this);
  }

  void detach() { server_ = nullptr; }

 private:
  void write_next() {
    if (queue_.empty() || closed_ || closing_) {
      writing_ = false;
      return;
    }
    writing_ = true;
    auto frame = queue_.front();
    asio::async_write(
        socket_, asio::buffer(*frame),
        [self = shared_from_this(), frame](const boost::system::error_code& ec, std::size_t) {
          if (self->closed_) return;
          if (ec) return self->close();
          self->queue_.pop_written();
          self->write_next();
        });
  }

  // A browser says nothing after its request; a read ends only when it goes away.
  void watch_close() {
    socket_.async_read_some(
        asio::buffer(sink_),
        [self = shared_from_this()](const boost::system::error_code& ec, std::size_t) {
          if (self->closed_) return;
          if (ec) return self->close();
          self->watch_close();
        });
  }

  void arm_keepalive() {
    if (!server_) return;
    keepalive_.expires_after(server_->options_.keepalive);
    keepalive_.async_wait([weak = weak_from_this()](const boost::system::error_code& ec) {
      const auto self = weak.lock();
      if (ec || !self || self->closed_) return;
      static const auto comment = std::make_shared<const std::string>(": keepalive\n\n");
      if (self->queue_.empty()) self->send(comment, true);
      self->arm_keepalive();
    });
  }

  HttpServer* server_;
  tcp::socket socket_;
  asio::steady_timer keepalive_;
  OutboundQueue queue_;
  std::array<char, 512> sink_{};
  bool writing_ = false;
  bool closing_ = false;
  bool closed_ = false;
};

// One HTTP/1.1 connection: requests one after another (keep-alive) until the client closes,
// a request is bad, or it asks for /events, which hands the socket to an EventStream.
class HttpConnection : public std::enable_shared_from_this<HttpConnection> {
 public:
  HttpConnection(HttpServer& server, tcp::socket socket)
      : server_(&server), stream_(std::move(socket)) {}

  void begin() { asio::co_spawn(stream_.get_executor(), run(), asio::detached); }

  void close() {
    if (closed_) return;
    closed_ = true;
    boost::system::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
    stream_.socket().close(ignored);
    if (HttpServer* server = std::exchange(server_, nullptr)) server->forget(this);
  }

  void detach() { server_ = nullptr; }

 private:
  using Request = http::request<http::string_body>;
  using Response = http::response<http::string_body>;

  asio::awaitable<void> run() {
    auto self = shared_from_this();
    beast::flat_buffer buffer;
    while (!closed_ && server_) {
      http::request_parser<http::string_body> parser;
      parser.header_limit(kHeaderLimit);
      parser.body_limit(kBodyLimit);
      boost::system::error_code ec;
      stream_.expires_after(server_->options_.request_timeout);
      co_await http::async_read(stream_, buffer, parser,
                                asio::redirect_error(asio::use_awaitable, ec));
      if (closed_ || !server_) break;
      if (ec == http::error::header_limit || ec == http::error::body_limit) {
        const bool header = ec == http::error::header_limit;
        Response res{header ? http::status::request_header_fields_too_large
                            : http::status::payload_too_large,
                     11};
        text(res, header ? "request header over 8 KiB\n" : "request body over 16 KiB\n");
        res.keep_alive(false);
        co_await send(res);
        break;
      }
      // A request that is not HTTP (a header line without a colon, a bad version...) is told so
      // before the connection closes; one closed or timed out gets nothing.
      if (ec && ec.category() == http::make_error_code(http::error::bad_version).category() &&
          ec != http::error::end_of_stream && ec != http::error::partial_message) {
        Response res{http::status::bad_request, 11};
        text(res, "not an HTTP/1.1 request: " + ec.message() + "\n");
        res.keep_alive(false);
        co_await send(res);
        break;
      }
      if (ec) break;  // closed or timed out
      ++server_->stats_.requests;
      Request req = parser.release();
      // Streams only for a request served (see refuse()), and while there is room for them;
      // handle() answers the others.
      const std::string refusal = refuse(req);
      if (route_of(route_path(req)) == Route::events && req.method() == http::verb::get &&
          refusal.empty() && server_->streams_.size() < max_streams()) {
        co_await open_stream();
        co_return;
      }
      Response res{http::status::ok, req.version()};
      co_await handle(req, refusal, res);
      if (closed_ || !server_) break;
      if (!co_await send(res) || !res.keep_alive()) break;
    }
    close();
  }

  // Why `req` is not served before any route ("" when it is). On a loopback listener a Host that
  // is not a loopback name is a page elsewhere that rebound its own name to 127.0.0.1, reading
  // what needs no token (the status, the map, the events).
  std::string refuse(const Request& req) const {
    if (!server_->loopback_) return {};
    std::string host(req[http::field::host]);
    if (host.starts_with('[')) {
      host = host.substr(1, host.find(']') == std::string::npos ? host.npos : host.find(']') - 1);
    } else if (const auto colon = host.rfind(':'); colon != std::string::npos) {
      host.resize(colon);
    }
    // Host names are case-insensitive (RFC 3986): LOCALHOST is localhost.
    std::transform(host.begin(), host.end(), host.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    boost::system::error_code ec;
    const auto address = asio::ip::make_address(host, ec);
    if (host == "localhost" || (!ec && address.is_loopback())) return {};
    return "Host '" + std::string(req[http::field::host]) +
           "' is not a loopback name; this daemon listens on loopback only\n";
  }

  // Event streams may take three quarters of the connections: never all, so that the page and
  // the Prometheus scrapes are answered even when many browsers keep streams open.
  std::size_t max_streams() const {
    return std::max<std::size_t>(1, server_->options_.max_clients * 3 / 4);
  }

  static std::string_view route_path(const Request& req) {
    const std::string_view target = view(req.target());
    return target.substr(0, target.find('?'));
  }

  static void text(Response& res, std::string body,
                   std::string_view type = "text/plain; charset=utf-8") {
    res.set(http::field::content_type, beast::string_view(type.data(), type.size()));
    res.body() = std::move(body);
  }

  static void json_body(Response& res, const json& value) {
    text(res, rpc::dump(value) + "\n", "application/json");
  }

  bool authorised(const Request& req) const {
    const std::string_view auth = view(req[http::field::authorization]);
    // The scheme's name is case-insensitive (RFC 7235), the token is not.
    constexpr std::string_view kBearer = "bearer ";
    const std::string_view scheme = auth.substr(0, kBearer.size());
    const bool bearer =
        scheme.size() == kBearer.size() &&
        std::equal(scheme.begin(), scheme.end(), kBearer.begin(),
                   [](char a, char b) { return std::tolower(static_cast<unsigned char>(a)) == b; });
    return bearer && same_token(auth.substr(kBearer.size()), server_->options_.token);
  }

  // A method of the control socket's handler, as the token's holder (the daemon's own user)
  // or as nobody in particular.
  asio::awaitable<Answer> call(std::string method, json params, bool control) {
    auto answer = std::make_shared<Answer>();
    auto signal = std::make_shared<asio::steady_timer>(stream_.get_executor(), kAnswerTimeout);
    Responder respond([answer, signal](const json* result, const rpc::Error* error) {
      answer->done = true;
      if (result) answer->result = *result;
      if (error) answer->error = *error;
      signal->cancel();
    });
    PeerCredentials peer;
    if (control) {
      peer.pid = 0;
      peer.uid = ::geteuid();
      peer.gid = ::getegid();
    }
    rpc::Request request;
    request.method = std::move(method);
    request.params = std::move(params);
    server_->handler_.on_request(peer, request, respond);
    if (!answer->done) {
      boost::system::error_code ec;
      co_await signal->async_wait(asio::redirect_error(asio::use_awaitable, ec));
    }
    if (!answer->done)
      answer->error = rpc::make_error(rpc::Code::internal_error, "no answer in 30 s");
    co_return *answer;
  }

  // An answer as JSON, or its error with the HTTP status that fits its code.
  void answer_json(Response& res, const Answer& a) {
    if (a.error) {
      res.result(status_for(a.error->code));
      json_body(res, error_body(*a.error));
    } else {
      json_body(res, a.result);
    }
  }

  // Fills `res` (status 200, the request's version) with the answer to `req`.
  // `refusal`: refuse(req).
  asio::awaitable<void> handle(const Request& req, const std::string& refusal, Response& res) {
    res.keep_alive(req.keep_alive());
    res.set(http::field::cache_control, "no-store");
    res.set("X-Content-Type-Options", "nosniff");
    const std::string_view path = route_path(req);
    const Route route = route_of(path);
    const bool post = route == Route::start || route == Route::stop;
    const char* allowed = post ? "POST" : route == Route::events ? "GET" : "GET, HEAD";
    const http::verb verb = req.method();
    const bool method_ok = post ? verb == http::verb::post
                           : route == Route::events
                               ? verb == http::verb::get
                               : verb == http::verb::get || verb == http::verb::head;
    if (!refusal.empty()) {
      res.result(http::status::misdirected_request);
      res.keep_alive(false);
      text(res, refusal);
    } else if (route == Route::none) {
      res.result(http::status::not_found);
      text(res, "not found; see / for the page, /metrics for Prometheus\n");
    } else if (!method_ok) {
      res.result(http::status::method_not_allowed);
      res.set(http::field::allow, allowed);
      text(res, "method not allowed\n");
    } else if (route == Route::events) {  // a GET here: the streams have no room
      res.result(http::status::service_unavailable);
      res.keep_alive(false);
      text(res, "too many event streams; the page and /metrics still answer\n");
    } else if (route == Route::page) {
      const auto& page = server_->options_.page;
      text(res, page.empty() ? std::string(dashboard_page()) : page, "text/html; charset=utf-8");
      res.set("Content-Security-Policy",
              "default-src 'self'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; "
              "img-src 'self' blob: data:; frame-ancestors 'none'");
      res.set("Referrer-Policy", "no-referrer");
    } else if (route == Route::metrics) {
      text(res, server_->metrics_(), "text/plain; version=0.0.4; charset=utf-8");
    } else if (route == Route::map) {
      const Answer a = co_await call("map", json::object(), false);
      std::optional<std::vector<unsigned char>> png;
      if (!a.error) png = base64_decode(a.result.value("png_base64", std::string()));
      if (png) {
        text(res, std::string(png->begin(), png->end()), "image/png");
        // As the socket's map: shrunk when its PNG would not fit a line. The page scales by it.
        res.set("X-Coverd-Shrink", std::to_string(a.result.value("shrink", 1)));
      } else {
        res.result(http::status::service_unavailable);
        text(res, (a.error ? a.error->message : std::string("no map")) + "\n");
      }
    } else if (route == Route::status || route == Route::graph) {
      answer_json(
          res, co_await call(route == Route::status ? "status" : "graph", json::object(), false));
    } else if (route == Route::session) {
      json_body(res, {{"control", authorised(req)}});
    } else if (!authorised(req)) {
      // No token, or not the page's: 401, with the scheme it takes (RFC 6750).
      res.result(http::status::unauthorized);
      res.set(http::field::www_authenticate, "Bearer realm=\"coverd\"");
      json_body(res, error_body(rpc::make_error(
                         rpc::Code::not_allowed,
                         "start and stop need the page's token (Authorization: Bearer ...); "
                         "coverctl dashboard prints the page's address with it")));
    } else {
      json params = json::object();
      if (!req.body().empty()) {
        params = json::parse(req.body(), nullptr, false);
        if (!params.is_object()) {
          res.result(http::status::bad_request);
          json_body(res, error_body(rpc::make_error(rpc::Code::invalid_params,
                                                    "the body must be a JSON object")));
          res.prepare_payload();
          co_return;
        }
      }
      answer_json(res, co_await call(route == Route::start ? "start" : "stop", params, true));
    }
    if (req.method() == http::verb::head) {
      const auto size = res.body().size();
      res.body().clear();
      res.content_length(size);
    } else {
      res.prepare_payload();
    }
  }

  asio::awaitable<bool> send(Response& res) {
    if (res.body().size() > 0 || !res.has_content_length()) res.prepare_payload();
    boost::system::error_code ec;
    stream_.expires_after(server_->options_.request_timeout);
    co_await http::async_write(stream_, res, asio::redirect_error(asio::use_awaitable, ec));
    co_return !ec && !closed_;
  }

  asio::awaitable<void> open_stream() {
    const Answer status = co_await call("status", json::object(), false);
    if (closed_ || !server_) co_return;
    std::string head =
        "HTTP/1.1 200 OK\r\n"
        "Content-Type: text/event-stream\r\n"
        "Cache-Control: no-store\r\n"
        "X-Content-Type-Options: nosniff\r\n"
        "Connection: close\r\n\r\n"
        "retry: 1000\n\n";
    head += sse_frame("status", status.error ? error_body(*status.error) : status.result, {});
    stream_.expires_never();
    HttpServer* server = std::exchange(server_, nullptr);
    closed_ = true;
    server->forget(this);
    auto stream = std::make_shared<EventStream>(*server, stream_.release_socket());
    server->streams_.push_back(stream);
    server->stats_.streams = server->streams_.size();
    server->stats_.clients = server->connections_.size() + server->streams_.size();
    stream->begin(std::move(head));
  }

  HttpServer* server_;
  beast::tcp_stream stream_;
  bool closed_ = false;
};

HttpServer::HttpServer(asio::any_io_executor ex, RequestHandler& handler, MetricsText metrics,
                       HttpServerOptions options)
    : ex_(std::move(ex)),
      handler_(handler),
      metrics_(std::move(metrics)),
      options_(std::move(options)),
      acceptor_(ex_) {}

HttpServer::~HttpServer() {
  stop();
}

void HttpServer::listen() {
  auto fail = [&](const boost::system::error_code& ec, const std::string& what) {
    throw std::system_error(ec.value(), std::system_category(),
                            "http.listen " + options_.listen + ": " + what);
  };
  tcp::endpoint endpoint;
  try {
    endpoint = parse_listen(options_.listen);
  } catch (const std::exception&) {
    throw std::system_error(EINVAL, std::system_category(),
                            "http.listen " + options_.listen + ": not HOST:PORT");
  }
  boost::system::error_code ec;
  acceptor_.open(endpoint.protocol(), ec);
  if (ec) fail(ec, "cannot create a socket");
  acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  acceptor_.bind(endpoint, ec);
  if (ec) fail(ec, "cannot bind");
  acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) fail(ec, "cannot listen");
  loopback_ = endpoint.address().is_loopback();
}

std::string HttpServer::url() const {
  boost::system::error_code ec;
  const auto endpoint = acceptor_.local_endpoint(ec);
  if (ec) return {};
  const auto address = endpoint.address();
  const std::string host = address.is_v6() ? "[" + address.to_string() + "]" : address.to_string();
  return "http://" + host + ":" + std::to_string(endpoint.port()) + "/";
}

void HttpServer::start() {
  asio::co_spawn(ex_, accept_loop(), rethrow_failure);
}

void HttpServer::stop() {
  if (stopped_) return;
  stopped_ = true;
  boost::system::error_code ignored;
  acceptor_.close(ignored);
  auto connections = std::move(connections_);
  connections_.clear();
  for (auto& c : connections) {
    c->detach();
    c->close();
  }
  auto streams = std::move(streams_);
  streams_.clear();
  for (auto& s : streams) {
    s->detach();
    s->close();
  }
  stats_.clients = stats_.streams = 0;
}

asio::awaitable<void> HttpServer::accept_loop() {
  asio::steady_timer pause(ex_);
  while (!stopped_) {
    boost::system::error_code ec;
    tcp::socket socket =
        co_await acceptor_.async_accept(asio::redirect_error(asio::use_awaitable, ec));
    if (stopped_) break;
    if (ec) {
      if (ec == asio::error::operation_aborted) break;
      pause.expires_after(std::chrono::milliseconds(100));  // out of descriptors: no spinning
      co_await pause.async_wait(asio::redirect_error(asio::use_awaitable, ec));
      continue;
    }
    if (connections_.size() + streams_.size() >= options_.max_clients) {
      ++stats_.refused;
      static constexpr std::string_view kBusy =
          "HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain\r\nContent-Length: "
          "18\r\nConnection: close\r\n\r\ntoo many clients\r\n";
      ::send(socket.native_handle(), kBusy.data(), kBusy.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      socket.close(ec);
      continue;
    }
    socket.set_option(tcp::no_delay(true), ec);
    auto connection = std::make_shared<HttpConnection>(*this, std::move(socket));
    connections_.push_back(connection);
    stats_.clients = connections_.size() + streams_.size();
    connection->begin();
  }
}

void HttpServer::forget(HttpConnection* connection) {
  connections_.remove_if([connection](const auto& c) { return c.get() == connection; });
  stats_.clients = connections_.size() + streams_.size();
}

void HttpServer::forget(EventStream* stream) {
  streams_.remove_if([stream](const auto& s) { return s.get() == stream; });
  stats_.streams = streams_.size();
  stats_.clients = connections_.size() + streams_.size();
}

void HttpServer::publish(std::string_view method, const json& params) {
  if (streams_.empty()) return;
  const auto frame =
      std::make_shared<const std::string>(sse_frame(method, params, params.value("seq", json())));
  const bool droppable = method == "metrics";
  // A stream may close (and leave the list) while being sent to.
  const auto streams = streams_;
  for (const auto& s : streams) s->send(frame, droppable);
}

HttpServerStats HttpServer::stats() const {
  return stats_;
}

}  // namespace coverd::daemon
