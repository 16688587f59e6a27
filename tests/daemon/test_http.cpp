// The HTTP listener of coverd daemon (http.listen, issue 7): the page, /events, /map.png,
// /metrics in the Prometheus text format, the token that start and stop need, and its limits.
// The page in a real browser is in test_dashboard.cpp.

#include <gtest/gtest.h>
#include <sys/socket.h>

#include <cmath>
#include <regex>
#include <set>

#include "daemon/daemon_fixture.hpp"
#include "daemon/http_client.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;

constexpr const char* kToken = "test-token-0123456789";
const std::string kBearer = std::string("Authorization: Bearer ") + kToken;

// ---- The Prometheus text exposition format (0.0.4), read strictly --------------------------

struct Sample {
  std::string name;
  std::map<std::string, std::string> labels;
  double value = 0.0;
};

struct Exposition {
  std::map<std::string, std::string> types;  // family -> type
  std::map<std::string, std::string> helps;
  std::vector<Sample> samples;
  std::vector<std::string> errors;  // "line N: what"

  std::optional<double> value(const std::string& name,
                              const std::map<std::string, std::string>& labels = {}) const {
    for (const auto& s : samples)
      if (s.name == name && s.labels == labels) return s.value;
    return std::nullopt;
  }
};

// The family a sample belongs to: histograms add _bucket, _sum and _count.
std::string family_of(const std::string& name, const std::map<std::string, std::string>& types) {
  for (const char* suffix : {"_bucket", "_sum", "_count"}) {
    const std::string s = suffix;
    if (name.size() > s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0) {
      const std::string base = name.substr(0, name.size() - s.size());
      const auto it = types.find(base);
      if (it != types.end() && (it->second == "histogram" || it->second == "summary")) return base;
    }
  }
  return name;
}

std::optional<double> parse_value(const std::string& text) {
  if (text == "+Inf") return HUGE_VAL;
  if (text == "-Inf") return -HUGE_VAL;
  if (text == "NaN") return std::nan("");
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0') return std::nullopt;
  return v;
}

