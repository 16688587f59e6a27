#pragma once
// Internal: coroutine read/write on any Asio stream, with errors translated to the link's
// vocabulary (EOF, EIO and ENXIO all mean the other side is gone).

#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>
#include <cerrno>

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
