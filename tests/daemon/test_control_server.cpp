// The control socket's server in-process: a slow or stuck subscriber costs the publisher
// nothing, drops are counted, and a client that reads nothing at all is let go.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/un.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cstdio>
#include <future>
#include <thread>
#include <vector>

#include "daemon/rpc_client.hpp"
#include "daemon/service/control_server.hpp"
#include "support/sanitizers.hpp"

namespace coverd::daemon {
namespace {

using nlohmann::json;
using testing::RpcClient;

class EchoHandler : public RequestHandler {
 public:
  explicit EchoHandler(boost::asio::io_context& io) : io_(io) {}
  void on_request(const PeerCredentials& peer, const rpc::Request& request,
                  const Responder& respond) override {
    if (request.method == "whoami") return respond.result({{"uid", peer.uid}});
    if (request.method == "big") return respond.result({{"pad", std::string(300000, 'x')}});
    if (request.method == "later") {  // answered from a timer, as a stop is at the run's end
      auto timer = std::make_shared<boost::asio::steady_timer>(io_, std::chrono::milliseconds(50));
      timer->async_wait([timer, respond](const boost::system::error_code&) {
        respond.result({{"later", true}});
      });
      return;
    }
    respond.error(rpc::make_error(rpc::Code::method_not_found, "no " + request.method));
  }

 private:
  boost::asio::io_context& io_;
};

class ServerTest : public ::testing::Test {
 protected:
  // Runs f on the server's thread and waits for it.
  template <class F>
  auto on_io(F f) {
    std::packaged_task<decltype(f())()> task(std::move(f));
    auto result = task.get_future();
    asio::post(io_, [&task] { task(); });
    return result.get();
  }

  void SetUp() override {
    path_ = "/tmp/cvs-" + std::to_string(::getpid()) + ".sock";
    ControlServerOptions o;
    o.hello = {{"daemon", "test"}};
    o.queue_lines = 64;
    o.stuck_after = stuck_after_;
    server_ = std::make_unique<ControlServer>(io_.get_executor(), handler_, o);
    server_->listen(path_, std::nullopt);
    server_->start();
    work_ = std::thread([this] {
      auto guard = asio::make_work_guard(io_);
      io_.run();
    });
  }
  void TearDown() override {
    on_io([this] { server_->stop(); });
    io_.stop();
    work_.join();
    server_.reset();
  }
  std::chrono::milliseconds stuck_after_{0};  // off unless a test's fixture sets it
  boost::asio::io_context io_{1};
  EchoHandler handler_{io_};
  std::string path_;
  std::unique_ptr<ControlServer> server_;
  std::thread work_;
};

// What systemd hands over must be a listening Unix stream socket: a TCP listener (a mis-edited
// coverd.socket) or a socket that does not listen is refused, and closed.
TEST(ControlServerAdopt, OnlyAListeningUnixStreamSocketIsTaken) {
  boost::asio::io_context io;
  EchoHandler handler(io);
  const auto refused = [&](int fd) {
    ControlServer server(io.get_executor(), handler, ControlServerOptions{});
    try {
      server.adopt(fd);
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("not a listening Unix stream socket"), std::string::npos)
          << e.what();
      return ::fcntl(fd, F_GETFD) == -1;  // closed
    }
    return false;
  };
  const int tcp = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(tcp, 0);
  sockaddr_in any{};
  any.sin_family = AF_INET;
  any.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(tcp, reinterpret_cast<sockaddr*>(&any), sizeof any), 0);
  ASSERT_EQ(::listen(tcp, 4), 0);
  EXPECT_TRUE(refused(tcp)) << "a TCP listener";
  const int quiet = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  EXPECT_TRUE(refused(quiet)) << "a Unix socket that does not listen";
  const int datagram = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  EXPECT_TRUE(refused(datagram)) << "a datagram socket";
}

TEST_F(ServerTest, HelloThenAnswersInOrder) {
  RpcClient c(path_);
  EXPECT_EQ(c.next()->at("params")["daemon"], "test");
  EXPECT_EQ(c.call("whoami")["result"]["uid"], ::geteuid());
  EXPECT_EQ(testing::error_code(c.call("nothing")), -32601);
  // A notification (no id) is not answered; the next request is.
  c.send_raw("{\"jsonrpc\":\"2.0\",\"method\":\"whoami\"}\n");
  // Nor is one whose params are wrong (positional): no error line either.
  c.send_raw("{\"jsonrpc\":\"2.0\",\"method\":\"whoami\",\"params\":[1]}\n");
  EXPECT_EQ(c.call("whoami")["id"], 3);
  for (const auto& e : c.events) EXPECT_FALSE(e.contains("error")) << e.dump();
}

