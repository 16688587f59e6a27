#pragma once
// Test helpers: run a coroutine to completion on an io_context, with a wall-clock guard.

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <exception>
#include <optional>
#include <stdexcept>

#include "khepera/asio.hpp"

namespace coverd::testing {

template <class T>
T run(boost::asio::io_context& io, asio::awaitable<T> coro,
      std::chrono::seconds limit = std::chrono::seconds(120)) {
  std::optional<T> result;
  std::exception_ptr error;
  io.restart();
  asio::co_spawn(io, std::move(coro), [&](std::exception_ptr e, T value) {
    error = e;
    if (!e) result = std::move(value);
  });
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!result && !error && std::chrono::steady_clock::now() < deadline)
    io.run_for(std::chrono::milliseconds(50));
  if (error) std::rethrow_exception(error);
  if (!result) throw std::runtime_error("coroutine did not finish in time");
  return std::move(*result);
}

}  // namespace coverd::testing
