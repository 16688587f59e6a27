// coverctl: the command-line client of coverd's control socket (PRODUCT.md, "coverctl").

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "config/files.hpp"
#include "daemon/service/base64.hpp"

namespace {

using nlohmann::json;

constexpr int kOk = 0;
constexpr int kDaemonError = 1;
constexpr int kUsage = 2;
constexpr int kCannotConnect = 3;
constexpr const char* kDefaultSocket = "/run/coverd/control.sock";

constexpr const char* kHelp =
    "Usage: coverctl [--socket PATH] COMMAND [options]\n"
    "\n"
    "Talks to the coverd daemon over its control socket (default /run/coverd/control.sock).\n"
    "\n"
    "Commands:\n"
    "  status [--json]     the daemon's state, its links and the current run\n"
    "  start [--name N]    start a coverage run; prints its id\n"
    "  stop                stop the current run (the robot stops); prints how it ended\n"
    "  tail [--json]       one line per metrics event (t, C, D_a, E, state), and the run's\n"
    "                      end and error events, until the run ends or Ctrl-C; --json prints\n"
    "                      the raw events as JSON Lines\n"
    "  map --out PNG       save the current false-colour coverage map\n"
    "  runs [--json]       the run records\n"
    "  dashboard           the address of the daemon's live page (http.listen); for a user who\n"
    "                      may start and stop runs, with the token that shows the buttons\n"
    "\n"
    "Exit status: 0 ok, 1 the daemon answered an error (or a tailed run failed), 2 bad usage,\n"
    "3 cannot connect to the daemon, or lost it (it stopped or restarted meanwhile).\n";

// The daemon went away mid-conversation: as good as not reachable (exit 3), not an error it
// answered (exit 1).
constexpr const char* kLostConnection =
    "lost the connection to the daemon (it stopped or restarted)";

struct Failure {
  int code;
  std::string message;
};

class Client {
 public:
  // Throws Failure (kCannotConnect) with a message for a person.
  explicit Client(const std::string& path) : path_(path) {
    fd_.reset(::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0));
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    if (path.size() >= sizeof addr.sun_path) throw Failure{kUsage, "socket path too long: " + path};
    std::memcpy(addr.sun_path, path.data(), path.size());
    if (::connect(fd_.get(), reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      const int err = errno;
      struct stat st {};
      const bool exists = ::stat(path.c_str(), &st) == 0;
      if (exists && !S_ISSOCK(st.st_mode))
        throw Failure{kCannotConnect, path +
                                          " is not a socket: --socket names the daemon's "
                                          "control.socket"};
      if (err == ENOENT)
        throw Failure{kCannotConnect, "coverd is not running, or not on this socket: there is no " +
                                          path +
                                          " (start it with 'systemctl start coverd'; another "
                                          "daemon's socket: --socket PATH)"};
      if (err == ECONNREFUSED)
        throw Failure{kCannotConnect, "coverd is not running: nothing listens on " + path +
                                          " (start it with 'systemctl start coverd')"};
      if (err == EACCES || err == EPERM)
        throw Failure{kCannotConnect, "permission denied on " + path +
                                          ": ask to be added to group 'coverd' (or use sudo)"};
      throw Failure{kCannotConnect, "cannot connect to " + path + ": " + std::strerror(err)};
    }
    const auto hello = next(std::chrono::seconds(5));
    // A daemon with every client slot taken answers with an error line instead of its hello.
    if (hello && hello->contains("error") && (*hello)["error"].is_object())
      throw Failure{kCannotConnect, "coverd refused the connection: " +
                                        (*hello)["error"].value("message", std::string())};
    if (!hello || hello->value("method", "") != "hello")
      throw Failure{kCannotConnect, path + " did not greet like coverd (no hello)"};
  }

  void send(const json& message) {
    const std::string line = message.dump() + "\n";
    for (std::size_t done = 0; done < line.size();) {
      const ssize_t n = ::send(fd_.get(), line.data() + done, line.size() - done, MSG_NOSIGNAL);
      if (n <= 0) throw Failure{kCannotConnect, kLostConnection};
      done += static_cast<std::size_t>(n);
    }
  }

