// Who may do what on a running coverd daemon (issue 6, "Access"): a peer outside the allowed
// users and group may read but not start, stop or take a reference (-32003); the control socket
// is never world-writable, whatever the umask the daemon starts under; and the daemon has no
// TCP or UDP socket at all (http.listen is off by default).

#include <arpa/inet.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "daemon/daemon_fixture.hpp"

namespace coverd::testing {
namespace {

using nlohmann::json;

constexpr uid_t kNobody = 65534;

mode_t mode_of(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return static_cast<mode_t>(-1);
  return st.st_mode & 07777;
}

// Runs `body` in a child process as nobody (no supplementary groups); its exit code, or 100
// when the child could not drop to nobody.
template <class F>
int as_nobody(F body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setgroups(0, nullptr);
    if (::setgid(kNobody) != 0 || ::setuid(kNobody) != 0) ::_exit(100);
    int rc = 99;
    try {
      rc = body();
    } catch (...) {
    }
    ::_exit(rc);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

class Access : public SharedReplayDaemon {};

TEST_F(Access, TheSocketIsNotWorldWritable) {
  EXPECT_EQ(mode_of(daemon_->socket), 0660u);
}

// Each method nobody calls, and the code it must get (0: a result).
struct Call {
  const char* method;
  json params;
  int code;
};

TEST_F(Access, APeerOutsideTheGroupMayReadButNotControl) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to connect as another user";
  // Let nobody (not in the socket's group) reach the socket, to see the daemon's own check.
  ::chmod(dir_->path.c_str(), 0755);
  ::chmod(daemon_->socket.c_str(), 0666);
  const std::vector<Call> calls = {
      {"status", nullptr, 0},
      {"runs", nullptr, 0},
      {"subscribe", {{"topics", {"run", "link"}}}, 0},
      {"unsubscribe", nullptr, 0},
      {"map", nullptr, -32004},  // camera "none": no map, but not refused for the peer
      {"start", {{"name", "by nobody"}}, -32003},
      {"stop", nullptr, -32003},
      {"reference", nullptr, -32003},
  };
  // Exit code: 0 when every call got its code, else 1 + the index of the first that did not.
  const int rc = as_nobody([&] {
    RpcClient c(daemon_->socket);
    for (std::size_t i = 0; i < calls.size(); ++i) {
      const json answer = c.call(calls[i].method, calls[i].params);
      if (error_code(answer) != calls[i].code) return static_cast<int>(i) + 1;
      if (calls[i].code == -32003 && answer["error"]["data"]["class"] != "not_allowed")
        return static_cast<int>(i) + 1;
    }
    return 0;
  });
  ::chmod(daemon_->socket.c_str(), 0660);
  ASSERT_NE(rc, 100) << "cannot become nobody";
  EXPECT_EQ(rc, 0) << "wrong answer to " << (rc > 0 && rc <= 8 ? calls[rc - 1].method : "?");
  // The refused start left nothing behind; root still may start.
  RpcClient root(daemon_->socket);
  EXPECT_EQ(root.call("status")["result"]["state"], "idle");
  EXPECT_EQ(root.call("runs")["result"]["runs"].size(), 0u);
  const json stop = root.call("stop");
  EXPECT_EQ(error_code(stop), -32002) << "root gets past the access check: " << stop.dump();
}

TEST(AccessUmask, TheSocketAndItsNewFolderAreNotWorldWritableUnderUmask000) {
  TempDir dir;
  const std::string config = write_config(dir, DaemonSetup{});
  // A socket folder the daemon has to create itself.
  const std::string socket = dir / "run/coverd/control.sock";
  json doc = read_json(config);
  doc["control"]["socket"] = socket;
  std::ofstream(config) << doc.dump(2);
  const mode_t old_mask = ::umask(0);  // inherited by the daemon through fork and exec
  Daemon daemon(config, socket);
  ::umask(old_mask);
  ASSERT_TRUE(daemon.running);
  EXPECT_EQ(mode_of(socket), 0660u);
  for (const std::string& folder : {dir / "run", dir / "run/coverd"})
    EXPECT_EQ(mode_of(folder) & 0002, 0u) << folder << " is world-writable";
  EXPECT_EQ(daemon.stop(SIGTERM), 0);
}

// --- no TCP or UDP socket ----------------------------------------------------------------------

// The inodes of the sockets a process holds (/proc/PID/fd links "socket:[INODE]").
std::set<std::string> socket_inodes(pid_t pid) {
  std::set<std::string> inodes;
  for (const auto& entry : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd")) {
    std::error_code ec;
    const std::string target = fs::read_symlink(entry.path(), ec).string();
    if (!ec && target.starts_with("socket:[") && target.ends_with("]"))
      inodes.insert(target.substr(8, target.size() - 9));
  }
  return inodes;
}

// The inodes in /proc/net/tcp, tcp6, udp, udp6 (and raw, for good measure): the 10th column.
std::set<std::string> inet_inodes() {
  std::set<std::string> inodes;
  for (const char* table : {"tcp", "tcp6", "udp", "udp6", "raw", "raw6"}) {
    std::ifstream in(std::string("/proc/net/") + table);
    std::string line;
    std::getline(in, line);  // the header
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      std::string field;
      for (int i = 0; i < 10 && fields >> field; ++i) {
      }
      if (fields) inodes.insert(field);
    }
  }
  return inodes;
}

std::set<std::string> inet_sockets_of(pid_t pid) {
  const std::set<std::string> held = socket_inodes(pid);
  const std::set<std::string> inet = inet_inodes();
  std::set<std::string> both;
  for (const auto& inode : held)
    if (inet.count(inode)) both.insert(inode);
  return both;
}

TEST(AccessSockets, TheCheckSeesATcpListener) {
  // The detector itself: this test's own TCP listener must show up.
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  EXPECT_EQ(inet_sockets_of(::getpid()).size(), 1u);
  ::close(fd);
}

TEST_F(Access, TheDaemonHasNoTcpOrUdpSocket) {
  const pid_t pid = daemon_->child.pid;
  const std::set<std::string> held = socket_inodes(pid);
  EXPECT_FALSE(held.empty()) << "the control socket is missing from /proc/" << pid << "/fd";
  const std::set<std::string> inet = inet_sockets_of(pid);
  EXPECT_TRUE(inet.empty()) << "the daemon holds " << inet.size() << " TCP/UDP socket(s)";
}

}  // namespace
}  // namespace coverd::testing
