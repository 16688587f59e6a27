#pragma once
// Test helpers: a blocking HTTP/1.1 client over a loopback TCP socket (one request per
// connection), a Server-Sent Events reader, and a WebSocket client for Chromium's DevTools
// protocol. Written on plain sockets so that the tests do not share code with the server.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstring>
#include <map>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace coverd::testing {

// A connected loopback TCP socket, closed on destruction (-1 when the connect failed).
class TcpSocket {
 public:
  explicit TcpSocket(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) close();
  }
  TcpSocket(const TcpSocket&) = delete;
  TcpSocket& operator=(const TcpSocket&) = delete;
  ~TcpSocket() { close(); }
  bool ok() const { return fd_ >= 0; }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  bool send_all(const std::string& bytes) {
    for (std::size_t done = 0; done < bytes.size();) {
      const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return false;
      done += static_cast<std::size_t>(n);
    }
    return true;
  }

  // Appends what arrives within `timeout` to `out`; false on EOF, error or timeout.
  bool read_some(std::string& out, std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return false;
    char buffer[65536];
    const ssize_t n = ::recv(fd_, buffer, sizeof buffer, 0);
    if (n <= 0) return false;
    out.append(buffer, static_cast<std::size_t>(n));
    return true;
  }

 private:
  int fd_ = -1;
};

struct HttpReply {
  int status = 0;                              // 0: no reply
  std::map<std::string, std::string> headers;  // names in lower case
  std::string body;
  std::string header(const std::string& name) const {
    const auto it = headers.find(name);
    return it == headers.end() ? std::string() : it->second;
  }
};

// Splits "HTTP/1.1 200 OK\r\nName: value\r\n...\r\n\r\n" off the front of `raw`.
inline std::optional<HttpReply> parse_head(std::string& raw) {
  const auto end = raw.find("\r\n\r\n");
  if (end == std::string::npos) return std::nullopt;
  HttpReply r;
  const std::string head = raw.substr(0, end);
  raw.erase(0, end + 4);
  std::size_t line_end = head.find("\r\n");
  const std::string status_line = head.substr(0, line_end);
  if (status_line.size() >= 12) r.status = std::atoi(status_line.c_str() + 9);
  while (line_end != std::string::npos) {
    const std::size_t begin = line_end + 2;
    line_end = head.find("\r\n", begin);
    const std::string line =
        head.substr(begin, line_end == std::string::npos ? line_end : line_end - begin);
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string name = line.substr(0, colon);
    std::transform(name.begin(), name.end(), name.begin(), ::tolower);
    std::string value = line.substr(colon + 1);
    value.erase(0, value.find_first_not_of(' '));
    r.headers[name] = value;
  }
  return r;
}

// One request on a fresh connection; the body is read to Content-Length, else to EOF.
inline HttpReply http_request(int port, const std::string& method, const std::string& target,
                              const std::vector<std::string>& headers = {},
                              const std::string& body = "",
                              std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
  TcpSocket s(port);
  if (!s.ok()) return {};
  std::string request = method + " " + target + " HTTP/1.1\r\n";
  // Host: 127.0.0.1 unless a header given names another.
  if (std::none_of(headers.begin(), headers.end(), [](const std::string& h) {
        return h.size() > 5 && (h.compare(0, 5, "Host:") == 0 || h.compare(0, 5, "host:") == 0);
      }))
    request += "Host: 127.0.0.1\r\n";
  for (const auto& h : headers) request += h + "\r\n";
  if (!body.empty() || method == "POST")
    request += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  request += "Connection: close\r\n\r\n" + body;
  if (!s.send_all(request)) return {};
  std::string raw;
  std::optional<HttpReply> reply;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!(reply = parse_head(raw))) {
    if (std::chrono::steady_clock::now() > deadline || !s.read_some(raw, timeout)) return {};
  }
  const std::string length = reply->header("content-length");
  const std::size_t want = length.empty() ? std::string::npos : std::stoul(length);
  while (raw.size() < want && std::chrono::steady_clock::now() < deadline &&
         s.read_some(raw, timeout)) {
  }
  reply->body = want == std::string::npos ? raw : raw.substr(0, want);
  return *reply;
}

inline HttpReply http_get(int port, const std::string& target,
                          const std::vector<std::string>& headers = {}) {
  return http_request(port, "GET", target, headers);
}

// The port of "http://127.0.0.1:PORT/".
inline int url_port(const std::string& url) {
  const auto colon = url.rfind(':');
  return colon == std::string::npos ? 0 : std::atoi(url.c_str() + colon + 1);
}

// A loopback port free right now (bound and released), for a server that must come back on
// the same one.
inline int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  return ntohs(addr.sin_port);
}

struct SseEvent {
  std::string event = "message";
  std::string id;
  std::string data;
};

