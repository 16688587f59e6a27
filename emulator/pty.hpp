#pragma once
// A pseudo-terminal pair for the emulator: the master end for us, a raw-mode slave for the
// robot's client, and an optional symlink naming the slave. The slave stays open on our side
// too, so the master never reads EIO between two clients. RAII: closing removes the symlink
// when it still points at this pty.

#include <string>
#include <system_error>

#include "config/files.hpp"

namespace coverd::emu {

class PtyPair {
 public:
  // Opens a pair; points `link_path` (if not empty) at the slave, replacing an old symlink but
  // never a regular file. On failure returns a closed pair and sets ec and detail.
  static PtyPair open(const std::string& link_path, std::error_code& ec, std::string& detail);

  PtyPair() = default;
  PtyPair(PtyPair&&) noexcept = default;
  PtyPair& operator=(PtyPair&& other) noexcept;
  ~PtyPair() { close(); }

  // Hands the master descriptor over (to an Asio stream); the pair keeps the slave.
  int release_master() { return master_.release(); }
  const std::string& slave_path() const { return slave_path_; }
  const std::string& link_path() const { return link_path_; }
  // Closes the slave and, if we still own it, the master; removes the symlink if it points here
  // and `unlink_symlink` is true.
  void close(bool unlink_symlink = true);

 private:
  files::UniqueFd master_;
  files::UniqueFd slave_;
  std::string slave_path_;
  std::string link_path_;
};

}  // namespace coverd::emu