Exposition parse_exposition(const std::string& text) {
  Exposition x;
  static const std::regex name_re("[a-zA-Z_:][a-zA-Z0-9_:]*");
  static const std::regex label_re("[a-zA-Z_][a-zA-Z0-9_]*");
  std::set<std::string> seen_series;
  std::set<std::string> closed_families;  // families whose samples ended: no more may follow
  std::string current_family;
  int n = 0;
  std::size_t begin = 0;
  if (text.empty() || text.back() != '\n') x.errors.push_back("the text must end in a newline");
  while (begin < text.size()) {
    std::size_t nl = text.find('\n', begin);
    if (nl == std::string::npos) nl = text.size();
    const std::string line = text.substr(begin, nl - begin);
    begin = nl + 1;
    ++n;
    auto error = [&](const std::string& what) {
      x.errors.push_back("line " + std::to_string(n) + ": " + what + ": " + line);
    };
    if (line.empty()) continue;
    if (line[0] == '#') {
      std::istringstream in(line.substr(1));
      std::string keyword, name;
      in >> keyword >> name;
      if (keyword != "HELP" && keyword != "TYPE") continue;  // other comments are allowed
      if (!std::regex_match(name, name_re)) error("bad metric name in " + keyword);
      std::string rest;
      std::getline(in, rest);
      if (!rest.empty() && rest[0] == ' ') rest.erase(0, 1);
      if (keyword == "TYPE") {
        static const std::set<std::string> kTypes{"counter", "gauge", "histogram", "summary",
                                                  "untyped"};
        if (!kTypes.count(rest)) error("unknown type");
        if (x.types.count(name)) error("a second TYPE line");
        if (closed_families.count(name) || name == current_family)
          error("TYPE after the family's samples");
        x.types[name] = rest;
      } else {
        if (x.helps.count(name)) error("a second HELP line");
        x.helps[name] = rest;
      }
      continue;
    }
    // name{label="value",...} value [timestamp]
    Sample s;
    std::size_t i = 0;
    while (i < line.size() && line[i] != '{' && line[i] != ' ') ++i;
    s.name = line.substr(0, i);
    if (!std::regex_match(s.name, name_re)) error("bad metric name");
    if (i < line.size() && line[i] == '{') {
      ++i;
      while (i < line.size() && line[i] != '}') {
        const std::size_t eq = line.find('=', i);
        if (eq == std::string::npos || eq + 1 >= line.size() || line[eq + 1] != '"') {
          error("bad label");
          break;
        }
        const std::string label = line.substr(i, eq - i);
        if (!std::regex_match(label, label_re)) error("bad label name");
        std::string value;
        std::size_t j = eq + 2;
        for (; j < line.size() && line[j] != '"'; ++j) {
          if (line[j] == '\\' && j + 1 < line.size()) {
            const char e = line[++j];
            if (e == 'n')
              value += '\n';
            else if (e == '\\' || e == '"')
              value += e;
            else
              error("bad escape in a label value");
          } else {
            value += line[j];
          }
        }
        if (j >= line.size()) {
          error("unterminated label value");
          break;
        }
        if (s.labels.count(label)) error("a label twice");
        s.labels[label] = value;
        i = j + 1;
        if (i < line.size() && line[i] == ',') ++i;
      }
      if (i >= line.size()) {
        error("labels not closed");
        continue;
      }
      ++i;
    }
    if (i >= line.size() || line[i] != ' ') {
      error("no value");
      continue;
    }
    std::istringstream in(line.substr(i + 1));
    std::string value_text, timestamp;
    in >> value_text >> timestamp;
    const auto v = parse_value(value_text);
    if (!v) error("bad value");
    s.value = v.value_or(0.0);
    const std::string family = family_of(s.name, x.types);
    if (!x.types.count(family)) error("a sample before its TYPE");
    if (family != current_family) {
      if (closed_families.count(family)) error("the family's samples are not together");
      if (!current_family.empty()) closed_families.insert(current_family);
      current_family = family;
    }
    std::string series = s.name;
    for (const auto& [k, val] : s.labels) series += "," + k + "=" + val;
    if (!seen_series.insert(series).second) error("the same series twice");
    x.samples.push_back(s);
  }
  // Histograms: le ascending, buckets cumulative, the +Inf one equal to _count.
  for (const auto& [family, type] : x.types) {
    if (type != "histogram") continue;
    double last_le = -HUGE_VAL, last_count = 0.0;
    bool inf = false;
    for (const auto& s : x.samples) {
      if (s.name != family + "_bucket") continue;
      const auto le = s.labels.count("le") ? parse_value(s.labels.at("le")) : std::nullopt;
      if (!le) {
        x.errors.push_back(family + ": a bucket without a number in le");
        continue;
      }
      if (*le <= last_le) x.errors.push_back(family + ": le not ascending");
      if (s.value < last_count) x.errors.push_back(family + ": buckets not cumulative");
      last_le = *le;
      last_count = s.value;
      inf = std::isinf(*le);
    }
    if (!inf) x.errors.push_back(family + ": no le=\"+Inf\" bucket");
    const auto count = x.value(family + "_count");
    if (!count || *count != last_count) x.errors.push_back(family + ": +Inf bucket != _count");
    if (!x.value(family + "_sum")) x.errors.push_back(family + ": no _sum");
  }
  return x;
}

TEST(PrometheusParser, CatchesWhatTheFormatForbids) {
  // The reader above is the test's judge: it must reject what a scraper rejects.
  EXPECT_TRUE(parse_exposition("# TYPE a gauge\na 1\n").errors.empty());
  EXPECT_FALSE(parse_exposition("a 1\n").errors.empty());  // no TYPE
  EXPECT_FALSE(parse_exposition("# TYPE a gauge\na{x=\"1} 1\n").errors.empty());
  EXPECT_FALSE(parse_exposition("# TYPE a gauge\na one\n").errors.empty());
  EXPECT_FALSE(parse_exposition("# TYPE a gauge\na 1\na 2\n").errors.empty());
  EXPECT_FALSE(parse_exposition("# TYPE 1a gauge\n").errors.empty());
  EXPECT_FALSE(parse_exposition("# TYPE h histogram\nh_bucket{le=\"1\"} 2\nh_bucket{le=\"+Inf\"} "
                                "1\nh_sum 1\nh_count 1\n")
                   .errors.empty());
  EXPECT_TRUE(parse_exposition("# TYPE h histogram\nh_bucket{le=\"1\"} 1\nh_bucket{le=\"+Inf\"} "
                               "2\nh_sum 1.5\nh_count 2\n")
                  .errors.empty());
}

