// The HTTP listener's pure parts: the outbound queue both servers share, the Prometheus
// writer, the token.

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "daemon/service/http_server.hpp"
#include "daemon/service/outbound_queue.hpp"
#include "daemon/service/prometheus.hpp"

namespace coverd::daemon {
namespace {

using namespace std::chrono_literals;

std::shared_ptr<const std::string> item(const std::string& s) {
  return std::make_shared<const std::string>(s);
}

TEST(OutboundQueue, AFullQueueDropsItsOldestDroppableItem) {
  OutboundQueue q(3, 10s);
  EXPECT_EQ(q.push(item("answer"), false, false), OutboundQueue::Push::queued);
  EXPECT_EQ(q.push(item("m1"), true, false), OutboundQueue::Push::queued);
  EXPECT_EQ(q.push(item("m2"), true, false), OutboundQueue::Push::queued);
  EXPECT_EQ(q.push(item("run"), false, false), OutboundQueue::Push::dropped_one);
  ASSERT_EQ(q.size(), 3u);
  EXPECT_EQ(*q.front(), "answer");
  q.pop_written();
  EXPECT_EQ(*q.front(), "m2");  // m1 was the oldest metrics event
}

TEST(OutboundQueue, TheItemBeingWrittenStays) {
  OutboundQueue q(2, 10s);
  q.push(item("m1"), true, false);
  q.push(item("m2"), true, true);
  EXPECT_EQ(q.push(item("m3"), true, true), OutboundQueue::Push::dropped_one);
  EXPECT_EQ(*q.front(), "m1");  // in flight: m2 went instead
  q.pop_written();
  EXPECT_EQ(*q.front(), "m3");
}

TEST(OutboundQueue, NothingToDropOrStuckTooLongIsAnOverflow) {
  OutboundQueue q(2, 10s);
  q.push(item("a"), false, false);
  q.push(item("b"), false, false);
  EXPECT_EQ(q.push(item("c"), false, false), OutboundQueue::Push::overflow);
  EXPECT_EQ(q.size(), 2u);

  OutboundQueue slow(2, 10s);
  const auto t0 = OutboundQueue::Clock::now();
  slow.push(item("m1"), true, false, t0);
  slow.push(item("m2"), true, false, t0);
  EXPECT_EQ(slow.push(item("m3"), true, false, t0), OutboundQueue::Push::dropped_one);
  EXPECT_EQ(slow.push(item("m4"), true, false, t0 + 9s), OutboundQueue::Push::dropped_one);
  EXPECT_EQ(slow.push(item("m5"), true, false, t0 + 10s), OutboundQueue::Push::overflow);
  // A write in between shows the client reads: the clock starts again.
  OutboundQueue reading(2, 10s);
  reading.push(item("m1"), true, false, t0);
  reading.push(item("m2"), true, false, t0);
  reading.push(item("m3"), true, false, t0);
  reading.pop_written();
  reading.push(item("m4"), true, false, t0 + 9s);
  EXPECT_EQ(reading.push(item("m5"), true, false, t0 + 12s), OutboundQueue::Push::dropped_one);
}

// A client that asks for maps without reading the answers: the queue is bounded in bytes, not
// only in lines, and makes room by dropping as many metrics events as it takes.
TEST(OutboundQueue, BytesAreBoundedAsWellAsItems) {
  OutboundQueue q(256, 10s, 100);
  EXPECT_EQ(q.push(item(std::string(150, 'a')), false, false), OutboundQueue::Push::queued)
      << "an item alone is taken whatever its size";
  EXPECT_EQ(q.push(item("m"), true, true), OutboundQueue::Push::overflow);
  q.pop_written();
  EXPECT_EQ(q.bytes(), 0u);
  for (int i = 0; i < 6; ++i) q.push(item(std::string(10, 'm')), true, false);
  EXPECT_EQ(q.push(item(std::string(55, 'r')), false, false), OutboundQueue::Push::dropped_one);
  EXPECT_EQ(q.dropped_by_last_push(), 2u);
  EXPECT_EQ(q.size(), 5u);
  EXPECT_EQ(q.bytes(), 95u);
  EXPECT_EQ(q.push(item(std::string(60, 'r')), false, false), OutboundQueue::Push::overflow);
  EXPECT_LE(q.bytes(), 100u);
}

TEST(Prometheus, WritesFamiliesSamplesAndEscapedLabels) {
  Exposition x;
  x.family("coverd_link_up", "gauge", "1 when up.\nSecond line \\ here.");
  x.sample("coverd_link_up", 1, {{"link", "serial"}});
  x.sample("coverd_link_up", 0, {{"link", "a \"quoted\"\\path\nnext"}, {"b", ""}});
  EXPECT_EQ(x.text(),
            "# HELP coverd_link_up 1 when up.\\nSecond line \\\\ here.\n"
            "# TYPE coverd_link_up gauge\n"
            "coverd_link_up{link=\"serial\"} 1\n"
            "coverd_link_up{link=\"a \\\"quoted\\\"\\\\path\\nnext\",b=\"\"} 0\n");
}

TEST(Prometheus, NumbersReadBackExactly) {
  EXPECT_EQ(prometheus_number(0.0005), "0.0005");
  EXPECT_EQ(prometheus_number(42), "42");
  EXPECT_EQ(prometheus_number(HUGE_VAL), "+Inf");
  EXPECT_EQ(prometheus_number(-HUGE_VAL), "-Inf");
  EXPECT_EQ(prometheus_number(std::nan("")), "NaN");
  for (const double v : {0.1, 1.0 / 3.0, 6.589813052483325, 1e-12, 123456789.125})
    EXPECT_EQ(std::stod(prometheus_number(v)), v);
}

TEST(Prometheus, HistogramBucketsAreCumulative) {
  Histogram h({0.01, 0.001, 0.1});  // any order: kept sorted
  for (const double v : {0.0005, 0.001, 0.002, 0.05, 0.5}) h.observe(v);
  Exposition x;
  x.histogram("d_seconds", "Durations.", h);
  EXPECT_EQ(x.text(),
            "# HELP d_seconds Durations.\n"
            "# TYPE d_seconds histogram\n"
            "d_seconds_bucket{le=\"0.001\"} 2\n"  // le is inclusive
            "d_seconds_bucket{le=\"0.01\"} 3\n"
            "d_seconds_bucket{le=\"0.1\"} 4\n"
            "d_seconds_bucket{le=\"+Inf\"} 5\n"
            "d_seconds_sum 0.5535\n"
            "d_seconds_count 5\n");
}

TEST(HttpToken, IsFreshRandomHex) {
  std::set<std::string> seen;
  for (int i = 0; i < 100; ++i) {
    const std::string t = random_token();
    EXPECT_EQ(t.size(), 32u);
    EXPECT_EQ(t.find_first_not_of("0123456789abcdef"), std::string::npos);
    seen.insert(t);
  }
  EXPECT_EQ(seen.size(), 100u);
}

TEST(Dashboard, ThePageIsBuiltIn) {
  const std::string_view page = dashboard_page();
  EXPECT_EQ(page.substr(0, 15), "<!doctype html>");
  EXPECT_NE(page.find("</html>"), std::string_view::npos);
}

}  // namespace
}  // namespace coverd::daemon
