// The dashboard page in a real browser (issue 7): headless Chromium, driven over its DevTools
// protocol, opens the page of a replay-mode daemon, starts a run with the page's own button,
// watches C rise and the map change in screenshots, stays read-only without the token, and
// comes back by itself when the daemon restarts. Needs Debian's chromium (./dev test installs
// it); skipped, saying so, without it.

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "daemon/daemon_fixture.hpp"
#include "daemon/http_client.hpp"
#include "daemon/service/base64.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

constexpr const char* kChromium = "/usr/bin/chromium";
constexpr const char* kToken = "dashboard-test-token-42";
const std::string kPaperTray = COVERD_SOURCE_DIR "/worlds/paper-tray.json";

// Chromium with its DevTools endpoint on a free port, one page target driven over WebSocket.
class Browser {
 public:
  explicit Browser(const TempDir& dir) {
    const std::string profile = dir / "chromium-profile";
    const std::string command =
        std::string("exec ") + kChromium +
        " --headless=new --no-sandbox --disable-gpu --disable-dev-shm-usage --no-first-run"
        " --no-default-browser-check --disable-extensions --hide-scrollbars"
        " --window-size=1280,900 --remote-debugging-port=0 --user-data-dir=" +
        profile + " about:blank > " + (dir / "chromium.log") + " 2>&1";
    child_ = spawn({"/bin/sh", "-c", command});
    // Chromium writes its port and the browser's path there once it listens.
    const std::string active = profile + "/DevToolsActivePort";
    for (int i = 0; i < 300 && port_ == 0; ++i) {
      std::ifstream in(active);
      int port = 0;
      if (in >> port && port > 0) port_ = port;
      if (port_ == 0) std::this_thread::sleep_for(50ms);
    }
    if (port_ == 0) return;
    for (int i = 0; i < 100 && !page_; ++i) {
      const HttpReply list = http_get(port_, "/json/list");
      const json targets = json::parse(list.body, nullptr, false);
      if (targets.is_array()) {
        for (const auto& t : targets) {
          if (t.value("type", "") != "page") continue;
          const std::string url = t.value("webSocketDebuggerUrl", "");
          const auto path = url.find('/', url.find("//") + 2);
          page_ = std::make_unique<WebSocket>(port_, url.substr(path));
          break;
        }
      }
      if (!page_) std::this_thread::sleep_for(50ms);
    }
  }
  ~Browser() {
    if (page_ && page_->open()) call("Browser.close", json::object(), 2s);
    child_.finish(SIGTERM);
  }
  bool ready() const { return page_ && page_->open(); }

  // A DevTools command's result (events in between are skipped); null on timeout or error.
  json call(const std::string& method, const json& params = json::object(),
            std::chrono::milliseconds timeout = 10s) {
    const int id = ++id_;
    if (!page_->send_text(json{{"id", id}, {"method", method}, {"params", params}}.dump()))
      return nullptr;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      const auto message = page_->receive(timeout);
      if (!message) return nullptr;
      const json m = json::parse(*message, nullptr, false);
      if (!m.is_object() || m.value("id", -1) != id) continue;
      if (m.contains("error")) ADD_FAILURE() << method << ": " << m["error"].dump();
      return m.value("result", json());
    }
    return nullptr;
  }

  // A JavaScript expression's value in the page.
  json eval(const std::string& expression) {
    const json r = call("Runtime.evaluate", {{"expression", expression}, {"returnByValue", true}});
    if (!r.is_object() || r.contains("exceptionDetails")) return nullptr;
    const json result = r.value("result", json());
    return result.is_object() ? result.value("value", json()) : json();
  }

  // A numeric expression's value; NaN (which every comparison fails) when it is not a number.
  double eval_number(const std::string& expression) {
    const json v = eval(expression);
    return v.is_number() ? v.get<double>() : std::nan("");
  }

  // Polls `expression` until it is true; false after `limit`.
  bool wait_for(const std::string& expression, std::chrono::milliseconds limit) {
    const auto deadline = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < deadline) {
      if (eval(expression) == true) return true;
      std::this_thread::sleep_for(100ms);
    }
    return false;
  }

  void open(const std::string& url) { call("Page.navigate", {{"url", url}}); }

  // A screenshot of one element, decoded.
  cv::Mat shot(const std::string& selector, const std::string& save_as) {
    const json box = eval("(() => { const r = document.querySelector('" + selector +
                          "').getBoundingClientRect(); return {x: r.x, y: r.y, width: r.width, "
                          "height: r.height}; })()");
    if (!box.is_object()) return {};
    json clip = box;
    clip["scale"] = 1;
    const json r = call("Page.captureScreenshot", {{"format", "png"}, {"clip", clip}});
    if (!r.is_object()) return {};
    const auto png = daemon::base64_decode(r.value("data", ""));
    if (!png) return {};
    std::ofstream(save_as, std::ios::binary)
        .write(reinterpret_cast<const char*>(png->data()),
               static_cast<std::streamsize>(png->size()));
    return cv::imdecode(*png, cv::IMREAD_COLOR);
  }

 private:
  Child child_;
  int port_ = 0;
  int id_ = 0;
  std::unique_ptr<WebSocket> page_;
};