// ---- One daemon with the HTTP listener ------------------------------------------------------

class Http : public SharedReplayDaemon {
 protected:
  static void SetUpTestSuite() {
    DaemonSetup setup;
    setup.camera = "sim";
    setup.extra = {{"http", {{"listen", "127.0.0.1:0"}, {"token", kToken}}}};
    start_daemon(setup);
    RpcClient c(socket());
    port_ = url_port(c.call("status")["result"]["http"]["url"].get<std::string>());
    ASSERT_GT(port_, 0);
  }
  void TearDown() override {
    RpcClient c(socket());
    c.call("stop");  // whatever a case left running
    wait_idle(c);
  }
  static void wait_idle(RpcClient& c) {
    for (int i = 0; i < 250 && c.call("status")["result"]["state"] != "idle"; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  static json get_json(const std::string& target) {
    const HttpReply r = http_get(port_, target);
    EXPECT_EQ(r.status, 200) << target << ": " << r.body;
    EXPECT_EQ(r.header("content-type"), "application/json") << target;
    return json::parse(r.body, nullptr, false);
  }
  static HttpReply post(const std::string& target, const std::vector<std::string>& headers,
                        const std::string& body = "") {
    return http_request(port_, "POST", target, headers, body);
  }
  static inline int port_ = 0;
};

TEST_F(Http, ServesOneSelfContainedPage) {
  const HttpReply r = http_get(port_, "/");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("content-type"), "text/html; charset=utf-8");
  EXPECT_NE(r.header("content-security-policy").find("default-src 'self'"), std::string::npos);
  EXPECT_NE(r.body.find("<title>coverd</title>"), std::string::npos);
  // No CDN, no other file: nothing is loaded from elsewhere.
  static const std::regex external(
      R"((src|href)\s*=\s*["']?(https?:)?//|@import|url\(\s*["']?https?:)", std::regex::icase);
  EXPECT_FALSE(std::regex_search(r.body, external));
  EXPECT_NE(r.body.find("new EventSource"), std::string::npos);
  EXPECT_EQ(http_request(port_, "HEAD", "/").status, 200);
}

