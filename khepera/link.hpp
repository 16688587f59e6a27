#pragma once
// A byte link to a Khepera: the real serial port, a pty to the emulator, or an in-memory pair.
// The driver only ever sees this interface. Links are thread-bound to the executor they were
// created on; none of their functions may be called from another thread.

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <system_error>

#include "khepera/asio.hpp"

namespace coverd::khepera {

enum class LinkError {
  closed = 1,  // the other side hung up: EOF, EIO or ENXIO on a tty
  in_use,      // the device is locked by another process
  not_a_tty,   // the path is not a terminal
  timeout,     // no complete reply within the deadline
  down,        // the link is down and not yet reconnected
};

const std::error_category& link_category();
std::error_code make_error_code(LinkError e);

}  // namespace coverd::khepera

template <>
struct std::is_error_code_enum<coverd::khepera::LinkError> : std::true_type {};

namespace coverd::khepera {

class ByteLink {
 public:
  virtual ~ByteLink() = default;

  // Reads at least one byte. Fails with LinkError::closed when the peer is gone, and with
  // std::errc::operation_canceled after cancel().
  virtual asio::awaitable<std::size_t> read_some(std::span<char> buffer, std::error_code& ec) = 0;
  virtual asio::awaitable<void> write_all(std::string_view bytes, std::error_code& ec) = 0;
  // Writes `bytes` now if the link takes them without waiting, else drops them: a last word
  // before a close (the robot's stop), from a destructor or an error path. Never throws.
  virtual void write_now(std::string_view bytes) noexcept = 0;
  // Aborts the pending read or write; it completes with operation_canceled.
  virtual void cancel() = 0;
  virtual void close() = 0;
  virtual std::string describe() const = 0;  // for logs: "/dev/ttyUSB0 (38400 8N2)"
};

// Opens a fresh link; the driver calls it to connect and to reconnect.
class LinkOpener {
 public:
  virtual ~LinkOpener() = default;
  // On failure sets ec and returns null; `detail` then says what went wrong for a person
  // (e.g. "/dev/ttyUSB0 is in use by pid 812 (minicom)").
  virtual std::unique_ptr<ByteLink> open(std::error_code& ec, std::string& detail) = 0;
  virtual std::string describe() const = 0;
};

}  // namespace coverd::khepera