// The share of pixels that differ clearly between two pictures of the same size.
double changed_share(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || a.size() != b.size()) return 0.0;
  cv::Mat diff, grey;
  cv::absdiff(a, b, diff);
  cv::Mat channels[3];
  cv::split(diff, channels);
  grey = cv::max(channels[0], cv::max(channels[1], channels[2]));
  return static_cast<double>(cv::countNonZero(grey > 40)) / static_cast<double>(grey.total());
}

DaemonSetup dashboard_setup(int port) {
  DaemonSetup setup;
  setup.world = kPaperTray;
  setup.camera = "sim";
  setup.extra = {{"http", {{"listen", "127.0.0.1:" + std::to_string(port)}, {"token", kToken}}}};
  return setup;
}

double daemon_c(const std::string& socket) {
  RpcClient c(socket);
  // Read without operator[] on a const json: a key missing there is an assertion, not a null.
  const json status = c.call("status");
  const json m = status.is_object() ? status.value("/result/metrics"_json_pointer, json()) : json();
  const json value = m.is_object() ? m.value("C", json()) : json();
  return value.is_number() ? value.get<double>() : -1.0;
}

TEST(Dashboard, InChromiumFillsInControlsRunsAndReconnects) {
  if (::access(kChromium, X_OK) != 0)
    GTEST_SKIP() << kChromium << " is not installed (./dev test installs Debian's chromium)";
  TempDir dir;
  const int port = free_port();
  const std::string config = write_config(dir, dashboard_setup(port));
  auto daemon = std::make_unique<Daemon>(config, dir / "control.sock");
  ASSERT_TRUE(daemon->running);
  {
    RpcClient c(daemon->socket);
    wait_serial_up(c);
  }
  Browser browser(dir);
  ASSERT_TRUE(browser.ready()) << "chromium did not start; see its log in " << dir.path;
  const std::string page = "http://127.0.0.1:" + std::to_string(port) + "/";

  // Without the token: read-only.
  browser.open(page);
  ASSERT_TRUE(browser.wait_for("document.body.dataset.connection === 'live'", 10s));
  EXPECT_TRUE(browser.wait_for("window.coverd && window.coverd.connects >= 1", 5s));
  EXPECT_EQ(browser.eval("document.getElementById('start').hidden"), true);
  EXPECT_EQ(browser.eval("document.getElementById('stop').hidden"), true);
  EXPECT_EQ(browser.eval("document.getElementById('readonly').hidden"), false);
  EXPECT_EQ(browser.eval("document.getElementById('serial').textContent.trim()"), "up");
  EXPECT_EQ(browser.eval("document.getElementById('camera').textContent.trim()"), "up");

  // With it: the buttons, and a run started by the page's own Start.
  browser.open(page + "#token=" + kToken);
  ASSERT_TRUE(browser.wait_for("!document.getElementById('start').hidden", 10s));
  EXPECT_EQ(browser.eval("document.getElementById('readonly').hidden"), true);
  // The token leaves the address bar, and a reload of the tab keeps it.
  EXPECT_EQ(browser.eval("location.href"), page);
  browser.eval("window.beforeReload = true");
  browser.open(page);
  ASSERT_TRUE(
      browser.wait_for("!window.beforeReload && document.body.dataset.connection === 'live'", 10s));
  ASSERT_TRUE(browser.wait_for("!document.getElementById('start').hidden", 10s));
  browser.eval("document.getElementById('start').click()");
  ASSERT_TRUE(browser.wait_for("document.body.dataset.runState === 'running'", 10s));
  // C once the run's map has its first frame (null before).
  double first_c = -1.0;
  for (int i = 0; i < 200 && first_c < 0.0; ++i) {
    first_c = daemon_c(daemon->socket);
    if (first_c < 0.0) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_GT(first_c, -1.0);
  // The camera's map exists once a run has begun.
  ASSERT_TRUE(browser.wait_for("window.coverd.maps >= 1", 10s));
  const double c_before = browser.eval_number("window.coverd.lastC");
  const cv::Mat before = browser.shot("#map", dir / "map-before.png");
  ASSERT_FALSE(before.empty());

  // C rises on the page as in the daemon, and the map fills in.
  ASSERT_TRUE(browser.wait_for("window.coverd.lastC >= 15", 60s))
      << "C on the page: " << browser.eval("window.coverd.lastC");
  const double page_c = browser.eval_number("parseFloat(document.getElementById('C').textContent)");
  EXPECT_GE(page_c, 15.0);
  EXPECT_LE(page_c, daemon_c(daemon->socket) + 0.05);  // the page shows what the daemon had
  ASSERT_TRUE(browser.wait_for("window.coverd.maps >= 4", 10s));
  const cv::Mat after = browser.shot("#map", COVERD_BINARY_DIR "/dashboard-map.png");
  const double changed = changed_share(before, after);
  std::printf(
      "dashboard: C on the page %.1f %% then %.1f %%, %.1f %% of the map's pixels "
      "changed\n",
      c_before, page_c, 100.0 * changed);
  // The floor is some 60 % of the picture: 10 more points of C are some 6 % of its pixels.
  EXPECT_GT(changed, 0.5 * 0.6 * (page_c - c_before) / 100.0);
  browser.shot("body", COVERD_BINARY_DIR "/dashboard.png");

  // The daemon restarts: the page says so, then comes back by itself, idle.
  const double events_before = browser.eval_number("window.coverd.connects");
  EXPECT_EQ(daemon->stop(SIGTERM), 0);
  daemon.reset();
  EXPECT_TRUE(browser.wait_for("document.body.dataset.connection === 'down'", 10s));
  daemon = std::make_unique<Daemon>(config, dir / "control.sock");
  ASSERT_TRUE(daemon->running);
  ASSERT_TRUE(browser.wait_for("document.body.dataset.connection === 'live'", 15s));
  EXPECT_GT(browser.eval_number("window.coverd.connects"), events_before);
  EXPECT_TRUE(browser.wait_for("document.body.dataset.runState === 'idle'", 5s))
      << browser.eval("document.body.dataset.runState");
  {
    RpcClient c(daemon->socket);
    wait_serial_up(c);
  }
  // ... and its buttons work against the new daemon (the configured token still holds).
  ASSERT_TRUE(browser.wait_for("!document.getElementById('start').hidden", 5s));
  browser.eval("document.getElementById('start').click()");
  ASSERT_TRUE(browser.wait_for("document.body.dataset.runState === 'running'", 10s));
  ASSERT_TRUE(browser.wait_for("window.coverd.lastC > 1", 30s));
  browser.eval("document.getElementById('stop').click()");
  EXPECT_TRUE(browser.wait_for("document.body.dataset.runState === 'stopped'", 10s))
      << browser.eval("document.body.dataset.runState");
  RpcClient c(daemon->socket);
  EXPECT_EQ(c.call("status")["result"]["state"], "idle");
}

}  // namespace
}  // namespace coverd::testing