TEST_F(Http, ApiStatusIsTheSocketsStatus) {
  const json s = get_json("/api/status");
  EXPECT_EQ(s["daemon"], "coverd");
  EXPECT_EQ(s["state"], "idle");
  EXPECT_EQ(s["link"]["serial"]["state"], "up");
  EXPECT_DOUBLE_EQ(s["arena"]["width_m"].get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(s["robot"]["diameter_m"].get<double>(), 0.053);
  EXPECT_EQ(url_port(s["http"]["url"].get<std::string>()), port_);
}

TEST_F(Http, StartAndStopNeedTheToken) {
  EXPECT_EQ(get_json("/api/session")["control"], false);
  const HttpReply session = http_get(port_, "/api/session", {kBearer});
  EXPECT_EQ(json::parse(session.body)["control"], true);
  // The scheme's name in any case (RFC 7235); the token as it is.
  EXPECT_EQ(
      json::parse(http_get(port_, "/api/session", {std::string("Authorization: bEARER ") + kToken})
                      .body)["control"],
      true);

  for (const std::vector<std::string>& headers :
       {std::vector<std::string>{},
        {"Authorization: Bearer wrong-token-0123456789"},
        {std::string("Authorization: Basic ") + kToken}}) {
    const HttpReply r = post("/api/start", headers);
    EXPECT_EQ(r.status, 401);
    EXPECT_EQ(r.header("www-authenticate"), "Bearer realm=\"coverd\"");
    EXPECT_EQ(json::parse(r.body)["error"]["code"], -32003);
  }
  EXPECT_EQ(get_json("/api/status")["state"], "idle");

  const HttpReply started = post("/api/start", {kBearer, "Content-Type: application/json"},
                                 R"({"name": "from the page"})");
  ASSERT_EQ(started.status, 200) << started.body;
  const std::string run = json::parse(started.body)["run"];
  const json s = get_json("/api/status");
  EXPECT_EQ(s["run"], run);
  EXPECT_EQ(s["name"], "from the page");

  const HttpReply again = post("/api/start", {kBearer});
  EXPECT_EQ(again.status, 409);
  EXPECT_EQ(json::parse(again.body)["error"]["code"], -32001);
  EXPECT_EQ(post("/api/stop", {}).status, 401);
  const HttpReply stopped = post("/api/stop", {kBearer});
  ASSERT_EQ(stopped.status, 200) << stopped.body;
  EXPECT_EQ(json::parse(stopped.body)["state"], "stopped");
  // The record says the page stopped it, not "a client" with the daemon's own uid.
  EXPECT_EQ(json::parse(stopped.body).value("reason", ""),
            "stopped by the dashboard (HTTP, with the token)")
      << stopped.body;
  EXPECT_EQ(post("/api/stop", {kBearer}).status, 409);
  EXPECT_EQ(post("/api/start", {kBearer}, "[1]").status, 400);
  EXPECT_EQ(post("/api/start", {kBearer}, "{\"name\": 5}").status, 400);
}

TEST_F(Http, EventsStartWithStatusThenCarryTheSocketsEvents) {
  SseClient events(port_);
  ASSERT_TRUE(events.head());
  EXPECT_EQ(events.head()->status, 200);
  EXPECT_EQ(events.head()->header("content-type"), "text/event-stream");
  const auto status = events.next();
  ASSERT_TRUE(status);
  EXPECT_EQ(status->event, "status");
  EXPECT_EQ(json::parse(status->data)["daemon"], "coverd");

  ASSERT_EQ(post("/api/start", {kBearer}).status, 200);
  // The small tray's whole run is about 1.5 s of wall time, some 15 metrics events.
  bool started = false;
  std::string ended;
  int metrics = 0;
  std::uint64_t last_seq = 0;
  double last_c = -1.0;
  while (ended.empty()) {
    const auto e = events.next();
    ASSERT_TRUE(e) << "the stream went quiet";
    const json data = json::parse(e->data);
    ASSERT_TRUE(data.contains("seq")) << e->event;
    EXPECT_EQ(e->id, std::to_string(data["seq"].get<std::uint64_t>()));  // Last-Event-ID
    EXPECT_GT(data["seq"].get<std::uint64_t>(), last_seq);
    last_seq = data["seq"];
    if (e->event == "run" && data["state"] == "started") {
      started = true;
    } else if (e->event == "run") {
      ended = data["state"];
    }
    if (e->event == "metrics") {
      EXPECT_TRUE(started) << "metrics before the run's started event";
      EXPECT_TRUE(data["run"].is_string() && !data["run"].get<std::string>().empty())
          << e->data;  // the last one, with the final state, too
      ++metrics;
      if (data["C"].is_number()) {
        EXPECT_GE(data["C"].get<double>(), last_c);
        last_c = data["C"];
      }
      if (metrics == 5) post("/api/stop", {kBearer});
    }
  }
  EXPECT_EQ(ended, "stopped");
  EXPECT_GE(metrics, 5);
  EXPECT_GT(last_c, 0.0);
}

TEST_F(Http, MapIsAPngOnceARunStarted) {
  ASSERT_EQ(post("/api/start", {kBearer}).status, 200);
  HttpReply r;
  for (int i = 0; i < 100 && r.status != 200; ++i) {
    r = http_get(port_, "/map.png");
    if (r.status != 200) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("content-type"), "image/png");
  EXPECT_EQ(r.header("x-coverd-shrink"), "1");  // a 512 x 512 map fits a reply line whole
  ASSERT_GT(r.body.size(), 33u);
  EXPECT_EQ(r.body.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  auto be32 = [&](std::size_t at) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(r.body[at])) << 24 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(r.body[at + 1])) << 16 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(r.body[at + 2])) << 8 |
           static_cast<std::uint32_t>(static_cast<unsigned char>(r.body[at + 3]));
  };
  EXPECT_EQ(r.body.substr(12, 4), "IHDR");
  EXPECT_EQ(be32(16), 512u);  // camera.map_size's default
  EXPECT_GE(be32(20), 512u);  // the map, and a caption under it
}

