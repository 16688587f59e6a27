// The production serial link's failure modes, on paths any machine has: a missing device, a
// file that is not a terminal, a pty already held by another opener, an unsupported baud.

#include "khepera/serial_link.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <filesystem>
#include <fstream>

#include "emulator/pty.hpp"

namespace coverd::khepera {
namespace {

TEST(SerialLink, MissingDeviceNamesThePath) {
  boost::asio::io_context io;
  std::error_code ec;
  std::string detail;
  auto link = SerialLink::open(io.get_executor(), "/dev/ttyNOPE42", 38400, ec, detail);
  EXPECT_FALSE(link);
  EXPECT_EQ(ec, std::errc::no_such_file_or_directory);
  EXPECT_NE(detail.find("/dev/ttyNOPE42"), std::string::npos) << detail;
}

TEST(SerialLink, ARegularFileIsNotATerminal) {
  const auto path =
      std::filesystem::temp_directory_path() / ("coverd-not-a-tty-" + std::to_string(::getpid()));
  std::ofstream(path) << "x";
  boost::asio::io_context io;
  std::error_code ec;
  std::string detail;
  auto link = SerialLink::open(io.get_executor(), path, 38400, ec, detail);
  EXPECT_FALSE(link);
  EXPECT_EQ(ec, LinkError::not_a_tty);
  std::filesystem::remove(path);
}

TEST(SerialLink, UnsupportedBaudIsRefused) {
  boost::asio::io_context io;
  std::error_code ec;
  std::string detail;
  EXPECT_FALSE(SerialLink::open(io.get_executor(), "/dev/null", 12345, ec, detail));
  EXPECT_NE(detail.find("12345"), std::string::npos);
  EXPECT_TRUE(is_supported_baud(9600));
  EXPECT_TRUE(is_supported_baud(115200));
  EXPECT_FALSE(is_supported_baud(4800));
}

TEST(SerialLink, ASecondOpenOfAHeldPortIsRefusedNamingTheHolder) {
  std::error_code ec;
  std::string detail;
  auto pty = emu::PtyPair::open("", ec, detail);
  ASSERT_FALSE(ec) << detail;
  boost::asio::io_context io;
  auto first = SerialLink::open(io.get_executor(), pty.slave_path(), 38400, ec, detail);
  ASSERT_TRUE(first) << detail;
  auto second = SerialLink::open(io.get_executor(), pty.slave_path(), 38400, ec, detail);
  EXPECT_FALSE(second);
  EXPECT_EQ(ec, LinkError::in_use) << ec.message();
  EXPECT_NE(detail.find("in use"), std::string::npos) << detail;
  // On a pty by flock alone: TIOCEXCL would outlive a client killed before it closes, for as
  // long as the emulator holds the slave, and lock out every user but root.
  const int probe = ::open(pty.slave_path().c_str(), O_RDWR | O_NOCTTY);
  ASSERT_GE(probe, 0);
  int exclusive = -1;
  ASSERT_EQ(::ioctl(probe, TIOCGEXCL, &exclusive), 0);
  EXPECT_EQ(exclusive, 0);
  ::close(probe);
  // Closing the first releases the port: the next open succeeds.
  first.reset();
  auto third = SerialLink::open(io.get_executor(), pty.slave_path(), 38400, ec, detail);
  EXPECT_TRUE(third) << detail;
}

// A child that opens `path`, takes its flock when `lock`, says so on `ready` and waits until
// the write end of the `hold` pipe is closed. Returns its pid.
pid_t hold_in_child(const std::string& path, bool lock, int ready, const int (&hold)[2]) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  ::close(hold[1]);
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY);
  const char ok = fd >= 0 && (!lock || ::flock(fd, LOCK_EX | LOCK_NB) == 0) ? 'y' : 'n';
  if (::write(ready, &ok, 1) != 1) ::_exit(1);
  char byte;
  while (::read(hold[0], &byte, 1) > 0) {
  }
  ::_exit(0);
}

// The emulator keeps its pty's slave open: the refusal names the process with the lock, not it.
TEST(SerialLink, AHeldPortNamesTheProcessWithTheLockNotOthersThatHaveItOpen) {
  std::error_code ec;
  std::string detail;
  auto pty = emu::PtyPair::open("", ec, detail);
  ASSERT_FALSE(ec) << detail;
  int ready[2], hold[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(hold), 0);
  const pid_t opener = hold_in_child(pty.slave_path(), false, ready[1], hold);
  const pid_t locker = hold_in_child(pty.slave_path(), true, ready[1], hold);
  ::close(hold[0]);
  char a = 0, b = 0;
  ASSERT_EQ(::read(ready[0], &a, 1), 1);
  ASSERT_EQ(::read(ready[0], &b, 1), 1);
  EXPECT_EQ(std::string() + a + b, "yy");
  boost::asio::io_context io;
  auto link = SerialLink::open(io.get_executor(), pty.slave_path(), 38400, ec, detail);
  ::close(hold[1]);  // the children end
  ::waitpid(opener, nullptr, 0);
  ::waitpid(locker, nullptr, 0);
  ::close(ready[0]);
  ::close(ready[1]);
  EXPECT_FALSE(link);
  EXPECT_EQ(ec, LinkError::in_use) << ec.message();
  EXPECT_NE(detail.find("in use by pid " + std::to_string(locker) + " ("), std::string::npos)
      << detail;
  EXPECT_EQ(detail.find("pid " + std::to_string(opener)), std::string::npos) << detail;
}

// A wrong serial.device (someone's terminal) must not be left in raw 8N2 once the link lets go.
TEST(SerialLink, TheTtysOwnSettingsAreBackAfterClose) {
  std::error_code ec;
  std::string detail;
  auto pty = emu::PtyPair::open("", ec, detail);
  ASSERT_FALSE(ec) << detail;
  const int fd = ::open(pty.slave_path().c_str(), O_RDWR | O_NOCTTY);
  ASSERT_GE(fd, 0);
  termios cooked{};
  ASSERT_EQ(::tcgetattr(fd, &cooked), 0);
  cooked.c_lflag |= ICANON | ECHO;
  cooked.c_cflag &= ~static_cast<tcflag_t>(CSTOPB);
  ASSERT_EQ(::tcsetattr(fd, TCSANOW, &cooked), 0);
  boost::asio::io_context io;
  auto link = SerialLink::open(io.get_executor(), pty.slave_path(), 38400, ec, detail);
  ASSERT_TRUE(link) << detail;
  termios now{};
  ASSERT_EQ(::tcgetattr(fd, &now), 0);
  EXPECT_EQ(now.c_lflag & ICANON, 0U) << "open() sets raw mode";
  EXPECT_NE(now.c_cflag & CSTOPB, 0U) << "and two stop bits";
  link.reset();
  ASSERT_EQ(::tcgetattr(fd, &now), 0);
  EXPECT_NE(now.c_lflag & ICANON, 0U);
  EXPECT_NE(now.c_lflag & ECHO, 0U);
  EXPECT_EQ(now.c_cflag & CSTOPB, 0U);
  ::close(fd);
}

}  // namespace
}  // namespace coverd::khepera
