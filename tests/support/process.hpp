#pragma once
// Test helper: run one of our programs as a child process, with its output captured.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace coverd::testing {

struct Child {
  pid_t pid = -1;
  int out_fd = -1;
  int err_fd = -1;

  // Reads stdout up to the first newline (or until the deadline).
  std::string first_line(std::chrono::milliseconds timeout) {
    std::string line;
    const auto end = std::chrono::steady_clock::now() + timeout;
    char c;
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{out_fd, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      if (::read(out_fd, &c, 1) != 1) break;
      if (c == '\n') break;
      line += c;
    }
    return line;
  }

  // Sends `sig` (0 for none), collects the rest of the output and the exit status. Both pipes
  // are read together, so a child writing much to one is never stuck on it while the other is
  // read. A child sent a signal that has not ended `grace` later is killed (a test that hangs
  // there fails in seconds, not at ctest's timeout).
  int finish(int sig, std::string* out = nullptr, std::string* err = nullptr,
             std::chrono::milliseconds grace = std::chrono::seconds(20)) {
    if (sig) ::kill(pid, sig);
    const auto kill_at = std::chrono::steady_clock::now() + grace;
    bool killed = sig == 0 || sig == SIGKILL;
    std::string* into[2] = {out, err};
    pollfd fds[2] = {{out_fd, POLLIN, 0}, {err_fd, POLLIN, 0}};
    while (fds[0].fd >= 0 || fds[1].fd >= 0) {
      if (!killed && std::chrono::steady_clock::now() >= kill_at) {
        ::kill(pid, SIGKILL);
        killed = true;
      }
      if (::poll(fds, 2, 100) < 0 && errno != EINTR) break;
      for (int k = 0; k < 2; ++k) {
        if (fds[k].fd < 0 || fds[k].revents == 0) continue;
        char buf[4096];
        const ssize_t n = ::read(fds[k].fd, buf, sizeof buf);
        if (n > 0) {
          if (into[k]) into[k]->append(buf, static_cast<std::size_t>(n));
        } else {
          ::close(fds[k].fd);
          fds[k].fd = -1;  // poll skips it
        }
      }
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
};

// Starts argv (argv[0] a path, or a name looked up in PATH) with extra environment variables.
inline Child spawn(const std::vector<std::string>& argv,
                   const std::vector<std::pair<std::string, std::string>>& env = {}) {
  int out[2], err[2];
  if (::pipe2(out, O_CLOEXEC) != 0 || ::pipe2(err, O_CLOEXEC) != 0)
    throw std::runtime_error("pipe");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out[1], 1);
    ::dup2(err[1], 2);
    for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    ::execvp(args[0], args.data());
    ::_exit(127);
  }
  ::close(out[1]);
  ::close(err[1]);
  return {pid, out[0], err[0]};
}

struct Outcome {
  int code = -1;
  std::string out;
  std::string err;
};

// Runs to completion (the program must end by itself).
inline Outcome run(const std::vector<std::string>& argv) {
  Child child = spawn(argv);
  Outcome o;
  o.code = child.finish(0, &o.out, &o.err);
  return o;
}

}  // namespace coverd::testing
