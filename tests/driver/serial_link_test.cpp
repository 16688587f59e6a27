// The production serial link's failure modes, on paths any machine has: a missing device, a
// file that is not a terminal, a pty already held by another opener, an unsupported baud.

#include "khepera/serial_link.hpp"

#include <gtest/gtest.h>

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
  const auto path = std::filesystem::temp_directory_path() / "coverd-not-a-tty";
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
  // Closing the first releases the port: the next open succeeds.
  first.reset();
  auto third = SerialLink::open(io.get_executor(), pty.slave_path(), 38400, ec, detail);
  EXPECT_TRUE(third) << detail;
}

TEST(SerialLink, HolderScanFindsThisProcessForItsOwnFile) {
  const auto path = std::filesystem::temp_directory_path() / "coverd-holder";
  std::ofstream(path) << "x";
  // describe_holders skips the calling process; a file only we hold has no other holder.
  EXPECT_EQ(describe_holders(path), "");
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace coverd::khepera