TEST_F(Http, GraphIsThePlannersOwn) {
  ASSERT_EQ(post("/api/start", {kBearer}).status, 200);
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // ~30 s of robot time
  const json g = get_json("/api/graph");
  EXPECT_TRUE(g["run"].is_string());
  EXPECT_TRUE(g["mode"] == "normal" || g["mode"] == "boundary" || g["mode"] == "travel");
  ASSERT_TRUE(g["subregions"].is_array());
  ASSERT_FALSE(g["subregions"].empty());
  for (const auto& r : g["subregions"]) {
    EXPECT_LE(r["x_min_m"].get<double>(), r["x_max_m"].get<double>());
    EXPECT_LE(r["y_min_m"].get<double>(), r["y_max_m"].get<double>());
    EXPECT_TRUE(r["state"] == "active" || r["state"] == "covered");
  }
  EXPECT_TRUE(g["landmarks"].is_array());
  // The wheels' errors the planner learns stay inside its limits; the strips' spacing leaves
  // no gap between neighbouring discs (robot 53 mm).
  const json& cal = g["calibration"];
  EXPECT_LE(std::abs(cal["curvature_rad_per_m"].get<double>()), 0.5);
  EXPECT_LE(std::abs(cal["turn_scale"].get<double>()), 0.05);
  EXPECT_GE(cal["ir_noise"].get<double>(), 0.0);
  EXPECT_GT(cal["spacing_m"].get<double>(), 0.03);
  EXPECT_LT(cal["spacing_m"].get<double>(), 0.053);
  RpcClient c(socket());
  EXPECT_EQ(c.call("graph")["result"]["run"], g["run"]);
}

TEST_F(Http, MetricsFollowThePrometheusTextFormat) {
  ASSERT_EQ(post("/api/start", {kBearer}).status, 200);
  RpcClient c(socket());
  json m;
  for (int i = 0; i < 200; ++i) {
    m = c.call("status")["result"]["metrics"];
    // Both under way: the camera may count some floor while the first turn in place has not
    // yet moved the centre.
    if (m.is_object() && m["C"].is_number() && m["C"].get<double>() > 1.0 &&
        m.value("D_a", 0.0) > 0.0)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(m["C"].is_number());
  const HttpReply r = http_get(port_, "/metrics");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("content-type"), "text/plain; version=0.0.4; charset=utf-8");
  const Exposition x = parse_exposition(r.body);
  for (const auto& e : x.errors) ADD_FAILURE() << e;

  const std::map<std::string, std::string> wanted = {
      {"coverd_coverage_percent", "gauge"},
      {"coverd_distance_metres", "gauge"},
      {"coverd_efficiency", "gauge"},
      {"coverd_link_up", "gauge"},
      {"coverd_control_cycles_total", "counter"},
      {"coverd_control_cycle_duration_seconds", "histogram"},
      {"coverd_events_dropped_total", "counter"}};
  for (const auto& [name, type] : wanted) {
    EXPECT_EQ(x.types.count(name) ? x.types.at(name) : "", type) << name;
    EXPECT_FALSE(x.helps.count(name) ? x.helps.at(name).empty() : true) << name;
  }
  EXPECT_EQ(x.value("coverd_link_up", {{"link", "serial"}}), 1.0);
  EXPECT_EQ(x.value("coverd_link_up", {{"link", "camera"}}), 1.0);
  EXPECT_EQ(x.value("coverd_run_active"), 1.0);
  const auto coverage = x.value("coverd_coverage_percent");
  ASSERT_TRUE(coverage);
  EXPECT_GE(*coverage, m["C"].get<double>());  // taken later in the same run: C never falls
  EXPECT_LE(*coverage, 100.0);
  EXPECT_GT(x.value("coverd_distance_metres").value_or(0), 0.0);
  const auto cycles = x.value("coverd_control_cycles_total");
  ASSERT_TRUE(cycles);
  EXPECT_GT(*cycles, 0.0);
  EXPECT_EQ(x.value("coverd_control_cycle_duration_seconds_count"), cycles);
  EXPECT_GT(x.value("coverd_control_cycle_duration_seconds_sum").value_or(0), 0.0);
  EXPECT_TRUE(x.value("coverd_events_dropped_total", {{"sink", "socket"}}));
  EXPECT_TRUE(x.value("coverd_events_dropped_total", {{"sink", "http"}}));
}

