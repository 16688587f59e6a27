#include "emulator/pty.hpp"

#include <fcntl.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <filesystem>

namespace coverd::emu {
namespace {

std::error_code last_error() {
  return {errno, std::system_category()};
}

}  // namespace

PtyPair& PtyPair::operator=(PtyPair&& other) noexcept {
  if (this != &other) {
    close();
    master_ = std::move(other.master_);
    slave_ = std::move(other.slave_);
    slave_path_ = std::move(other.slave_path_);
    link_path_ = std::move(other.link_path_);
  }
  return *this;
}

PtyPair PtyPair::open(const std::string& link_path, std::error_code& ec, std::string& detail) {
  PtyPair pair;
  pair.master_.reset(::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC));
  std::array<char, 128> name{};
  if (!pair.master_ || ::grantpt(pair.master_.get()) != 0 || ::unlockpt(pair.master_.get()) != 0 ||
      ::ptsname_r(pair.master_.get(), name.data(), name.size()) != 0) {
    ec = last_error();
    detail = "cannot open a pseudo-terminal: " + ec.message();
    return {};
  }
  pair.slave_path_ = name.data();
  pair.slave_.reset(::open(pair.slave_path_.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC));
  termios tio{};
  if (!pair.slave_ || ::tcgetattr(pair.slave_.get(), &tio) != 0) {
    ec = last_error();
    detail = "cannot open " + pair.slave_path_ + ": " + ec.message();
    return {};
  }
  // Raw from the start: in the default cooked mode the slave would echo our replies back to us.
  ::cfmakeraw(&tio);
  tio.c_cflag |= CSTOPB | CLOCAL | CREAD;
  ::cfsetispeed(&tio, B38400);
  ::cfsetospeed(&tio, B38400);
  if (::tcsetattr(pair.slave_.get(), TCSANOW, &tio) != 0) {
    ec = last_error();
    detail = "cannot configure " + pair.slave_path_ + ": " + ec.message();
    return {};
  }
  if (!link_path.empty()) {
    struct stat st {};
    if (::lstat(link_path.c_str(), &st) == 0 && !S_ISLNK(st.st_mode)) {
      ec = std::make_error_code(std::errc::file_exists);
      detail = link_path + " exists and is not a symlink; not replacing it";
      return {};
    }
    // Atomic replacement, so a client never sees the link missing.
    const std::string tmp = link_path + ".tmp." + std::to_string(::getpid());
    ::unlink(tmp.c_str());
    if (::symlink(pair.slave_path_.c_str(), tmp.c_str()) != 0 ||
        ::rename(tmp.c_str(), link_path.c_str()) != 0) {
      ec = last_error();
      detail = "cannot create the link " + link_path + ": " + ec.message();
      ::unlink(tmp.c_str());
      return {};
    }
    pair.link_path_ = link_path;
  }
  ec.clear();
  return pair;
}

void PtyPair::close(bool unlink_symlink) {
  if (unlink_symlink && !link_path_.empty()) {
    std::error_code ec;
    if (std::filesystem::read_symlink(link_path_, ec) == slave_path_) ::unlink(link_path_.c_str());
  }
  link_path_.clear();
  slave_.reset();
  master_.reset();
}

}  // namespace coverd::emu
