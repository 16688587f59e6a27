#include "config/files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <vector>

namespace coverd::files {
namespace {

std::error_code last_error() {
  return {errno, std::system_category()};
}

}  // namespace

UniqueFd& UniqueFd::operator=(UniqueFd&& other) noexcept {
  if (this != &other) reset(other.release());
  return *this;
}

void UniqueFd::reset(int fd) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
}

std::error_code write_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return last_error();
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
  return {};
}

std::error_code write_file_atomically(const std::filesystem::path& path, std::string_view bytes,
                                      mode_t mode) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  UniqueFd fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode));
  if (!fd) return last_error();
  // A half-written temporary must not outlive a failure (ENOSPC, EFBIG, EIO on fsync).
  auto fail = [&tmp](std::error_code ec) {
    ::unlink(tmp.c_str());
    return ec;
  };
  if (auto ec = write_all(fd.get(), bytes)) return fail(ec);
  if (::fsync(fd.get()) != 0) return fail(last_error());
  fd.reset();
  if (::rename(tmp.c_str(), path.c_str()) != 0) return fail(last_error());
  const std::filesystem::path folder = path.has_parent_path() ? path.parent_path() : ".";
  UniqueFd dir(::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (dir) ::fsync(dir.get());
  return {};
}

namespace {

std::string process_name(const std::string& pid) {
  std::ifstream comm("/proc/" + pid + "/comm");
  std::string command;
  std::getline(comm, command);
  return "pid " + pid + " (" + command + ")";
}

// The processes with a flock on the file `st` describes, from /proc/locks, whose lines read
// "1: FLOCK  ADVISORY  WRITE 2166 00:1a:3 0 EOF" (the device's major and minor in hex).
std::vector<std::string> flock_holders(const struct stat& st) {
  std::vector<std::string> pids;
  std::ifstream locks("/proc/locks");
  std::string line;
  while (std::getline(locks, line)) {
    std::istringstream in(line);
    std::string index, kind, mode, access, pid, where;
    if (!(in >> index >> kind)) continue;
    if (kind == "->") continue;  // a process waiting for the lock, not holding it
    if (!(in >> mode >> access >> pid >> where) || kind != "FLOCK") continue;
    unsigned major = 0, minor = 0;
    unsigned long inode = 0;
    if (std::sscanf(where.c_str(), "%x:%x:%lu", &major, &minor, &inode) != 3) continue;
    if (major == ::major(st.st_dev) && minor == ::minor(st.st_dev) && inode == st.st_ino &&
        pid.find_first_not_of("0123456789") == std::string::npos)
      pids.push_back(pid);
  }
  return pids;
}

// "pid 812 (minicom), pid 813 (coverd)" for the processes other than this one with a flock on
// `path`.
std::string flock_holders_of(const std::string& path, const std::string& self) {
  std::string found;
  if (struct stat st{}; ::stat(path.c_str(), &st) == 0) {
    for (const auto& pid : flock_holders(st)) {
      if (pid == self) continue;
      if (!found.empty()) found += ", ";
      found += process_name(pid);
    }
  }
  return found;
}

}  // namespace

std::string describe_flock_holders(const std::string& path) {
  return flock_holders_of(path, std::to_string(::getpid()));
}

namespace {

// The processes other than this one with `target` (a canonical path) open, named as
// flock_holders_of() names them.
std::string openers_of(const std::filesystem::path& target, const std::string& self) {
  namespace fs = std::filesystem;
  std::string found;
  // With error codes throughout: a process that ends mid-scan takes its /proc folder with it,
  // and a range-for's increment would throw.
  const fs::directory_iterator end;
  std::error_code ec;
  for (fs::directory_iterator proc("/proc", ec); !ec && proc != end; proc.increment(ec)) {
    const std::string name = proc->path().filename();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    if (name == self) continue;
    std::error_code fd_ec;
    for (fs::directory_iterator fd(proc->path() / "fd", fd_ec); !fd_ec && fd != end;
         fd.increment(fd_ec)) {
      std::error_code link_ec;
      if (fs::read_symlink(fd->path(), link_ec) != target) continue;
      if (!found.empty()) found += ", ";
      found += process_name(name);
      break;
    }
  }
  return found;
}

}  // namespace

std::string describe_holders(const std::string& path) {
  std::error_code ec;
  const auto target = std::filesystem::canonical(path, ec);
  if (ec) return "";
  const std::string self = std::to_string(::getpid());
  // The lock's holder, when there is one: others may hold the device open without it (an
  // emulator keeps its pty's slave open), and naming them would point at the wrong process.
  const std::string found = flock_holders_of(target.string(), self);
  return found.empty() ? openers_of(target, self) : found;
}

std::string describe_openers(const std::string& path) {
  std::error_code ec;
  const auto target = std::filesystem::canonical(path, ec);
  return ec ? "" : openers_of(target, std::to_string(::getpid()));
}

}  // namespace coverd::files
