#pragma once
// Files and descriptors, for every component: an owned descriptor, a file written whole or not
// at all, and who holds a file (for errors that name the other process).

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>

namespace coverd::files {

// Owns a POSIX descriptor; -1 is none.
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  UniqueFd(UniqueFd&& other) noexcept : fd_(other.release()) {}
  UniqueFd& operator=(UniqueFd&& other) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd() { reset(); }

  int get() const { return fd_; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }
  void reset(int fd = -1);
  explicit operator bool() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

// Writes all of `bytes`, resuming after EINTR and short writes.
std::error_code write_all(int fd, std::string_view bytes);

// `path` holds `bytes` whole or is left as it was: they go to "<path>.tmp" beside it, are
// synced, and the temporary is renamed over `path` (then the folder is synced). A failure
// removes the temporary. `mode` is for a new file, before the umask.
std::error_code write_file_atomically(const std::filesystem::path& path, std::string_view bytes,
                                      mode_t mode = 0666);

// Who holds a flock on `path` (a file, a device or a folder), as "pid 812 (coverd)", from
// /proc/locks; "" when no other process does.
std::string describe_flock_holders(const std::string& path);

// Who holds `path`, as "pid 812 (minicom)", or "" when no other process is found: the holder
// of a flock on it, else every process with it open (/proc/<pid>/fd, which needs permission to
// read other users' fd tables).
std::string describe_holders(const std::string& path);

// Every other process with `path` open, as describe_holders() names them, or "" (none found, or
// none this process may look at).
std::string describe_openers(const std::string& path);

}  // namespace coverd::files
