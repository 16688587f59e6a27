// The daemon's pure parts: the JSON-RPC codec, base64, the access rule, records, sd_notify.

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "daemon/service/base64.hpp"
#include "daemon/service/json_rpc.hpp"
#include "daemon/service/notify.hpp"
#include "daemon/service/peer_access.hpp"
#include "daemon/service/records.hpp"

namespace coverd::daemon {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct TempDir {
  fs::path path = fs::temp_directory_path() /
                  ("coverd-svc-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
  static inline int counter = 0;
};

TEST(JsonRpc, ParsesRequestsAndNotifications) {
  auto p = rpc::parse_request(R"({"jsonrpc":"2.0","id":7,"method":"start","params":{"name":"a"}})");
  ASSERT_TRUE(p.request);
  EXPECT_EQ(p.request->id, 7);
  EXPECT_FALSE(p.request->notification);
  EXPECT_EQ(p.request->method, "start");
  EXPECT_EQ(p.request->params["name"], "a");
  p = rpc::parse_request("{\"jsonrpc\":\"2.0\",\"method\":\"status\"}\r");
  ASSERT_TRUE(p.request);
  EXPECT_TRUE(p.request->notification);
  EXPECT_TRUE(p.request->params.is_object());
  p = rpc::parse_request(R"({"jsonrpc":"2.0","id":"x","method":"status","extra":1})");
  ASSERT_TRUE(p.request);
  EXPECT_EQ(p.request->id, "x");
  // Positional params are refused; for a notification the refusal is not to be answered.
  p = rpc::parse_request(R"({"jsonrpc":"2.0","id":3,"method":"status","params":[1]})");
  ASSERT_TRUE(p.error);
  EXPECT_FALSE(p.notification);
  p = rpc::parse_request(R"({"jsonrpc":"2.0","method":"status","params":[1]})");
  ASSERT_TRUE(p.error);
  EXPECT_TRUE(p.notification);
}

TEST(JsonRpc, MalformedRequestsGetTheirCodes) {
  struct Case {
    std::string line;
    rpc::Code code;
    std::string cls;
  };
  const std::vector<Case> cases = {
      {"", rpc::Code::parse_error, "parse_error"},
      {"{", rpc::Code::parse_error, "parse_error"},
      {"\"text\"", rpc::Code::invalid_request, "invalid_request"},
      {"[]", rpc::Code::invalid_request, "invalid_request"},
      {R"({"id":1,"method":"status"})", rpc::Code::invalid_request, "invalid_request"},
      {R"({"jsonrpc":2.0,"id":1,"method":"status"})", rpc::Code::invalid_request,
       "invalid_request"},
      {R"({"jsonrpc":"2.0","id":[1],"method":"status"})", rpc::Code::invalid_request,
       "invalid_request"},
      {R"({"jsonrpc":"2.0","id":true,"method":"status"})", rpc::Code::invalid_request,
       "invalid_request"},
      {R"({"jsonrpc":"2.0","id":1,"method":5})", rpc::Code::invalid_request, "invalid_request"},
      {R"({"jsonrpc":"2.0","id":1,"method":"x","params":3})", rpc::Code::invalid_request,
       "invalid_request"},
      {R"({"jsonrpc":"2.0","id":1,"method":"x","params":[1]})", rpc::Code::invalid_params,
       "invalid_params"},
      {"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"\xff\xfe\"}", rpc::Code::parse_error,
       "parse_error"},
      {std::string(100, '[') + std::string(100, ']'), rpc::Code::invalid_request, "too_deep"},
      {std::string(rpc::kMaxLineBytes + 1, ' '), rpc::Code::invalid_request, "line_too_long"},
  };
  for (const auto& c : cases) {
    const auto p = rpc::parse_request(c.line);
    ASSERT_TRUE(p.error) << c.line.substr(0, 80);
    EXPECT_EQ(p.error->code, c.code) << c.line.substr(0, 80);
    EXPECT_EQ(p.error->cls, c.cls) << c.line.substr(0, 80);
  }
  // The id survives into the error when it could be read.
  EXPECT_EQ(rpc::parse_request(R"({"jsonrpc":"1.0","id":9,"method":"x"})").id, 9);
}

TEST(JsonRpc, BuildsLines) {
  EXPECT_EQ(rpc::result_line(3, {{"run", "r"}}), R"({"id":3,"jsonrpc":"2.0","result":{"run":"r"}})"
                                                 "\n");
  const json e = json::parse(rpc::error_line(nullptr, rpc::make_error(rpc::Code::no_run, "none")));
  EXPECT_EQ(e["error"]["code"], -32002);
  EXPECT_EQ(e["error"]["data"]["class"], "no_run");
  EXPECT_TRUE(e["id"].is_null());
  // Invalid UTF-8 in a string is replaced, never thrown on.
  EXPECT_NO_THROW(rpc::notification_line("link", {{"message", "\xff"}}));
}

TEST(Base64, RoundTrips) {
  for (const std::string text : {"", "f", "fo", "foo", "foob", "fooba", "foobar"}) {
    const std::vector<unsigned char> bytes(text.begin(), text.end());
    const auto decoded = base64_decode(base64_encode(bytes));
    ASSERT_TRUE(decoded);
    EXPECT_EQ(*decoded, bytes);
  }
  EXPECT_EQ(base64_encode(std::vector<unsigned char>{'f', 'o', 'o', 'b'}), "Zm9vYg==");
  EXPECT_FALSE(base64_decode("Zm9"));
  EXPECT_FALSE(base64_decode("Zm=v"));
  EXPECT_FALSE(base64_decode("Zm9*"));
}

TEST(PeerAccess, RootTheDaemonsUserAndTheGroupMayControl) {
  const uid_t me = 990;
  const gid_t group = 991;
  PeerCredentials root{1, 0, 0, {}};
  PeerCredentials self{1, me, 5, {}};
  PeerCredentials primary{1, 1000, group, {}};
  PeerCredentials member{1, 1000, 1000, {27, group}};
  PeerCredentials stranger{1, 1000, 1000, {27}};
  PeerCredentials unknown;
  EXPECT_TRUE(may_control(root, me, group));
  EXPECT_TRUE(may_control(self, me, group));
  EXPECT_TRUE(may_control(primary, me, group));
  EXPECT_TRUE(may_control(member, me, group));
  EXPECT_FALSE(may_control(stranger, me, group));
  EXPECT_FALSE(may_control(unknown, me, group));
  EXPECT_FALSE(may_control(member, me, std::nullopt));
}

TEST(PeerAccess, ReadsTheCredentialsOfASocketPair) {
  int fds[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, fds), 0);
  const auto peer = peer_credentials(fds[0]);
  EXPECT_EQ(peer.uid, ::geteuid());
  EXPECT_EQ(peer.pid, ::getpid());
  ::close(fds[0]);
  ::close(fds[1]);
}

// Every run's summary, oldest first, as the runs method pages through them.
std::vector<json> summaries(const RunRecords& records) {
  std::vector<json> runs;
  for (const auto& id : records.ids()) runs.push_back(records.summary(id));
  return runs;
}

std::vector<std::string> ids(const std::vector<RunRecords::Marked>& marked) {
  std::vector<std::string> out;
  for (const auto& m : marked) out.push_back(m.id);
  return out;
}

TEST(Records, CreateAppendAndMarkInterrupted) {
  TempDir dir;
  RunRecords records(dir.path / "runs");
  std::string id, detail;
  RunFiles files;
  ASSERT_FALSE(records.create("first", {{"camera", "none"}}, true, id, files, detail)) << detail;
  EXPECT_FALSE(files.metrics.append({{"t_s", 1.0}, {"D_a", 0.1}}));
  EXPECT_FALSE(files.metrics.append({{"t_s", 2.0}, {"D_a", 0.2}, {"C", 41.5}, {"C_stale", true}}));
  EXPECT_FALSE(files.odometry.append({{"t_s", 2.0}}));
  EXPECT_FALSE(files.trace.append({{"t_s", 2.0}}));
  {
    // A write cut short by SIGKILL: a partial last line.
    std::ofstream(files.dir / "metrics.jsonl", std::ios::app) << R"({"t_s": 3.0, "D_)";
  }
  std::string id2;
  RunFiles files2;
  ASSERT_FALSE(records.create("second", {}, false, id2, files2, detail));
  EXPECT_NE(id, id2);
  EXPECT_FALSE(fs::exists(files2.dir / "trace.jsonl"));
  ASSERT_FALSE(records.write_summary(id2, {{"run", id2}, {"state", "finished"}}));