TEST_F(Http, AnswersWhatItDoesNotServeWithTheRightStatus) {
  // Not HTTP (a header line without its colon): 400, then the connection closes.
  {
    TcpSocket s(port_);
    ASSERT_TRUE(s.send_all("GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nno colon here\r\n\r\n"));
    std::string reply;
    while (s.read_some(reply, std::chrono::seconds(5))) {
    }
    EXPECT_EQ(reply.rfind("HTTP/1.1 400 ", 0), 0u) << reply;
  }
  EXPECT_EQ(http_get(port_, "/nothing").status, 404);
  EXPECT_EQ(http_get(port_, "/../etc/passwd").status, 404);
  const HttpReply post_page = post("/", {kBearer});
  EXPECT_EQ(post_page.status, 405);
  EXPECT_EQ(post_page.header("allow"), "GET, HEAD");
  const HttpReply get_start = http_get(port_, "/api/start", {kBearer});
  EXPECT_EQ(get_start.status, 405);
  EXPECT_EQ(get_start.header("allow"), "POST");
  const HttpReply post_events = post("/events", {});
  EXPECT_EQ(post_events.status, 405);
  EXPECT_EQ(post_events.header("allow"), "GET");
  EXPECT_EQ(http_request(port_, "HEAD", "/metrics").status, 200);
  EXPECT_EQ(http_get(port_, "/", {"X-Big: " + std::string(9000, 'a')}).status, 431);
  EXPECT_EQ(post("/api/start", {kBearer}, std::string(17 * 1024, ' ')).status, 413);
  EXPECT_EQ(get_json("/api/status")["state"], "idle");
  // Not HTTP at all: the connection is closed, the server goes on.
  {
    TcpSocket s(port_);
    ASSERT_TRUE(s.send_all("\x16\x03\x01 hello\r\n\r\n"));
    std::string got;
    while (s.read_some(got, std::chrono::seconds(5))) {
    }
  }
  EXPECT_EQ(http_get(port_, "/api/status").status, 200);
}

// Bound to loopback, the daemon serves only requests that name a loopback host: a page
// elsewhere that rebinds its own name to 127.0.0.1 reads nothing (status, map, events).
TEST_F(Http, ALoopbackListenerServesOnlyLoopbackHostNames) {
  const std::string p = std::to_string(port_);
  for (const std::string& host : std::vector<std::string>{
           "127.0.0.1:" + p, "localhost:" + p, "LocalHost:" + p, "[::1]:" + p, "127.0.0.1"})
    EXPECT_EQ(http_get(port_, "/api/status", {"Host: " + host}).status, 200) << host;
  for (const char* target : {"/api/status", "/events", "/map.png", "/metrics", "/"}) {
    const HttpReply r = http_get(port_, target, {"Host: attacker.example:" + p});
    EXPECT_EQ(r.status, 421) << target;
    EXPECT_NE(r.body.find("not a loopback name"), std::string::npos) << target << ": " << r.body;
  }
  EXPECT_EQ(post("/api/start", {kBearer, "Host: 192.168.1.20:" + p}).status, 421);
}

