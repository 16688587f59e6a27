#pragma once
// The Boost.Asio pieces the project's coroutines use, in one place. Boost 1.74's awaitable.hpp
// uses std::exchange without including <utility>, so <utility> must come first: include this
// header instead of the Boost.Asio coroutine headers.

// clang-format off
#include <utility>
#include <boost/asio/any_io_executor.hpp>
#include <boost/asio/awaitable.hpp>
#include <boost/asio/co_spawn.hpp>
#include <boost/asio/detached.hpp>
#include <boost/asio/redirect_error.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/use_awaitable.hpp>
// clang-format on

#include <exception>

namespace coverd {
namespace asio = boost::asio;

// co_spawn's completion for a coroutine that must not fail unseen (a server's accept loop, the
// run loop): its exception is thrown on out of io_context::run(), where the daemon logs it and
// shuts down. asio::detached would drop it, and the coroutine's work with it, in silence.
inline constexpr auto rethrow_failure = [](std::exception_ptr e) {
  if (e) std::rethrow_exception(e);
};
}  // namespace coverd
