#include "khepera/serial_link.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

#include "config/files.hpp"
#include "khepera/asio_stream.hpp"

namespace coverd::khepera {
namespace {

speed_t baud_constant(int baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
  }
  return B0;
}

// Owns a descriptor until it is handed to Asio.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
  int release() { return std::exchange(fd, -1); }
};

std::error_code errno_code() {
  return {errno, std::system_category()};
}

// 8 data bits, no parity, 2 stop bits, no flow control, raw.
bool configure_tty(int fd, int baud) {
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) return false;
  ::cfmakeraw(&tio);
  tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CRTSCTS);
  tio.c_cflag |= CS8 | CSTOPB | CLOCAL | CREAD;
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 1;
  tio.c_cc[VTIME] = 0;
  if (::cfsetispeed(&tio, baud_constant(baud)) != 0 ||
      ::cfsetospeed(&tio, baud_constant(baud)) != 0)
    return false;
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) return false;
  ::tcflush(fd, TCIOFLUSH);
  return true;
}

std::string with_holders(const std::string& path) {
  const std::string holders = files::describe_holders(path);
  return holders.empty() ? path + " is in use by another process"
                         : path + " is in use by " + holders;
}

}  // namespace

bool is_supported_baud(int baud) {
  return baud_constant(baud) != B0;
}

bool is_pty(const std::string& path) {
  std::error_code ec;
  return std::filesystem::canonical(path, ec).string().starts_with("/dev/pts/");
}

std::unique_ptr<SerialLink> SerialLink::open(const asio::any_io_executor& ex,
                                             const std::string& path, int baud, std::error_code& ec,
                                             std::string& detail) {
  if (!is_supported_baud(baud)) {
    ec = std::make_error_code(std::errc::invalid_argument);
    detail = "unsupported baud rate " + std::to_string(baud);
    return nullptr;
  }
  Fd fd{::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC)};
  if (fd.fd < 0) {
    const bool busy = errno == EBUSY;  // read before with_holders() scans /proc
    ec = busy ? std::error_code(LinkError::in_use) : errno_code();
    detail = busy ? with_holders(path) : "cannot open " + path + ": " + ec.message();
    return nullptr;
  }
  if (!::isatty(fd.fd)) {
    ec = LinkError::not_a_tty;
    detail = path + " is not a terminal";
    return nullptr;
  }
  if (::flock(fd.fd, LOCK_EX | LOCK_NB) != 0) {
    const bool held = errno == EWOULDBLOCK;
    ec = held ? std::error_code(LinkError::in_use) : errno_code();
    detail = held ? with_holders(path) : "cannot lock " + path + ": " + ec.message();
    return nullptr;
  }
  const bool pty = is_pty(path);
  // A program that opened the port before us without a lock (ModemManager probing a new
  // adapter, a forgotten minicom) would take the robot's replies and answer with its own bytes.
  // A pty is open in its emulator by design.
  if (!pty) {
    if (const std::string others = files::describe_openers(path); !others.empty()) {
      ec = LinkError::in_use;
      detail = path + " is also open in " + others + ", which does not lock it";
      return nullptr;
    }
  }
  std::optional<termios> saved;
  if (termios t{}; ::tcgetattr(fd.fd, &t) == 0) saved = t;
  // TIOCEXCL is the tty's flag, cleared at its last close: on a pty whose emulator keeps the
  // slave open, a client killed before its close() would leave it set, and no one but root
  // could open the emulator again. There flock alone guards it (released when a process dies).
  if ((!pty && ::ioctl(fd.fd, TIOCEXCL) != 0) || !configure_tty(fd.fd, baud)) {
    ec = errno_code();
    detail = "cannot configure " + path + ": " + ec.message();
    if (saved) ::tcsetattr(fd.fd, TCSANOW, &*saved);
    ::ioctl(fd.fd, TIOCNXCL);
    return nullptr;
  }
  asio::serial_port port(ex);
  boost::system::error_code bec;
  port.assign(fd.fd, bec);
  if (bec) {
    ec = detail::translate(bec);
    detail = "cannot use " + path + ": " + ec.message();
    return nullptr;
  }
  fd.release();
  ec.clear();
  return std::unique_ptr<SerialLink>(new SerialLink(std::move(port), path, baud, saved));
}

