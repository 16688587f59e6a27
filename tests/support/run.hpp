#pragma once
// Test helpers: run a coroutine to completion on an io_context, with a wall-clock guard.

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <exception>
#include <memory>
#include <optional>
#include <stdexcept>

#include "khepera/asio.hpp"

namespace coverd::testing {

template <class T>
T run(boost::asio::io_context& io, asio::awaitable<T> coro,
      std::chrono::seconds limit = std::chrono::seconds(120)) {
  // Shared with the completion handler, which outlives this call if the guard fires.
  struct Completion {
    std::optional<T> result;
    std::exception_ptr error;
  };
  auto outcome = std::make_shared<Completion>();
  io.restart();
  asio::co_spawn(io, std::move(coro), [outcome](std::exception_ptr e, T value) {
    outcome->error = e;
    if (!e) outcome->result = std::move(value);
  });
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!outcome->result && !outcome->error && std::chrono::steady_clock::now() < deadline)
    io.run_for(std::chrono::milliseconds(50));
  if (outcome->error) std::rethrow_exception(outcome->error);
  if (!outcome->result) throw std::runtime_error("coroutine did not finish in time");
  return std::move(*outcome->result);
}

}  // namespace coverd::testing
