// The ROM command table over a SimRobot: every command's reply and its error answers.

#include <gtest/gtest.h>

#include <vector>

#include "emulator/command_processor.hpp"
#include "test_worlds.hpp"

namespace coverd::emu {
namespace {

constexpr const char* kZ = "z,Protocol error\r\n";
constexpr const char* kNotFound = "Command not found\r\n";

class Commands : public testing::Test {
 protected:
  Commands() : robot_(test::tray(0.375, 0.375, 0), config::RobotParams{}, test::quiet(), 1) {}

  std::string send(std::string_view line) { return cp_.handle(line); }
  // Values of a reply "x,v1,v2,...\r\n" after checking its letter and count.
  std::vector<long long> values(std::string_view line, char letter, std::size_t count) {
    const std::string reply = send(line);
    EXPECT_GE(reply.size(), 3u);
    EXPECT_EQ(reply.front(), letter) << reply;
    EXPECT_EQ(reply.substr(reply.size() - 2), "\r\n");
    std::vector<long long> out;
    std::size_t pos = 1;
    while (pos < reply.size() && reply[pos] == ',') {
      std::size_t end = pos + 1;
      out.push_back(std::stoll(reply.substr(pos + 1), &end));
      pos += 1 + end;
    }
    EXPECT_EQ(out.size(), count) << reply;
    out.resize(count);
    return out;
  }

