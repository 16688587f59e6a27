// Hostile input on the control socket of a running coverd daemon (issue 6, PRODUCT.md "Control
// socket"): a table of malformed requests, each with the answer JSON-RPC 2.0 and PRODUCT.md
// specify (an error with its code, class and id; nothing for a notification; a close for a line
// over 64 KiB), after each of which a new client is still greeted and served. Then the idle
// timeout before a client's first request (control.idle_timeout_ms).

#include <gtest/gtest.h>
#include <sys/socket.h>

#include <optional>
#include <string>
#include <vector>

#include "daemon/daemon_fixture.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;

// What a row's line must get.
enum class Expect {
  error,             // an error answer with `code`, `cls` and `id`
  result,            // a result answer with `id`
  nothing,           // no answer: the next request on the same connection is answered first
  error_then_close,  // an error answer, then the daemon closes the connection
  close,             // no answer, the daemon closes the connection
};

struct Row {
  std::string name;
  std::string line;  // sent as is, then "\n" unless `newline` is false
  Expect expect = Expect::error;
  int code = 0;
  std::string cls;
  json id = nullptr;  // the id the answer must carry
  bool newline = true;
};

std::string request(const std::string& id, const std::string& method,
                    const std::string& params = "") {
  std::string r = R"({"jsonrpc":"2.0","id":)" + id + R"(,"method":")" + method + '"';
  if (!params.empty()) r += R"(,"params":)" + params;
  return r + "}";
}

std::string status_request_of_size(std::size_t size) {
  const std::string head = R"({"jsonrpc":"2.0","id":1,"method":"status","params":{"pad":")";
  const std::string tail = "\"}}";
  return head + std::string(size - head.size() - tail.size(), 'a') + tail;
}

Row error(std::string name, std::string line, int code, std::string cls, json id = nullptr) {
  return {std::move(name), std::move(line), Expect::error, code,
          std::move(cls),  std::move(id),   true};
}

Row result(std::string name, std::string line, json id) {
  return {std::move(name), std::move(line), Expect::result, 0, "", std::move(id), true};
}

Row nothing(std::string name, std::string line) {
  return {std::move(name), std::move(line), Expect::nothing, 0, "", nullptr};
}

constexpr int kParse = -32700;
constexpr int kInvalid = -32600;
constexpr int kMethod = -32601;
constexpr int kParams = -32602;