  const auto marked = records.mark_interrupted();
  ASSERT_EQ(ids(marked), std::vector<std::string>{id});
  EXPECT_EQ(marked[0].problem, "");
  const auto runs = summaries(records);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0]["run"], id);
  EXPECT_EQ(runs[0]["state"], "interrupted");
  EXPECT_EQ(runs[0]["name"], "first");
  EXPECT_EQ(runs[0]["t_s"], 2.0);  // from the last whole metrics line
  EXPECT_EQ(runs[0]["C"], 41.5);
  EXPECT_EQ(runs[0]["C_stale"], true) << "the camera was down: C is not current";
  EXPECT_EQ(runs[1]["state"], "finished");
  std::ifstream in(files.dir / "metrics.jsonl");
  int lines = 0;
  for (std::string line; std::getline(in, line); ++lines) EXPECT_TRUE(json::accept(line)) << line;
  EXPECT_EQ(lines, 2);
  EXPECT_TRUE(records.mark_interrupted().empty());  // marked once
}

// A summary that cannot be read (a disk error, a hand edit) is not written over: it is kept
// beside the record, which is marked interrupted and says so.
TEST(Records, AnUnreadableSummaryIsKeptAsideNotWrittenOver) {
  TempDir dir;
  RunRecords records(dir.path / "runs");
  std::string id, detail;
  RunFiles files;
  ASSERT_FALSE(records.create("", {}, false, id, files, detail)) << detail;
  ASSERT_FALSE(records.write_summary(id, {{"run", id}, {"state", "finished"}, {"C", 97.5}}));
  std::ofstream(files.dir / "summary.json", std::ios::app) << "garbage";
  const auto marked = records.mark_interrupted();
  ASSERT_EQ(ids(marked), std::vector<std::string>{id});
  EXPECT_EQ(marked[0].problem, "");
  EXPECT_NE(marked[0].note.find("summary.json.unreadable"), std::string::npos) << marked[0].note;
  std::ifstream kept(files.dir / "summary.json.unreadable");
  std::string text((std::istreambuf_iterator<char>(kept)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("97.5"), std::string::npos) << text;
  EXPECT_EQ(summaries(records).at(0)["state"], "interrupted");
  EXPECT_TRUE(records.mark_interrupted().empty());  // marked once
}

// A record found unfinished whose summary cannot be written says so (it was dropped in silence).
TEST(Records, AMarkThatCannotBeWrittenIsAProblemNamed) {
  TempDir dir;
  RunRecords records(dir.path / "runs");
  std::string id, detail;
  RunFiles files;
  ASSERT_FALSE(records.create("", {}, false, id, files, detail)) << detail;
  // The summary's temporary cannot be made, not even by root: a folder is in its place.
  fs::create_directories(files.dir / "summary.json.tmp" / "x");
  const auto marked = records.mark_interrupted();
  ASSERT_EQ(ids(marked), std::vector<std::string>{id});
  EXPECT_NE(marked[0].problem.find("summary.json"), std::string::npos) << marked[0].problem;
}

TEST(Records, AFolderThatCannotBeMadeIsAnErrorValue) {
  TempDir dir;
  std::ofstream(dir.path / "runs") << "a file where the folder should be";
  RunRecords records(dir.path / "runs");
  std::string id, detail;
  RunFiles files;
  EXPECT_TRUE(records.create("", {}, false, id, files, detail));
  EXPECT_NE(detail.find("runs"), std::string::npos) << detail;
  EXPECT_TRUE(summaries(records).empty());
  EXPECT_TRUE(records.mark_interrupted().empty());
}

TEST(Records, ALineThatDoesNotFitIsTakenBackWhole) {
  TempDir dir;
  const fs::path file = dir.path / "odometry.jsonl";
  // In a child: RLIMIT_FSIZE would cut this test binary's own files short too.
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::signal(SIGXFSZ, SIG_IGN);
    const rlimit limit{1000, RLIM_INFINITY};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    JsonLines lines;
    if (lines.open(file)) ::_exit(2);
    for (int i = 0; i < 100; ++i) {
      const auto ec = lines.append({{"t_s", i}, {"pad", std::string(90, 'x')}});
      if (ec) ::_exit(ec == std::errc::file_too_large ? 0 : 3);
    }
    ::_exit(4);  // the limit never bit
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  std::ifstream in(file, std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');  // 1000 bytes hold 8 whole lines of 118; the 9th went back
  EXPECT_LT(text.size(), 1000u);
  std::istringstream lines(text);
  int n = 0;
  for (std::string line; std::getline(lines, line); ++n) EXPECT_EQ(json::parse(line)["t_s"], n);
  EXPECT_GT(n, 3);
}

TEST(Records, StaleTemporariesGoWhenTheRecordIsMarked) {
  TempDir dir;
  RunRecords records(dir.path / "runs");
  std::string id, detail;
  RunFiles files;
  ASSERT_FALSE(records.create("", {}, false, id, files, detail)) << detail;
  // A kill between writing a summary's temporary and its rename.
  std::ofstream(files.dir / "summary.json.tmp") << R"({"state":"fini)";
  std::ofstream(files.dir / "map.png.tmp") << "\x89PNG";  // and of the map's
  EXPECT_EQ(ids(records.mark_interrupted()), std::vector<std::string>{id});
  EXPECT_FALSE(fs::exists(files.dir / "summary.json.tmp"));
  EXPECT_FALSE(fs::exists(files.dir / "map.png.tmp"));
  EXPECT_EQ(summaries(records).at(0)["state"], "interrupted");
}

TEST(Notify, SendsDatagramsToNotifySocketAndReadsTheWatchdog) {
  TempDir dir;
  const std::string path = (dir.path / "notify").string();
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "3000000", 1);
  ::unsetenv("WATCHDOG_PID");
  const Notifier n = Notifier::from_environment();
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  ASSERT_TRUE(n.enabled());
  ASSERT_TRUE(n.watchdog_interval());
  EXPECT_EQ(n.watchdog_interval()->count(), 1500000);
  EXPECT_TRUE(n.send("READY=1\nSTATUS=idle"));
  char buf[256];
  const ssize_t got = ::recv(fd, buf, sizeof buf, 0);
  EXPECT_EQ(std::string(buf, static_cast<std::size_t>(std::max<ssize_t>(got, 0))),
            "READY=1\nSTATUS=idle");
  ::close(fd);
  EXPECT_FALSE(Notifier::from_environment().enabled());
}

