#pragma once
// The two small systemd protocols, spoken directly: sd_notify (datagrams of "KEY=VALUE" lines
// to $NOTIFY_SOCKET, a path or an abstract "@name") and socket activation (sd_listen_fds:
// descriptors from 3 on, $LISTEN_FDS of them, meant for us when $LISTEN_PID is our pid).
// Neither needs libsystemd. Thread-bound.

#include <chrono>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "config/files.hpp"

namespace coverd::daemon {

class Notifier {
 public:
  // From $NOTIFY_SOCKET and $WATCHDOG_USEC / $WATCHDOG_PID; disabled when they are unset.
  static Notifier from_environment();
  Notifier() = default;

  bool enabled() const { return static_cast<bool>(fd_); }
  // Sends one message such as "READY=1\nSTATUS=idle". False when disabled or the send failed.
  bool send(std::string_view message) const;
  // How often to send WATCHDOG=1 (half of $WATCHDOG_USEC), when systemd asked for it.
  std::optional<std::chrono::microseconds> watchdog_interval() const { return watchdog_; }

 private:
  files::UniqueFd fd_;
  std::string address_;
  std::optional<std::chrono::microseconds> watchdog_;
};

// True when stderr is the journal's stream ($JOURNAL_STREAM names its device and inode): each
// line may then begin with its syslog priority, "<3>" for an error (sd-daemon(3)).
bool stderr_is_journal();

// The sd-daemon prefix for a spdlog level number (0 trace .. 5 critical): "<7>" .. "<2>".
std::string_view journal_priority(int spdlog_level);

// The descriptors systemd handed over (sd_listen_fds with unset_environment): each marked
// close-on-exec, the variables removed. Empty when there are none or they are not for us.
std::vector<files::UniqueFd> listen_fds();

}  // namespace coverd::daemon