std::vector<Row> rows() {
  const std::string deep_params = std::string(40, '[') + std::string(40, ']');
  std::vector<Row> r = {
      // Not JSON.
      error("not_json", "this is not json", kParse, "parse_error"),
      error("truncated_object", R"({"jsonrpc":"2.0","id":1,"method":"status")", kParse,
            "parse_error"),
      error("trailing_garbage", request("1", "status") + " x", kParse, "parse_error"),
      error("whitespace_only", "   \t ", kParse, "parse_error"),
      error("nul_byte", std::string(R"({"jsonrpc":"2.0",)") + '\0' + R"("id":1})", kParse,
            "parse_error"),
      error("single_quotes", "{'jsonrpc':'2.0','id':1,'method':'status'}", kParse, "parse_error"),
      // JSON that is not an object.
      error("array", "[1,2]", kInvalid, "invalid_request"),
      error("empty_batch", "[]", kInvalid, "invalid_request"),
      error("batch_not_supported", "[" + request("1", "status") + "]", kInvalid, "invalid_request"),
      error("number", "42", kInvalid, "invalid_request"),
      error("string", R"("status")", kInvalid, "invalid_request"),
      error("null", "null", kInvalid, "invalid_request"),
      error("boolean", "true", kInvalid, "invalid_request"),
      // Wrong jsonrpc: the id is still readable, so the answer carries it.
      error("jsonrpc_missing", R"({"id":1,"method":"status"})", kInvalid, "invalid_request", 1),
      error("jsonrpc_1_0", R"({"jsonrpc":"1.0","id":1,"method":"status"})", kInvalid,
            "invalid_request", 1),
      error("jsonrpc_number", R"({"jsonrpc":2,"id":1,"method":"status"})", kInvalid,
            "invalid_request", 1),
      error("jsonrpc_padded", R"({"jsonrpc":"2.0 ","id":"x","method":"status"})", kInvalid,
            "invalid_request", "x"),
      // id: a string, a number (a fraction too: "SHOULD NOT", not "MUST NOT") or null is
      // answered with; an object, an array or a boolean is no id, answered with null.
      error("id_object", request(R"({"a":1})", "status"), kInvalid, "invalid_request"),
      error("id_array", request("[1]", "status"), kInvalid, "invalid_request"),
      error("id_bool", request("true", "status"), kInvalid, "invalid_request"),
      result("id_float", request("1.5", "status"), 1.5),
      result("id_negative", request("-7", "status"), -7),
      result("id_null", request("null", "status"), nullptr),
      result("id_string", request(R"("abc")", "status"), "abc"),
      result("id_beyond_uint64", request("18446744073709551617", "status"),
             json::parse("18446744073709551617")),
      // No id: a notification, never answered, whatever it asks.
      nothing("notification", R"({"jsonrpc":"2.0","method":"status"})"),
      nothing("notification_unknown_method", R"({"jsonrpc":"2.0","method":"frobnicate"})"),
      nothing("notification_bad_params",
              R"({"jsonrpc":"2.0","method":"subscribe","params":{"topics":7}})"),
      // method.
      error("method_missing", R"({"jsonrpc":"2.0","id":1})", kInvalid, "invalid_request", 1),
      error("method_number", R"({"jsonrpc":"2.0","id":1,"method":5})", kInvalid, "invalid_request",
            1),
      error("method_unknown", request("1", "frobnicate"), kMethod, "method_not_found", 1),
      error("method_hello", request("1", "hello"), kMethod, "method_not_found", 1),
      error("method_case", request("1", "STATUS"), kMethod, "method_not_found", 1),
      // params of the wrong type.
      error("params_string", request("1", "status", R"("x")"), kInvalid, "invalid_request", 1),
      error("params_number", request("1", "status", "5"), kInvalid, "invalid_request", 1),
      error("params_array", request("1", "start", R"(["name"])"), kParams, "invalid_params", 1),
      error("start_name_number", request("1", "start", R"({"name":5})"), kParams, "invalid_params",
            1),
      error("start_name_too_long",
            request("1", "start", R"({"name":")" + std::string(201, 'n') + "\"}"), kParams,
            "invalid_params", 1),
      error("subscribe_topics_string", request("1", "subscribe", R"({"topics":"metrics"})"),
            kParams, "invalid_params", 1),
      error("subscribe_topics_number", request("1", "subscribe", R"({"topics":[1]})"), kParams,
            "invalid_params", 1),
      error("subscribe_topic_unknown", request("1", "subscribe", R"({"topics":["weather"]})"),
            kParams, "invalid_params", 1),
      error("subscribe_interval_string", request("1", "subscribe", R"({"interval_ms":"100"})"),
            kParams, "invalid_params", 1),
      error("subscribe_interval_fraction", request("1", "subscribe", R"({"interval_ms":1.5})"),
            kParams, "invalid_params", 1),
      error("subscribe_interval_negative", request("1", "subscribe", R"({"interval_ms":-1})"),
            kParams, "invalid_params", 1),
      error("unsubscribe_topics_number", request("1", "unsubscribe", R"({"topics":5})"), kParams,
            "invalid_params", 1),
      // Huge numbers: beyond a double the text cannot be read at all (-32700); beyond the
      // integers, interval_ms is no integer (-32602).
      error("interval_1e400", request("1", "subscribe", R"({"interval_ms":1e400})"), kParse,
            "parse_error"),
      error("id_1e400", request("1e400", "status"), kParse, "parse_error"),
      error("interval_2_pow_64_plus_1",
            request("1", "subscribe", R"({"interval_ms":18446744073709551617})"), kParams,
            "invalid_params", 1),
      error("interval_uint64_max",
            request("1", "subscribe", R"({"interval_ms":18446744073709551615})"), kParams,
            "invalid_params", 1),
      error("interval_below_int64_min",
            request("1", "subscribe", R"({"interval_ms":-9223372036854775809})"), kParams,
            "invalid_params", 1),
      // Deep nesting: refused past 32 levels without recursion; the connection stays open.
      error("params_40_deep", request("1", "status", R"({"a":)" + deep_params + "}"), kInvalid,
            "too_deep"),
      error("nested_30000_closed", std::string(30000, '[') + std::string(30000, ']'), kInvalid,
            "too_deep"),
      error("nested_30000_open", std::string(30000, '['), kParse, "parse_error"),
      // Invalid UTF-8 (and invalid Unicode escapes) are parse errors; the answer, which quotes
      // some of the input, is still valid UTF-8 (RpcClient::next would throw otherwise).
      error("utf8_invalid_in_string",
            request("1",
                    "st\xff"
                    "atus"),
            kParse, "parse_error"),
      error("utf8_bare", "\xff\xfe\xfd", kParse, "parse_error"),
      error("utf8_overlong", request("\"\xc0\xaf\"", "status"), kParse, "parse_error"),
      error("utf8_truncated", request("1", "status", "{\"x\":\"\xe2\x82\"}"), kParse,
            "parse_error"),
      error("lone_surrogate_escape", request(R"("\ud800")", "status"), kParse, "parse_error"),
      error("utf8_valid_unknown_method", request("1", "st\xc3\xa4tus"), kMethod, "method_not_found",
            1),
      result("utf8_valid_in_params", request("2", "status", "{\"x\":\"\xe6\xbc\xa2\"}"), 2),
      result("crlf", request("3", "status") + "\r", 3),
      // The 64 KiB limit, the newline not counted.
      result("line_of_64_kib", status_request_of_size(64 * 1024), 1),
      result("line_of_64_kib_and_a_cr", status_request_of_size(64 * 1024) + "\r", 1),
  };
  r.push_back({"line_over_64_kib", status_request_of_size(64 * 1024 + 1), Expect::error_then_close,
               kInvalid, "line_too_long", nullptr, true});
  r.push_back({"line_of_70_kib_no_newline_yet", status_request_of_size(70 * 1024),
               Expect::error_then_close, kInvalid, "line_too_long", nullptr, false});
  r.push_back({"nested_100000", std::string(100000, '['), Expect::error_then_close, kInvalid,
               "line_too_long", nullptr, true});
  // A request cut short by the client's close is no request: nothing is answered.
  r.push_back(
      {"no_newline_then_close", request("1", "status"), Expect::close, 0, "", nullptr, false});
  return r;
}

