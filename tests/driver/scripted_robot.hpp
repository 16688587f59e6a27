#pragma once
// A fake Khepera at the far end of in-memory links, answering from a script: for driver tests
// that need exact control of every byte (garbage, stale lines, silence, hang-ups).

#include <boost/asio/io_context.hpp>
#include <boost/asio/write.hpp>
#include <csignal>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "khepera/codec.hpp"
#include "khepera/driver.hpp"
#include "khepera/serial_link.hpp"

namespace coverd::testing {

// Driver options for a scripted robot: it answers at once, so every wait is short.
inline khepera::DriverOptions fast_driver_options() {
  using std::chrono::milliseconds;
  khepera::DriverOptions o;
  o.timeout = milliseconds(20);
  o.drain_quiet = milliseconds(5);
  o.drain_max = milliseconds(50);
  o.backoff_min = milliseconds(5);
  o.backoff_max = milliseconds(40);
  return o;
}

class ScriptedRobot {
 public:
  // Returns the bytes to send back for one command line ("" for silence).
  using Script = std::function<std::string(const std::string& command)>;

  ScriptedRobot(boost::asio::io_context& io, Script script) : io_(io), script_(std::move(script)) {
    std::signal(SIGPIPE, SIG_IGN);  // writes to a hung-up socketpair must fail, not kill
  }

  std::vector<std::string> received;  // every command line, with "#open" at each connection
  std::string on_open;                // bytes sent as soon as a link opens (boot noise)
  bool refuse_open = false;
  int opens = 0;

  void hang_up() {
    if (peer_) peer_->close();
    peer_.reset();
  }

  std::unique_ptr<khepera::LinkOpener> opener() { return std::make_unique<Opener>(*this); }

 private:
  class Opener final : public khepera::LinkOpener {
   public:
    explicit Opener(ScriptedRobot& robot) : robot_(robot) {}
    std::unique_ptr<khepera::ByteLink> open(std::error_code& ec, std::string& detail) override {
      if (robot_.refuse_open) {
        ec = std::make_error_code(std::errc::no_such_file_or_directory);
        detail = "scripted robot: refused";
        return nullptr;
      }
      auto pair = khepera::make_memory_link_pair(robot_.io_.get_executor());
      robot_.serve(std::move(pair.peer));
      return std::move(pair.link);
    }
    std::string describe() const override { return "scripted robot"; }

   private:
    ScriptedRobot& robot_;
  };

  void serve(boost::asio::posix::stream_descriptor peer) {
    ++opens;
    received.push_back("#open");
    peer_ = std::make_shared<boost::asio::posix::stream_descriptor>(std::move(peer));
    if (!on_open.empty()) boost::asio::write(*peer_, boost::asio::buffer(on_open));
    asio::co_spawn(io_, loop(peer_), asio::detached);
  }

  asio::awaitable<void> loop(std::shared_ptr<boost::asio::posix::stream_descriptor> peer) {
    khepera::LineFramer framer;
    std::array<char, 256> buffer{};
    for (;;) {
      boost::system::error_code ec;
      const auto n = co_await peer->async_read_some(boost::asio::buffer(buffer),
                                                    asio::redirect_error(asio::use_awaitable, ec));
      if (ec || peer != peer_) co_return;
      framer.feed(std::string_view(buffer.data(), n));
      while (auto line = framer.next()) {
        received.push_back(line->text);
        const std::string reply = script_(line->text);
        if (!reply.empty()) boost::asio::write(*peer, boost::asio::buffer(reply), ec);
      }
    }
  }

  boost::asio::io_context& io_;
  Script script_;
  std::shared_ptr<boost::asio::posix::stream_descriptor> peer_;
};

}  // namespace coverd::testing