// `echo '{..}' | socat - UNIX-CONNECT:..` shuts its side once its input is sent: the answers,
// a late one and a long one included, must still come, whole, and then the end of the stream.
TEST_F(ServerTest, AClientThatShutsItsSideGetsEveryAnswerInFullThenTheEnd) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", path_.c_str());
  ASSERT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  const timeval limit{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &limit, sizeof limit);
  const std::string requests =
      "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"later\"}\n"
      "{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"big\"}\n";
  ASSERT_EQ(::write(fd, requests.data(), requests.size()), static_cast<ssize_t>(requests.size()));
  ::shutdown(fd, SHUT_WR);
  std::string got;
  char buffer[65536];
  ssize_t n = 0;
  while ((n = ::read(fd, buffer, sizeof buffer)) > 0)
    got.append(buffer, static_cast<std::size_t>(n));
  ::close(fd);
  EXPECT_EQ(n, 0) << "the server should end the stream once it has answered";
  std::vector<json> lines;
  for (std::size_t begin = 0, nl; (nl = got.find('\n', begin)) != std::string::npos; begin = nl + 1)
    lines.push_back(json::parse(got.substr(begin, nl - begin)));
  ASSERT_EQ(lines.size(), 3U) << got.size() << " bytes";
  EXPECT_EQ(lines[0]["method"], "hello");
  EXPECT_EQ(lines[1]["id"], 2);
  EXPECT_EQ(lines[1]["result"]["pad"].get<std::string>().size(), 300000U);
  EXPECT_EQ(lines[2]["id"], 1);
  EXPECT_EQ(lines[2]["result"]["later"], true);
}

// A subscriber whose input ended is kept while it still reads (a shut sending side, as socat's),
// and let go once it is gone (a stopped `coverctl tail`) with no event to write: an idle daemon
// writes none, and gone subscribers held their slots until every client was refused.
TEST_F(ServerTest, AGoneSubscriberFreesItsSlotWithoutAnEventAndAHalfClosedOneStays) {
  const auto clients = [this] { return on_io([this] { return server_->stats().clients; }); };
  const auto wait_clients = [&](std::size_t n) {
    for (int i = 0; i < 150 && clients() != n; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return clients();
  };
  RpcClient gone(path_);
  gone.next();
  ASSERT_EQ(testing::error_code(gone.call("subscribe", {{"topics", {"run"}}})), 0);
  RpcClient half(path_);
  half.next();
  ASSERT_EQ(testing::error_code(half.call("subscribe", {{"topics", {"run"}}})), 0);
  ASSERT_EQ(::shutdown(half.fd(), SHUT_WR), 0);
  ASSERT_EQ(wait_clients(2), 2U);
  gone.close();
  EXPECT_EQ(wait_clients(1), 1U) << "the gone subscriber still holds its slot";
  on_io([this] {
    server_->publish(Topic::run, "run", {{"state", "finished"}});
    return 0;
  });
  const auto event = half.next(std::chrono::seconds(5));
  ASSERT_TRUE(event) << "the half-closed subscriber was dropped";
  EXPECT_EQ((*event)["method"], "run");
  EXPECT_EQ(clients(), 1U);
}

TEST_F(ServerTest, ASlowSubscriberLosesOldMetricsAndNeverBlocksThePublisher) {
  RpcClient slow(path_);
  slow.next();
  slow.call("subscribe", {{"topics", {"metrics", "run"}}});
  RpcClient quick(path_);
  quick.next();
  quick.call("subscribe", {{"topics", {"run"}}});
  const std::string padding(2000, 'x');
  // 4000 events of 2 kB: far more than the socket buffer and the 64-line queue hold.
  const auto t0 = std::chrono::steady_clock::now();
  const auto worst_us = on_io([&] {
    double worst = 0;
    for (int i = 1; i <= 4000; ++i) {
      const auto a = std::chrono::steady_clock::now();
      server_->publish(Topic::metrics, "metrics", {{"seq", i}, {"pad", padding}});
      worst = std::max(
          worst,
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - a).count());
    }
    server_->publish(Topic::run, "run", {{"seq", 4001}, {"state", "finished"}});
    return worst;
  });
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const auto stats = on_io([&] { return server_->stats(); });
  EXPECT_GT(stats.dropped, 3000u);
  EXPECT_EQ(stats.disconnected, 0u);
  // Per publish, on average: a few microseconds (one enqueue per client, never a wait). A
  // publish that waited for the reader would never return: under a sanitizer, where the time is
  // the instrumentation's and the machine's (0.54 ms once under ASan), returning is the check.
  if (!coverd::testing::kSanitized) {
    EXPECT_LT(total_ms / 4000, 0.5);
  }
  std::printf(
      "4000 publishes to a client that does not read: %.1f ms in all, worst %.0f us, "
      "%llu dropped\n",
      total_ms, worst_us, static_cast<unsigned long long>(stats.dropped));
  // The quick client got its run event; the slow one, once it reads, gets the newest metrics
  // and the run event (never dropped), in seq order.
  EXPECT_TRUE(quick.next_event("run", std::chrono::seconds(5)));
  std::int64_t last = 0;
  bool got_run = false;
  while (auto m = slow.next(std::chrono::milliseconds(500))) {
    const std::int64_t seq = (*m)["params"]["seq"];
    EXPECT_GT(seq, last);
    last = seq;
    got_run = got_run || (*m)["method"] == "run";
  }
  EXPECT_TRUE(got_run);
  EXPECT_EQ(last, 4001);
}