// The next line that is not a notification (hello, events), or nullopt on a close/timeout.
std::optional<json> next_answer(RpcClient& c) {
  std::optional<json> m;
  while ((m = c.next(std::chrono::seconds(5))) && !m->contains("id")) {
  }
  return m;
}

// The client's own write may fail once the daemon has closed: what the daemon sent counts.
void send_ignoring_close(RpcClient& c, const std::string& bytes) {
  try {
    c.send_raw(bytes);
  } catch (const std::runtime_error&) {
  }
}

void expect_error(const std::optional<json>& answer, const Row& row) {
  ASSERT_TRUE(answer) << "no answer";
  ASSERT_TRUE(answer->contains("error")) << answer->dump();
  EXPECT_EQ((*answer)["jsonrpc"], "2.0");
  EXPECT_EQ((*answer)["error"]["code"], row.code) << answer->dump();
  EXPECT_EQ((*answer)["error"]["data"]["class"], row.cls) << answer->dump();
  EXPECT_FALSE((*answer)["error"]["message"].get<std::string>().empty());
  EXPECT_EQ((*answer)["id"], row.id) << answer->dump();
}

// One row on a connection of its own, then a new client: greeted, and its status answered.
void check_row(const std::string& socket, const Row& row) {
  {
    RpcClient c(socket);
    ASSERT_TRUE(c.next_event("hello", std::chrono::seconds(5)));
    send_ignoring_close(c, row.line + (row.newline ? "\n" : ""));
    switch (row.expect) {
      case Expect::error:
        expect_error(next_answer(c), row);
        EXPECT_EQ(c.call("status")["result"]["daemon"], "coverd");  // the connection lives on
        break;
      case Expect::result: {
        const auto answer = next_answer(c);
        ASSERT_TRUE(answer);
        EXPECT_FALSE(answer->contains("error")) << answer->dump();
        EXPECT_EQ((*answer)["result"]["daemon"], "coverd");
        EXPECT_EQ((*answer)["id"], row.id);
        break;
      }
      case Expect::nothing: {
        c.send_raw(request("\"after\"", "status") + "\n");
        const auto answer = next_answer(c);
        ASSERT_TRUE(answer);
        EXPECT_EQ((*answer)["id"], "after") << "the notification was answered: " << answer->dump();
        break;
      }
      case Expect::error_then_close:
        expect_error(next_answer(c), row);
        EXPECT_FALSE(c.next(std::chrono::seconds(5)));
        EXPECT_TRUE(c.closed());
        break;
      case Expect::close:
        ASSERT_EQ(::shutdown(c.fd(), SHUT_WR), 0);
        EXPECT_FALSE(next_answer(c));
        EXPECT_TRUE(c.closed());
        break;
    }
  }
  RpcClient next(socket);
  ASSERT_TRUE(next.next_event("hello", std::chrono::seconds(5)));
  const json status = next.call("status");
  EXPECT_EQ(status["result"]["daemon"], "coverd") << status.dump();
  EXPECT_EQ(status["result"]["state"], "idle");
}

