// config/files: the atomic writer every component's files go through, and the flock holders
// that errors name.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "config/files.hpp"

namespace coverd::files {
namespace {

namespace fs = std::filesystem;

struct TempDir {
  fs::path path = fs::temp_directory_path() /
                  ("coverd-files-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
  static inline int counter = 0;
};

std::string read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string read_comm() {
  std::ifstream comm("/proc/self/comm");
  std::string name;
  std::getline(comm, name);
  return name;
}

TEST(AtomicWrite, ReplacesTheFileWholeAndLeavesNoTemporary) {
  TempDir dir;
  const fs::path file = dir.path / "summary.json";
  ASSERT_FALSE(write_file_atomically(file, "{\"a\":1}\n"));
  ASSERT_FALSE(write_file_atomically(file, std::string("\x89PNG\0\r\n", 7)));
  EXPECT_EQ(read_all(file), std::string("\x89PNG\0\r\n", 7));  // bytes, not text
  EXPECT_FALSE(fs::exists(dir.path / "summary.json.tmp"));
  EXPECT_TRUE(write_file_atomically(dir.path / "missing" / "summary.json", "{}"));
}

TEST(AtomicWrite, AFailedWriteKeepsTheOldFileAndLeavesNoTemporary) {
  TempDir dir;
  const fs::path file = dir.path / "summary.json";
  ASSERT_FALSE(write_file_atomically(file, "{\"state\":\"running\"}\n"));
  // The temporary lands on a full disk: ENOSPC on write.
  fs::create_symlink("/dev/full", dir.path / "summary.json.tmp");
  const auto ec = write_file_atomically(file, "{\"state\":\"finished\"}\n");
  EXPECT_EQ(ec, std::errc::no_space_on_device) << ec.message();
  EXPECT_EQ(read_all(file), "{\"state\":\"running\"}\n");
  EXPECT_FALSE(fs::exists(fs::symlink_status(dir.path / "summary.json.tmp")));
}

TEST(AtomicWrite, ANewFileTakesTheModeGiven) {
  TempDir dir;
  const mode_t old_mask = ::umask(022);
  ASSERT_FALSE(write_file_atomically(dir.path / "private", "x", 0640));
  ASSERT_FALSE(write_file_atomically(dir.path / "shared", "x"));
  ::umask(old_mask);
  struct stat st {};
  ASSERT_EQ(::stat((dir.path / "private").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);
  ASSERT_EQ(::stat((dir.path / "shared").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
}

TEST(AtomicWrite, AFileNamedWithoutAFolderIsWrittenInTheWorkingDirectory) {
  TempDir dir;
  const fs::path before = fs::current_path();
  fs::current_path(dir.path);
  const auto ec = write_file_atomically("here.json", "{}");
  fs::current_path(before);
  ASSERT_FALSE(ec) << ec.message();
  EXPECT_EQ(read_all(dir.path / "here.json"), "{}");
}

// A child process that opens `file` (and locks it, with `lock`) and holds it until killed.
struct ChildHolding {
  pid_t pid = -1;
  bool holds = false;  // the child opened (and locked) the file
  ChildHolding(const fs::path& file, bool lock) {
    int ready[2];
    if (::pipe(ready) != 0) return;
    pid = ::fork();
    if (pid == 0) {
      const int own = ::open(file.c_str(), O_RDONLY);
      const char byte = own >= 0 && (!lock || ::flock(own, LOCK_EX) == 0) ? 'y' : 'n';
      [[maybe_unused]] const ssize_t n = ::write(ready[1], &byte, 1);
      ::pause();
      ::_exit(0);
    }
    ::close(ready[1]);
    char byte = 0;
    holds = ::read(ready[0], &byte, 1) == 1 && byte == 'y';
    ::close(ready[0]);
  }
  ~ChildHolding() { stop(); }
  void stop() {
    if (pid <= 0) return;
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    pid = -1;
  }
  std::string named() const { return "pid " + std::to_string(pid) + " (" + read_comm() + ")"; }
};

TEST(FlockHolders, OurOwnLockIsNoOtherHolderButAChildsIs) {
  TempDir dir;
  const fs::path file = dir.path / "locked";
  std::ofstream(file) << "x";
  UniqueFd fd(::open(file.c_str(), O_RDONLY | O_CLOEXEC));
  ASSERT_TRUE(fd);
  ASSERT_EQ(::flock(fd.get(), LOCK_EX), 0);
  EXPECT_EQ(describe_flock_holders(file.string()), "");
  EXPECT_EQ(describe_holders(file.string()), "");
  // A forked child shares the open file description, and with it the lock; /proc/locks names
  // the process that took it, so a lock taken in the child is the child's.
  fd.reset();
  ChildHolding child(file, true);
  ASSERT_TRUE(child.holds);
  EXPECT_EQ(describe_flock_holders(file.string()), child.named());
}

// The scan a serial port's open makes for programs that hold it without a lock (ModemManager).
TEST(Openers, AnotherProcessWithTheFileOpenIsNamedButWeAreNot) {
  TempDir dir;
  const fs::path file = dir.path / "port";
  std::ofstream(file) << "x";
  UniqueFd ours(::open(file.c_str(), O_RDONLY | O_CLOEXEC));
  ASSERT_TRUE(ours);
  EXPECT_EQ(describe_openers(file.string()), "");
  ChildHolding child(file, false);
  ASSERT_TRUE(child.holds);
  // Through another name for the same file, as a udev symlink names a port.
  const fs::path link = dir.path / "by-id";
  fs::create_symlink(file, link);
  EXPECT_EQ(describe_openers(link.string()), child.named());
  EXPECT_EQ(describe_holders(file.string()), child.named()) << "no lock: the openers hold it";
  child.stop();
  EXPECT_EQ(describe_openers(file.string()), "");
}

}  // namespace
}  // namespace coverd::files