  SimRobot robot_;
  CommandProcessor cp_{robot_};
};

TEST_F(Commands, Version) {
  EXPECT_EQ(send("B"), "b,5.01,5.00\r\n");
  EXPECT_EQ(send("B,1"), kZ);
}

TEST_F(Commands, PidGainsAcknowledge) {
  EXPECT_EQ(send("A,3800,800,100"), "a\r\n");
  EXPECT_EQ(send("F,3000,20,4000"), "f\r\n");
  EXPECT_EQ(send("A,1,2"), kZ);
  EXPECT_EQ(send("F,1,2,3,4"), kZ);
  EXPECT_EQ(send("A"), kZ);
  EXPECT_EQ(send("A,1,x,3"), kZ);
}

TEST_F(Commands, SpeedAndMeasuredSpeed) {
  EXPECT_EQ(send("E"), "e,0,0\r\n");
  EXPECT_EQ(send("D,10,-10"), "d\r\n");
  robot_.step(1.0);
  const auto e = values("E", 'e', 2);
  EXPECT_NEAR(e[0], 10, 1);
  EXPECT_NEAR(e[1], -10, 1);
  EXPECT_EQ(send("D,0,0"), "d\r\n");
  robot_.step(1.0);
  EXPECT_EQ(send("E"), "e,0,0\r\n");
}

TEST_F(Commands, SpeedIsClamped) {
  EXPECT_EQ(send("D,500,-500"), "d\r\n");
  robot_.step(6.0);
  const auto e = values("E", 'e', 2);
  EXPECT_NEAR(e[0], 127, 1);
  EXPECT_NEAR(e[1], -127, 1);
}

TEST_F(Commands, SpeedErrors) {
  EXPECT_EQ(send("D,1"), kZ);
  EXPECT_EQ(send("D,1,2,3"), kZ);
  EXPECT_EQ(send("D"), kZ);
  EXPECT_EQ(send("D,a,2"), kZ);
  EXPECT_EQ(send("D,+1,2"), kZ);
  EXPECT_EQ(send("D,1,"), kZ);
  EXPECT_EQ(send("D 1,2"), kZ);
  EXPECT_EQ(send("D,99999999999,0"), kZ);  // does not fit int32
  EXPECT_EQ(send("E,1"), kZ);
}

TEST_F(Commands, PwmIsClamped) {
  EXPECT_EQ(send("P,300,-300"), "p\r\n");
  robot_.step(6.0);
  const auto e = values("E", 'e', 2);
  EXPECT_NEAR(e[0], 127, 1);
  EXPECT_NEAR(e[1], -127, 1);
  EXPECT_EQ(send("P,1"), kZ);
}

TEST_F(Commands, CountersSetAndRead) {
  EXPECT_EQ(send("H"), "h,0,0\r\n");
  EXPECT_EQ(send("G,5,-5"), "g\r\n");
  EXPECT_EQ(send("H"), "h,5,-5\r\n");
  EXPECT_EQ(send("G,2147483647,-2147483648"), "g\r\n");
  EXPECT_EQ(send("H"), "h,2147483647,-2147483648\r\n");
  EXPECT_EQ(send("G,1"), kZ);
  EXPECT_EQ(send("H,0"), kZ);
}

TEST_F(Commands, PositionModeReachesTargetAndStatusShowsIt) {
  EXPECT_EQ(send("K"), "k,1,0,0,1,0,0\r\n");
  EXPECT_EQ(send("G,0,0"), "g\r\n");
  EXPECT_EQ(send("C,800,-400"), "c\r\n");
  EXPECT_EQ(send("K"), "k,0,1,800,0,1,-400\r\n");
  robot_.step(0.3);
  const auto k = values("K", 'k', 6);
  EXPECT_EQ(k[0], 0);
  EXPECT_GT(k[2], 0);
  EXPECT_LT(k[2], 800);
  robot_.step(3.0);
  EXPECT_EQ(send("H"), "h,800,-400\r\n");
  EXPECT_EQ(send("K"), "k,1,1,0,1,1,0\r\n");
  EXPECT_EQ(send("C,1"), kZ);
  EXPECT_EQ(send("D,0,0"), "d\r\n");
  EXPECT_EQ(send("K"), "k,1,0,0,1,0,0\r\n");
}

TEST_F(Commands, ProfileTwoAndFourArgumentForms) {
  EXPECT_EQ(send("J,20,64,20,64"), "j\r\n");
  EXPECT_EQ(send("J,40,128"), "j\r\n");  // KiKS form, both wheels
  EXPECT_EQ(send("C,4000,4000"), "c\r\n");
  int vmax = 0;
  for (int i = 0; i < 300; ++i) {
    robot_.step(0.01);
    vmax = std::max(vmax, static_cast<int>(values("E", 'e', 2)[0]));
  }
  EXPECT_NEAR(vmax, 40, 1);
  EXPECT_EQ(send("H"), "h,4000,4000\r\n");
  EXPECT_EQ(send("J,5,64,60,64"), "j\r\n");
  EXPECT_EQ(send("G,0,0"), "g\r\n");
  EXPECT_EQ(send("C,-3000,-3000"), "c\r\n");
  robot_.step(1.0);  // right: still accelerating at 25 units/s; left capped at 5
  const auto e = values("E", 'e', 2);
  EXPECT_NEAR(e[0], -5, 1);
  EXPECT_LT(e[1], -20);
  EXPECT_EQ(send("J,1,2,3"), kZ);
  EXPECT_EQ(send("J,1"), kZ);
  EXPECT_EQ(send("J"), kZ);
}

TEST_F(Commands, AnalogChannels) {
  const auto v0 = values("I,0", 'i', 1);
  EXPECT_NEAR(v0[0], 600, 10);
  for (int ch = 1; ch <= 5; ++ch) {
    const auto v = values("I," + std::to_string(ch), 'i', 1);
    EXPECT_GE(v[0], 0);
    EXPECT_LE(v[0], 1023);
  }
  EXPECT_EQ(send("I,6"), kZ);
  EXPECT_EQ(send("I,-1"), kZ);
  EXPECT_EQ(send("I"), kZ);
  EXPECT_EQ(send("I,0,1"), kZ);
}

TEST_F(Commands, Leds) {
  EXPECT_EQ(send("L,0,1"), "l\r\n");
  EXPECT_EQ(cp_.leds(), (std::array<bool, 2>{true, false}));
  EXPECT_EQ(send("L,1,2"), "l\r\n");
  EXPECT_EQ(cp_.leds(), (std::array<bool, 2>{true, true}));
  EXPECT_EQ(send("L,0,2"), "l\r\n");
  EXPECT_EQ(send("L,1,0"), "l\r\n");
  EXPECT_EQ(cp_.leds(), (std::array<bool, 2>{false, false}));
  EXPECT_EQ(send("L,2,1"), kZ);
  EXPECT_EQ(send("L,-1,1"), kZ);
  EXPECT_EQ(send("L,0,3"), kZ);
  EXPECT_EQ(send("L,0"), kZ);
}

TEST_F(Commands, ProximityAndAmbient) {
  for (long long v : values("N", 'n', 8)) {
    EXPECT_GE(v, 0);
    EXPECT_LE(v, 6);  // open space
  }
  for (long long v : values("O", 'o', 8)) EXPECT_NEAR(v, 500, 25);
  EXPECT_EQ(send("N,1"), kZ);
  EXPECT_EQ(send("O,1"), kZ);
}

TEST_F(Commands, ExtensionBus) {
  EXPECT_EQ(send("R,0"), "r,0\r\n");
  EXPECT_EQ(send("W,42,5"), "w\r\n");  // data, then address
  EXPECT_EQ(send("R,5"), "r,42\r\n");
  EXPECT_EQ(send("W,255,63"), "w\r\n");
  EXPECT_EQ(send("R,63"), "r,255\r\n");
  EXPECT_EQ(send("R,64"), kZ);
  EXPECT_EQ(send("R,-1"), kZ);
  EXPECT_EQ(send("W,256,0"), kZ);
  EXPECT_EQ(send("W,-1,0"), kZ);
  EXPECT_EQ(send("W,1,64"), kZ);
  EXPECT_EQ(send("W,1"), kZ);
  EXPECT_EQ(send("R"), kZ);
}

TEST_F(Commands, TurretIsNotFitted) {
  EXPECT_EQ(send("T,1,D,1"), "z,Turret not present\r\n");
  EXPECT_EQ(send("T,2"), "z,Turret not present\r\n");
  EXPECT_EQ(send("T"), kZ);
  EXPECT_EQ(send("T,99,D"), kZ);
  EXPECT_EQ(send("T,x,D"), kZ);
}

TEST_F(Commands, UnknownAndMalformedLines) {
  EXPECT_EQ(send(""), "");
  EXPECT_EQ(send("Q"), kNotFound);
  EXPECT_EQ(send("X,1,2"), kNotFound);
  EXPECT_EQ(send("M,abc"), kNotFound);
  EXPECT_EQ(send("d,1,2"), kNotFound);  // lower case
  EXPECT_EQ(send("h"), kNotFound);
  EXPECT_EQ(send(" "), kNotFound);  // kMatlab's flush
  EXPECT_EQ(send("list"), kNotFound);
  EXPECT_EQ(send("1,2"), kNotFound);
  EXPECT_EQ(send(std::string(300, 'H')), std::string(CommandProcessor::overlong_reply()));
  EXPECT_EQ(std::string(CommandProcessor::overlong_reply()), kZ);
  EXPECT_EQ(send("HH"), kZ);
  EXPECT_EQ(send("H,"), kZ);
}

TEST_F(Commands, ResetRestoresPowerOnState) {
  send("L,0,1");
  send("L,1,1");
  send("W,9,3");
  send("G,100,200");
  send("D,30,30");
  robot_.step(0.5);
  const TruePose before = robot_.pose();
  cp_.reset();
  EXPECT_EQ(cp_.leds(), (std::array<bool, 2>{false, false}));
  EXPECT_EQ(send("R,3"), "r,0\r\n");
  EXPECT_EQ(send("H"), "h,0,0\r\n");
  EXPECT_EQ(send("E"), "e,0,0\r\n");
  EXPECT_EQ(send("K"), "k,1,0,0,1,0,0\r\n");
  robot_.step(0.5);
  EXPECT_DOUBLE_EQ(robot_.pose().x_m, before.x_m);
}

TEST(Banner, NamesTheRomAndProtocol) {
  const std::string b(CommandProcessor::banner());
  EXPECT_NE(b.find("ROM of minirobot KHEPERA"), std::string::npos);
  EXPECT_NE(b.find("Serial Communication Protocol\r\n"), std::string::npos);
  EXPECT_EQ(b.substr(b.size() - 2), "\r\n");
}

}  // namespace
}  // namespace coverd::emu