// One daemon for the whole table: a row costs a few milliseconds, a daemon start a second.
TEST(HostileInput, EachMalformedRequestGetsItsAnswerAndTheNextClientIsServed) {
  TempDir dir;
  Daemon daemon(write_config(dir, DaemonSetup{}), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient first(daemon.socket);
  wait_serial_up(first);
  for (const Row& row : rows()) {
    SCOPED_TRACE(row.name);
    check_row(daemon.socket, row);
  }
  EXPECT_EQ(daemon.stop(SIGTERM), 0);  // and it exits cleanly after all that
}

// --- idle timeout before the first request -----------------------------------------------------

// Long enough that a test client slowed by a loaded machine (the sanitizer builds on 2 cores)
// sends its first request in time; short enough for the closes to come quickly.
constexpr int kIdleMs = 1000;

class IdleTimeout : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    const std::string config = write_config(*dir_, DaemonSetup{});
    json doc = read_json(config);
    doc["control"]["idle_timeout_ms"] = kIdleMs;
    std::ofstream(config) << doc.dump(2);
    daemon_ = new Daemon(config, *dir_ / "control.sock");
    ASSERT_TRUE(daemon_->running);
  }
  static void TearDownTestSuite() {
    delete daemon_;
    delete dir_;
  }
  // The idle-timeout error, then the close, well within a generous deadline.
  static void expect_closed_for_idling(RpcClient& c) {
    const auto answer = next_answer(c);
    ASSERT_TRUE(answer) << "not closed for idling";
    EXPECT_EQ((*answer)["error"]["code"], kInvalid) << answer->dump();
    EXPECT_EQ((*answer)["error"]["data"]["class"], "idle_timeout") << answer->dump();
    EXPECT_FALSE(c.next(std::chrono::seconds(5)));
    EXPECT_TRUE(c.closed());
  }
  static inline TempDir* dir_ = nullptr;
  static inline Daemon* daemon_ = nullptr;
};

TEST_F(IdleTimeout, AClientThatSendsNothingIsClosed) {
  const auto closed_so_far = [] {
    RpcClient asker(daemon_->socket);
    return asker.call("status")["result"]["idle_closed"].get<int>();
  };
  const int before = closed_so_far();
  RpcClient c(daemon_->socket);
  ASSERT_TRUE(c.next_event("hello", std::chrono::seconds(5)));
  expect_closed_for_idling(c);
  EXPECT_EQ(closed_so_far(), before + 1);  // status counts the clients closed for idling
}

TEST_F(IdleTimeout, APartialLineIsNoRequest) {
  RpcClient c(daemon_->socket);
  c.send_raw(R"({"jsonrpc":"2.0","id":1,"meth)");
  expect_closed_for_idling(c);
}

TEST_F(IdleTimeout, InvalidLinesAreNoRequest) {
  RpcClient c(daemon_->socket);
  c.send_raw("not json\n");
  const auto answer = next_answer(c);
  ASSERT_TRUE(answer);
  EXPECT_EQ((*answer)["error"]["code"], kParse);
  expect_closed_for_idling(c);
}

TEST_F(IdleTimeout, AfterOneRequestAClientMayStaySilent) {
  RpcClient subscriber(daemon_->socket);
  EXPECT_EQ(error_code(subscriber.call("subscribe", {{"topics", {"run"}}})), 0);
  // An idle client opened at the same time is gone long before the subscriber is asked again.
  RpcClient idle(daemon_->socket);
  expect_closed_for_idling(idle);
  std::this_thread::sleep_for(std::chrono::milliseconds(2 * kIdleMs));
  EXPECT_EQ(subscriber.call("status")["result"]["daemon"], "coverd");
  EXPECT_FALSE(subscriber.closed());
}

}  // namespace
}  // namespace coverd::testing
