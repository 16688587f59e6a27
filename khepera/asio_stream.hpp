#pragma once
// Internal: coroutine read/write on any Asio stream, with errors translated to the link's
// vocabulary (EOF, EIO and ENXIO all mean the other side is gone).

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <cerrno>
#include <string_view>

#include "khepera/link.hpp"

namespace coverd::khepera::detail {

inline std::error_code translate(const boost::system::error_code& bec) {
  if (!bec) return {};
  if (bec == asio::error::eof) return LinkError::closed;
  if (bec == asio::error::operation_aborted)
    return std::make_error_code(std::errc::operation_canceled);
  if (bec.category() == boost::system::system_category()) {
    if (bec.value() == EIO || bec.value() == ENXIO || bec.value() == EPIPE || bec.value() == EBADF)
      return LinkError::closed;
    return {bec.value(), std::system_category()};
  }
  return {bec.value(), std::generic_category()};
}

// write_now() on a descriptor: as much of `bytes` as it takes at once (a few bytes into a
// tty's or a socket's empty buffer: all of them).
inline void write_now_on(int fd, std::string_view bytes) noexcept {
  if (fd < 0) return;
  pollfd p{fd, POLLOUT, 0};
  if (::poll(&p, 1, 0) != 1 || (p.revents & POLLOUT) == 0) return;
  // send() where the link is a socket (no SIGPIPE from a peer gone), write() on a tty.
  ssize_t n = ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  if (n < 0 && errno == ENOTSOCK) n = ::write(fd, bytes.data(), bytes.size());
}

template <class Stream>
asio::awaitable<std::size_t> read_some_on(Stream& stream, std::span<char> buffer,
                                          std::error_code& ec) {
  boost::system::error_code bec;
  const std::size_t n = co_await stream.async_read_some(
      asio::buffer(buffer.data(), buffer.size()), asio::redirect_error(asio::use_awaitable, bec));
  ec = translate(bec);
  co_return n;
}

template <class Stream>
asio::awaitable<void> write_all_on(Stream& stream, std::string_view bytes, std::error_code& ec) {
  boost::system::error_code bec;
  co_await asio::async_write(stream, asio::buffer(bytes.data(), bytes.size()),
                             asio::redirect_error(asio::use_awaitable, bec));
  ec = translate(bec);
}

}  // namespace coverd::khepera::detail