// Event streams never take every connection: with 24 open (three quarters of 32) another is
// refused, and the page and /metrics are still answered.
TEST_F(Http, EventStreamsLeaveRoomForRequests) {
  std::vector<std::unique_ptr<TcpSocket>> streams;
  for (int i = 0; i < 24; ++i) {
    streams.push_back(std::make_unique<TcpSocket>(port_));
    ASSERT_TRUE(streams.back()->send_all("GET /events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"));
    std::string head;
    while (head.find("\r\n\r\n") == std::string::npos &&
           streams.back()->read_some(head, std::chrono::seconds(5))) {
    }
    ASSERT_NE(head.find("200 OK"), std::string::npos) << "stream " << i << ": " << head;
  }
  EXPECT_EQ(http_get(port_, "/events").status, 503);
  EXPECT_EQ(http_get(port_, "/metrics").status, 200);
  EXPECT_EQ(http_get(port_, "/").status, 200);
}

TEST_F(Http, AtMost32ConnectionsThenBusy) {
  std::vector<std::unique_ptr<TcpSocket>> idle;
  for (int i = 0; i < 32; ++i) idle.push_back(std::make_unique<TcpSocket>(port_));
  // The daemon counts them as it accepts them.
  for (int i = 0; i < 100; ++i) {
    RpcClient c(socket());
    if (c.call("status")["result"]["http"]["clients"] == 32) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const HttpReply busy = http_get(port_, "/api/status");
  EXPECT_EQ(busy.status, 503);
  idle.clear();
  HttpReply ok;
  for (int i = 0; i < 100 && ok.status != 200; ++i) {
    ok = http_get(port_, "/api/status");
    if (ok.status != 200) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(ok.status, 200);
}

TEST_F(Http, CoverctlDashboardPrintsTheAddressWithTheToken) {
  const auto o = run({kCoverctl, "--socket", socket(), "dashboard"});
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(o.out, "http://127.0.0.1:" + std::to_string(port_) + "/#token=" + kToken + "\n");
}

// ---- Set-ups of their own -------------------------------------------------------------------

TEST(HttpListen, APortInUseStopsTheDaemonNamingTheKey) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  const std::string listen = "127.0.0.1:" + std::to_string(ntohs(addr.sin_port));
  TempDir dir;
  DaemonSetup setup;
  setup.extra = {{"http", {{"listen", listen}}}};
  const auto o = run({kCoverd, "daemon", "--config", write_config(dir, setup)});
  ::close(fd);
  EXPECT_EQ(o.code, 1);
  EXPECT_NE(o.err.find("http.listen " + listen + ": cannot bind"), std::string::npos) << o.err;
  EXPECT_FALSE(fs::exists(dir / "control.sock"));  // it never served
}

TEST(HttpListen, OffByDefaultAndCoverctlSaysSo) {
  TempDir dir;
  Daemon daemon(write_config(dir, DaemonSetup{}), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient c(daemon.socket);
  EXPECT_TRUE(c.call("status")["result"]["http"].is_null());
  const auto o = run({kCoverctl, "--socket", daemon.socket, "dashboard"});
  EXPECT_EQ(o.code, 1);
  EXPECT_NE(o.err.find("no HTTP listener: set http.listen"), std::string::npos) << o.err;
}

TEST(HttpListen, AGeneratedTokenGoesToAllowedPeersOnly) {
  TempDir dir;
  DaemonSetup setup;
  setup.extra = {{"http", {{"listen", "127.0.0.1:0"}}}};
  Daemon daemon(write_config(dir, setup), dir / "control.sock");
  ASSERT_TRUE(daemon.running);
  RpcClient c(daemon.socket);
  const json d = c.call("dashboard")["result"];
  ASSERT_EQ(d["control"], true);  // the test runs as the daemon's own user
  const std::string url = d["control_url"];
  const std::string token = url.substr(url.find("#token=") + 7);
  EXPECT_EQ(token.size(), 32u);
  EXPECT_EQ(token.find_first_not_of("0123456789abcdef"), std::string::npos);
  const int port = url_port(d["url"]);
  const HttpReply session = http_get(port, "/api/session", {"Authorization: Bearer " + token});
  EXPECT_EQ(json::parse(session.body)["control"], true);
  // Another daemon start, another token.
  TempDir dir2;
  Daemon other(write_config(dir2, setup), dir2 / "control.sock");
  ASSERT_TRUE(other.running);
  RpcClient c2(other.socket);
  EXPECT_NE(c2.call("dashboard")["result"]["control_url"], url);
}

}  // namespace
}  // namespace coverd::testing