  // The next message; nullopt on timeout. Throws Failure when the daemon hangs up.
  std::optional<json> next(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (const auto nl = buffer_.find('\n'); nl != std::string::npos) {
        const std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        try {
          return json::parse(line);
        } catch (const json::exception&) {
          throw Failure{kDaemonError, "the daemon sent a line that is not JSON"};
        }
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now());
      if (timeout.count() >= 0 && left.count() <= 0) return std::nullopt;
      pollfd p{fd_.get(), POLLIN, 0};
      const int r = ::poll(&p, 1, timeout.count() < 0 ? -1 : static_cast<int>(left.count()));
      if (r < 0 && errno == EINTR) continue;
      if (r <= 0) continue;
      char chunk[65536];
      const ssize_t n = ::read(fd_.get(), chunk, sizeof chunk);
      if (n <= 0) throw Failure{kCannotConnect, kLostConnection};
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  // Calls `method`; returns its result, throws Failure(kDaemonError) on an error reply.
  json call(const std::string& method, const json& params = json::object(),
            std::chrono::milliseconds timeout = std::chrono::seconds(15)) {
    const int id = ++last_id_;
    send({{"jsonrpc", "2.0"}, {"id", id}, {"method", method}, {"params", params}});
    const auto end = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          end - std::chrono::steady_clock::now());
      auto m = next(std::max(left, std::chrono::milliseconds(0)));
      if (!m) throw Failure{kDaemonError, "no answer to '" + method + "' from the daemon"};
      if (!m->contains("id") || (*m)["id"] != id) {
        if (m->contains("method")) events.push_back(std::move(*m));
        continue;
      }
      if (m->contains("error")) {
        const json& e = (*m)["error"];
        std::string message = e.value("message", std::string("error"));
        const int code = e.value("code", 0);
        if (code == -32003) message = "access denied: " + message;
        throw Failure{kDaemonError, message};
      }
      return m->value("result", json());
    }
  }

  std::vector<json> events;  // notifications that arrived while waiting for an answer

 private:
  std::string path_;
  coverd::files::UniqueFd fd_;
  std::string buffer_;
  int last_id_ = 0;
};

std::string figure(const json& v, const char* format, const char* missing = "--") {
  if (!v.is_number()) return missing;
  char text[64];
  std::snprintf(text, sizeof text, format, v.get<double>());
  return text;
}

std::string metrics_line(const json& p) {
  return "t=" + figure(p.value("t_s", json()), "%7.1f") +
         " s  C=" + figure(p.value("C", json()), "%5.1f", "  -- ") +
         " %  D_a=" + figure(p.value("D_a", json()), "%7.3f") +
         " m  E=" + figure(p.value("E", json()), "%5.2f", "  -- ") + "  " +
         p.value("state", std::string());
}

int cmd_status(Client& c, bool as_json) {
  const json s = c.call("status");
  if (as_json) {
    std::cout << s.dump() << '\n';
    return kOk;
  }
  std::cout << "coverd " << s.value("version", "?") << ": " << s.value("state", "?");
  if (s.value("paused", false)) {
    std::cout << " (paused";
    if (s["metrics"].is_object() && s["metrics"].value("state", "") == "paused")
      std::cout << ": " << s["metrics"].value("reason", std::string());
    std::cout << ')';
  }
  std::cout << '\n';
  for (const char* link : {"serial", "camera"}) {
    const json l = s["link"].value(link, json::object());
    std::cout << "  " << link << ": " << l.value("state", "?") << " ("
              << l.value(link == std::string("serial") ? "device" : "source", "") << ")";
    if (const std::string m = l.value("message", ""); !m.empty()) std::cout << "  " << m;
    std::cout << '\n';
  }
  if (s["run"].is_string()) {
    std::cout << "  run: " << s["run"].get<std::string>();
    if (s["name"].is_string() && !s["name"].get<std::string>().empty())
      std::cout << " (" << s["name"].get<std::string>() << ")";
    std::cout << '\n';
    if (s["metrics"].is_object()) std::cout << "  " << metrics_line(s["metrics"]) << '\n';
  }
  std::cout << "  clients: " << s.value("clients", 0) << ", records: " << s.value("records_dir", "")
            << '\n';
  return kOk;
}

int cmd_tail(Client& c, bool as_json) {
  c.call("subscribe", {{"topics", {"metrics", "run"}}});
  const json status = c.call("status");
  if (!status["run"].is_string())
    std::cerr << "coverctl: no run is active; waiting for one (Ctrl-C to quit)\n";
  std::vector<json> pending = std::move(c.events);
  c.events.clear();
  for (std::size_t i = 0;; ++i) {
    json m;
    if (i < pending.size()) {
      m = pending[i];
    } else {
      auto next = c.next(std::chrono::milliseconds(-1));
      if (!next) continue;
      m = std::move(*next);
    }
    const std::string method = m.value("method", "");
    const json params = m.value("params", json::object());
    if (method != "metrics" && method != "run" && method != "error") continue;
    if (as_json) {
      std::cout << m.dump() << std::endl;
    } else if (method == "metrics") {
      std::cout << metrics_line(params) << std::endl;
    } else if (method == "error") {  // the run goes on: a records file that cannot be written
      std::cout << "error " << params.value("what", "") << ": " << params.value("message", "")
                << std::endl;
    } else {
      std::cout << "run " << params.value("run", "") << " " << params.value("state", "") << ": "
                << params.value("reason", "") << std::endl;
    }
    const std::string state = method == "run" ? params.value("state", "") : "";
    if (state == "finished" || state == "stopped") return kOk;
    if (state == "failed") return kDaemonError;
  }
}