// GET /events, then one event at a time.
class SseClient {
 public:
  explicit SseClient(int port) : socket_(port) {
    if (!socket_.ok()) return;
    socket_.send_all(
        "GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept: text/event-stream\r\n\r\n");
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (!(head_ = parse_head(buffer_)) && std::chrono::steady_clock::now() < deadline &&
           socket_.read_some(buffer_, std::chrono::seconds(10))) {
    }
  }
  const std::optional<HttpReply>& head() const { return head_; }

  // The next event (comments and retry lines skipped); nullopt on timeout or EOF.
  std::optional<SseEvent> next(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      for (std::size_t end; (end = buffer_.find("\n\n")) != std::string::npos;) {
        const std::string block = buffer_.substr(0, end);
        buffer_.erase(0, end + 2);
        SseEvent e;
        bool any = false;
        std::size_t begin = 0;
        while (begin <= block.size()) {
          std::size_t nl = block.find('\n', begin);
          if (nl == std::string::npos) nl = block.size();
          const std::string line = block.substr(begin, nl - begin);
          begin = nl + 1;
          const auto colon = line.find(':');
          if (line.empty() || colon == 0) continue;
          std::string field = line.substr(0, colon), value = line.substr(colon + 1);
          if (!value.empty() && value[0] == ' ') value.erase(0, 1);
          if (field == "event") e.event = value, any = true;
          if (field == "id") e.id = value;
          if (field == "data") e.data += (e.data.empty() ? "" : "\n") + value, any = true;
        }
        if (any) return e;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0 || !socket_.read_some(buffer_, left)) return std::nullopt;
    }
  }
  void close() { socket_.close(); }

 private:
  TcpSocket socket_;
  std::string buffer_;
  std::optional<HttpReply> head_;
};

// A WebSocket client (RFC 6455) for ws://127.0.0.1:PORT/PATH: masked text frames out, whole
// text messages in (fragments joined, pings answered).
class WebSocket {
 public:
  WebSocket(int port, const std::string& path) : socket_(port) {
    if (!socket_.ok()) return;
    socket_.send_all("GET " + path +
                     " HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: "
                     "Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                     "Sec-WebSocket-Version: 13\r\n\r\n");
    std::optional<HttpReply> head;
    while (!(head = parse_head(buffer_)) && socket_.read_some(buffer_, std::chrono::seconds(10))) {
    }
    open_ = head && head->status == 101;
  }
  bool open() const { return open_; }

  bool send_text(const std::string& text) {
    std::string frame;
    frame += static_cast<char>(0x81);
    if (text.size() < 126) {
      frame += static_cast<char>(0x80 | text.size());
    } else if (text.size() < 65536) {
      frame += static_cast<char>(0x80 | 126);
      frame += static_cast<char>(text.size() >> 8);
      frame += static_cast<char>(text.size() & 0xff);
    } else {
      frame += static_cast<char>(0x80 | 127);
      for (int i = 7; i >= 0; --i) frame += static_cast<char>((text.size() >> (8 * i)) & 0xff);
    }
    std::uint8_t mask[4];
    for (auto& m : mask) m = static_cast<std::uint8_t>(rng_());
    frame.append(reinterpret_cast<const char*>(mask), 4);
    for (std::size_t i = 0; i < text.size(); ++i)
      frame += static_cast<char>(static_cast<std::uint8_t>(text[i]) ^ mask[i % 4]);
    return socket_.send_all(frame);
  }

  // The next whole text message; nullopt on timeout, close or error.
  std::optional<std::string> receive(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::string message;
    for (;;) {
      while (buffer_.size() < 2 || buffer_.size() < frame_size()) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0 || !socket_.read_some(buffer_, left)) return std::nullopt;
      }
      const auto b0 = static_cast<std::uint8_t>(buffer_[0]);
      const std::size_t header = header_size(), size = frame_size();
      std::string payload = buffer_.substr(header, size - header);
      buffer_.erase(0, size);
      const int opcode = b0 & 0x0f;
      if (opcode == 0x8) return std::nullopt;        // close
      if (opcode == 0x9 || opcode == 0xA) continue;  // ping, pong (Chromium does not ping)
      message += payload;
      if (b0 & 0x80) return message;
    }
  }

 private:
  std::size_t header_size() const {
    const std::size_t len7 = static_cast<std::uint8_t>(buffer_[1]) & 0x7f;
    return 2 + (len7 == 126 ? 2 : len7 == 127 ? 8 : 0);
  }
  // The whole frame's size once its header is in (server frames are not masked).
  std::size_t frame_size() const {
    if (buffer_.size() < 2) return 2;
    const std::size_t len7 = static_cast<std::uint8_t>(buffer_[1]) & 0x7f;
    const std::size_t header = header_size();
    if (buffer_.size() < header) return header;
    std::size_t len = len7;
    if (len7 >= 126) {
      len = 0;
      for (std::size_t i = 2; i < header; ++i)
        len = len << 8 | static_cast<std::uint8_t>(buffer_[i]);
    }
    return header + len;
  }

  TcpSocket socket_;
  std::string buffer_;
  bool open_ = false;
  std::minstd_rand rng_{12345};
};

}  // namespace coverd::testing