SerialLink::SerialLink(asio::serial_port port, std::string path, int baud,
                       std::optional<termios> saved)
    : port_(std::move(port)), path_(std::move(path)), baud_(baud), saved_(saved) {}

SerialLink::~SerialLink() {
  close();
}

asio::awaitable<std::size_t> SerialLink::read_some(std::span<char> buffer, std::error_code& ec) {
  return detail::read_some_on(port_, buffer, ec);
}

asio::awaitable<void> SerialLink::write_all(std::string_view bytes, std::error_code& ec) {
  return detail::write_all_on(port_, bytes, ec);
}

void SerialLink::write_now(std::string_view bytes) noexcept {
  if (port_.is_open()) detail::write_now_on(port_.native_handle(), bytes);
}

void SerialLink::cancel() {
  boost::system::error_code ignored;
  port_.cancel(ignored);
}

void SerialLink::close() {
  if (!port_.is_open()) return;
  // Exclusivity is a property of the tty, not of our descriptor: clear it so that the next
  // open (ours after a reconnect, or another program's) is not refused while a peer such as
  // the emulator still holds the device.
  ::ioctl(port_.native_handle(), TIOCNXCL);
  // The tty's settings from before open(), put back once what was written has gone out at the
  // link's baud (a stop written just before the close, say), or after 100 ms: an adapter that
  // no longer sends must not hold the daemon (TCSADRAIN would wait for ever).
  const int fd = port_.native_handle();
  int queued = 0;
  for (int i = 0; i < 20 && ::ioctl(fd, TIOCOUTQ, &queued) == 0 && queued > 0; ++i) ::usleep(5000);
  // Still queued after 100 ms, the adapter has stopped sending: discard it, or close() would
  // wait for the port's closing_wait (30 s on usb-serial) with the daemon's thread.
  if (::ioctl(fd, TIOCOUTQ, &queued) == 0 && queued > 0) ::tcflush(fd, TCOFLUSH);
  if (saved_) ::tcsetattr(fd, TCSANOW, &*saved_);
  boost::system::error_code ignored;
  port_.close(ignored);
}

std::string SerialLink::describe() const {
  return path_ + " (" + std::to_string(baud_) + " 8N2)";
}

namespace {

// The in-memory link: one end of a socketpair.
class MemoryLink final : public ByteLink {
 public:
  explicit MemoryLink(asio::posix::stream_descriptor stream) : stream_(std::move(stream)) {}
  asio::awaitable<std::size_t> read_some(std::span<char> buffer, std::error_code& ec) override {
    return detail::read_some_on(stream_, buffer, ec);
  }
  asio::awaitable<void> write_all(std::string_view bytes, std::error_code& ec) override {
    return detail::write_all_on(stream_, bytes, ec);
  }
  void write_now(std::string_view bytes) noexcept override {
    if (stream_.is_open()) detail::write_now_on(stream_.native_handle(), bytes);
  }
  void cancel() override {
    boost::system::error_code ignored;
    stream_.cancel(ignored);
  }
  void close() override {
    boost::system::error_code ignored;
    stream_.close(ignored);
  }
  std::string describe() const override { return "memory link"; }

 private:
  asio::posix::stream_descriptor stream_;
};

}  // namespace

MemoryLinkPair make_memory_link_pair(const asio::any_io_executor& ex) {
  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0)
    throw std::system_error(errno_code(), "socketpair");
  return {std::make_unique<MemoryLink>(asio::posix::stream_descriptor(ex, fds[0])),
          asio::posix::stream_descriptor(ex, fds[1])};
}

}  // namespace coverd::khepera