// Under systemd, stderr is the journal's stream when $JOURNAL_STREAM names its device and inode;
// a variable inherited from elsewhere (stderr redirected since) is not taken.
TEST(Notify, TheJournalIsKnownByItsStreamAndTakesPriorities) {
  struct stat st {};
  ASSERT_EQ(::fstat(STDERR_FILENO, &st), 0);
  const std::string ours = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  ::setenv("JOURNAL_STREAM", ours.c_str(), 1);
  EXPECT_TRUE(stderr_is_journal());
  ::setenv("JOURNAL_STREAM",
           (std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino + 1)).c_str(), 1);
  EXPECT_FALSE(stderr_is_journal());
  ::setenv("JOURNAL_STREAM", "junk", 1);
  EXPECT_FALSE(stderr_is_journal());
  ::unsetenv("JOURNAL_STREAM");
  EXPECT_FALSE(stderr_is_journal());
  EXPECT_EQ(journal_priority(2), "<6>");  // info
  EXPECT_EQ(journal_priority(3), "<4>");  // warn
  EXPECT_EQ(journal_priority(4), "<3>");  // err
  EXPECT_EQ(journal_priority(5), "<2>");  // critical
  EXPECT_EQ(journal_priority(1), "<7>");  // debug
}

TEST(Notify, ListenFdsAreOnlyTakenWhenMeantForUs) {
  ::setenv("LISTEN_PID", std::to_string(::getpid() + 1).c_str(), 1);
  ::setenv("LISTEN_FDS", "1", 1);
  EXPECT_TRUE(listen_fds().empty());
  EXPECT_EQ(std::getenv("LISTEN_FDS"), nullptr);  // unset either way
  EXPECT_TRUE(listen_fds().empty());
}

}  // namespace
}  // namespace coverd::daemon