TEST_F(ServerTest, AClientThatReadsNothingAtAllIsDisconnected) {
  RpcClient stuck(path_);
  stuck.call("subscribe", {{"topics", {"run"}}});
  const std::string padding(4000, 'x');
  on_io([&] {
    for (int i = 0; i < 2000; ++i) server_->publish(Topic::run, "run", {{"pad", padding}});
    return 0;
  });
  for (int i = 0; i < 50 && on_io([&] { return server_->stats().disconnected; }) == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(on_io([&] { return server_->stats().disconnected; }), 1u);
  EXPECT_EQ(on_io([&] { return server_->stats().clients; }), 0u);
}

class StuckServerTest : public ServerTest {
 protected:
  void SetUp() override {
    // Long beside the two bursts: under a sanitizer on a loaded machine they took long enough
    // to outlast 200 ms, and the slow client's queue, full since the first, was judged stuck too.
    stuck_after_ = std::chrono::milliseconds(2000);
    ServerTest::SetUp();
  }
};

TEST_F(StuckServerTest, ASubscriberThatNeverReadsIsDroppedOnceItsQueueStaysFull) {
  RpcClient stuck(path_);
  stuck.call("subscribe", {{"topics", {"metrics"}}});
  RpcClient slow(path_);
  slow.call("subscribe", {{"topics", {"metrics"}}});
  const std::string padding(2000, 'x');
  // The events are made before they are handed over, so that a burst takes the server's time
  // only: a burst longer than stuck_after would find the slow client's queue stuck too.
  const auto burst = [&](int from) {
    std::vector<json> events;
    for (int i = from; i < from + 500; ++i) events.push_back({{"seq", i}, {"pad", padding}});
    on_io([&] {
      for (const auto& e : events) server_->publish(Topic::metrics, "metrics", e);
      return 0;
    });
  };
  // The first burst fills the socket buffers (writes complete until they are full), the second
  // the queues: metrics dropped, nobody disconnected yet.
  burst(0);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  burst(500);
  EXPECT_EQ(on_io([&] { return server_->stats().disconnected; }), 0u);
  // The slow client reads what it was sent; the stuck one reads nothing.
  int read = 0;
  while (slow.next(std::chrono::milliseconds(300))) ++read;
  EXPECT_GT(read, 10);
  std::this_thread::sleep_for(stuck_after_);
  burst(1000);  // the stuck queue has been full longer than stuck_after
  for (int i = 0; i < 50 && on_io([&] { return server_->stats().clients; }) > 1; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto stats = on_io([&] { return server_->stats(); });
  EXPECT_EQ(stats.disconnected, 1u);
  EXPECT_EQ(stats.clients, 1u);
  EXPECT_TRUE(slow.next(std::chrono::seconds(2)));  // the slow one still gets metrics
}

TEST_F(ServerTest, IntervalThrottlesMetricsPerClient) {
  RpcClient c(path_);
  c.next();
  c.call("subscribe", {{"topics", {"metrics"}}, {"interval_ms", 100000}});
  on_io([&] {
    for (int i = 1; i <= 10; ++i) server_->publish(Topic::metrics, "metrics", {{"seq", i}});
    return 0;
  });
  const auto first = c.next(std::chrono::seconds(2));
  ASSERT_TRUE(first);
  EXPECT_EQ((*first)["params"]["seq"], 1);
  EXPECT_FALSE(c.next(std::chrono::milliseconds(200)));
}

TEST_F(ServerTest, ALiveSocketIsNotTakenOver) {
  ControlServer other(io_.get_executor(), handler_, {});
  EXPECT_THROW(other.listen(path_, std::nullopt), std::system_error);
}

}  // namespace
}  // namespace coverd::daemon
