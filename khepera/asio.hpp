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

namespace coverd {
namespace asio = boost::asio;
}  // namespace coverd
