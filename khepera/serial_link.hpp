#pragma once
// The production byte link: a tty (a real serial port or a pty slave) through Boost.Asio's
// serial_port. Raw 8N2 at the configured baud, no flow control, O_NOCTTY, exclusive (TIOCEXCL
// plus flock; flock alone on a pty). The tty's own settings are put back when the link closes, so a
// wrong serial.device (a console, a modem) is not left in raw mode. Thread-bound to its executor.

#include <termios.h>

#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/serial_port.hpp>
#include <optional>
#include <string>

#include "khepera/link.hpp"

namespace coverd::khepera {

// The baud rates the Khepera I/II accept (khepera-protocol.md section 1).
bool is_supported_baud(int baud);

// Whether `path` leads to a pseudo-terminal's slave (/dev/pts/N): an emulator's line, which
// the emulator keeps open itself, not a real serial port.
bool is_pty(const std::string& path);

class SerialLink final : public ByteLink {
 public:
  // Opens and configures `path`. On failure returns null and fills ec and detail.
  static std::unique_ptr<SerialLink> open(const asio::any_io_executor& ex, const std::string& path,
                                          int baud, std::error_code& ec, std::string& detail);
  ~SerialLink() override;

  asio::awaitable<std::size_t> read_some(std::span<char> buffer, std::error_code& ec) override;
  asio::awaitable<void> write_all(std::string_view bytes, std::error_code& ec) override;
  void write_now(std::string_view bytes) noexcept override;
  void cancel() override;
  void close() override;
  std::string describe() const override;

 private:
  SerialLink(asio::serial_port port, std::string path, int baud, std::optional<termios> saved);
  asio::serial_port port_;
  std::string path_;
  int baud_;
  std::optional<termios> saved_;  // the tty's settings before open(), put back by close()
};

class SerialOpener final : public LinkOpener {
 public:
  SerialOpener(asio::any_io_executor ex, std::string path, int baud)
      : ex_(std::move(ex)), path_(std::move(path)), baud_(baud) {}
  std::unique_ptr<ByteLink> open(std::error_code& ec, std::string& detail) override {
    return SerialLink::open(ex_, path_, baud_, ec, detail);
  }
  std::string describe() const override { return path_; }

 private:
  asio::any_io_executor ex_;
  std::string path_;
  int baud_;
};

// An in-memory link for unit tests: one end of a socketpair. The other end is returned as a
// raw stream the test writes replies to and reads commands from.
struct MemoryLinkPair {
  std::unique_ptr<ByteLink> link;
  asio::posix::stream_descriptor peer;
};
MemoryLinkPair make_memory_link_pair(const asio::any_io_executor& ex);

}  // namespace coverd::khepera