int cmd_runs(Client& c, bool as_json) {
  // A reply holds the newest runs that fit one line: older ones come page by page.
  json all = json::array();
  json params = json::object();
  for (;;) {
    const json r = c.call("runs", params);
    json page = r.value("runs", json::array());
    for (auto& run : all) page.push_back(std::move(run));
    all = std::move(page);
    if (!r.value("more", false) || !r.contains("next_before")) break;
    if (params.value("before", json()) == r["next_before"]) break;  // no progress: stop
    params["before"] = r["next_before"];
  }
  if (as_json) {
    std::cout << all.dump() << '\n';
    return kOk;
  }
  for (const auto& run : all) {
    std::printf("%-22s %-12s t=%8s s  C=%6s %%  D_a=%8s m  E=%6s  %s\n",
                run.value("run", "?").c_str(), run.value("state", "?").c_str(),
                figure(run.value("t_s", json()), "%.1f").c_str(),
                figure(run.value("C", json()), "%.1f").c_str(),
                figure(run.value("D_a", json()), "%.3f").c_str(),
                figure(run.value("E", json()), "%.2f").c_str(), run.value("name", "").c_str());
  }
  return kOk;
}

int cmd_map(Client& c, const std::string& out) {
  const json r = c.call("map");
  const auto png = coverd::daemon::base64_decode(r.value("png_base64", ""));
  if (!png) throw Failure{kDaemonError, "the daemon's map is not valid base64"};
  std::ofstream file(out, std::ios::binary);
  file.write(reinterpret_cast<const char*>(png->data()), static_cast<std::streamsize>(png->size()));
  if (!file.flush())
    throw Failure{kDaemonError, "cannot write " + out + ": " + std::strerror(errno)};
  std::cout << "wrote " << out << " (" << png->size() << " bytes";
  if (const int shrink = r.value("shrink", 1); shrink > 1)
    std::cout << "; the map shrunk " << shrink
              << " times on each side to fit the socket's line; a run's record gets it whole";
  std::cout << ")\n";
  return kOk;
}

int usage(const std::string& message) {
  std::cerr << "coverctl: " << message << "\nTry 'coverctl --help'.\n";
  return kUsage;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string socket = kDefaultSocket;
  std::size_t i = 0;
  for (; i < args.size() && args[i].starts_with("-"); ++i) {
    if (args[i] == "--help" || args[i] == "-h") {
      std::cout << kHelp;
      return kOk;
    }
    if (args[i] == "--version") {
      std::cout << "coverctl " COVERD_VERSION "\n";
      return kOk;
    }
    if (args[i] == "--socket") {
      if (i + 1 == args.size()) return usage("--socket needs a PATH");
      socket = args[++i];
    } else if (args[i].starts_with("--socket=")) {
      socket = args[i].substr(9);
    } else {
      return usage("unknown option '" + args[i] + "'");
    }
  }
  if (i == args.size()) return usage("a command is required");
  const std::string command = args[i++];
  bool as_json = false;
  std::optional<std::string> name, out;
  for (; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {  // after a command, as before it
      std::cout << kHelp;
      return kOk;
    }
    if (a == "--version") {
      std::cout << "coverctl " COVERD_VERSION "\n";
      return kOk;
    }
    if ((a == "--name" && command == "start") || (a == "--out" && command == "map")) {
      if (i + 1 == args.size())
        return usage(a + " needs a value (" + (a == "--name" ? "a run name" : "a PNG path") + ")");
    }
    if (a == "--json" && (command == "status" || command == "tail" || command == "runs")) {
      as_json = true;
    } else if (a == "--name" && command == "start" && i + 1 < args.size()) {
      name = args[++i];
    } else if (a == "--out" && command == "map" && i + 1 < args.size()) {
      out = args[++i];
    } else {
      return usage("'" + a + "' is not an option of '" + command + "'");
    }
  }
  const std::vector<std::string> commands{"status", "start", "stop",     "tail",
                                          "map",    "runs",  "dashboard"};
  if (std::find(commands.begin(), commands.end(), command) == commands.end())
    return usage("unknown command '" + command + "'");
  if (command == "map" && !out) return usage("map needs --out PNG");
  try {
    Client client(socket);
    if (command == "status") return cmd_status(client, as_json);
    if (command == "start") {
      json params = json::object();
      if (name) params["name"] = *name;
      const json r = client.call("start", params);
      std::cout << r.value("run", "?") << '\n';  // the id alone: id=$(coverctl start)
      return kOk;
    }
    if (command == "stop") {
      const json r = client.call("stop");
      std::cout << "run " << r.value("run", "?") << " " << r.value("state", "?") << " after "
                << figure(r.value("t_s", json()), "%.1f") << " s, D_a "
                << figure(r.value("D_a", json()), "%.3f") << " m\n";
      return kOk;
    }
    if (command == "tail") return cmd_tail(client, as_json);
    if (command == "map") return cmd_map(client, *out);
    if (command == "dashboard") {
      const json r = client.call("dashboard");
      const json control_url = r.value("control_url", json());
      std::cout << (control_url.is_string() ? control_url.get<std::string>()
                                            : r.value("url", "?") + "  (read-only)")
                << '\n';
      return kOk;
    }
    return cmd_runs(client, as_json);
  } catch (const Failure& f) {
    std::cerr << "coverctl: " << f.message << '\n';
    return f.code;
  }
}
