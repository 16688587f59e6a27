// khepera-emu --fault: what a SPEC may say and what is refused, and how the injector fires
// (timed once, by rate, garble per byte), deterministically for a seed.

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "emulator/faults.hpp"

namespace coverd::emu {
namespace {

std::string refusal(const std::string& spec) {
  try {
    parse_fault(spec);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(ParseFault, EveryKindWithItsDefaults) {
  const FaultSpec drop = parse_fault("drop=0.25");
  EXPECT_EQ(drop.kind, FaultKind::drop);
  EXPECT_DOUBLE_EQ(drop.rate, 0.25);
  EXPECT_FALSE(drop.at_s);
  const FaultSpec delay = parse_fault("delay=0.1");
  EXPECT_EQ(delay.kind, FaultKind::delay);
  EXPECT_DOUBLE_EQ(delay.arg, 250.0);
  EXPECT_DOUBLE_EQ(parse_fault("delay=0.1:40").arg, 40.0);
  const FaultSpec away = parse_fault("disconnect@12.5");
  EXPECT_EQ(away.kind, FaultKind::disconnect);
  ASSERT_TRUE(away.at_s);
  EXPECT_DOUBLE_EQ(*away.at_s, 12.5);
  EXPECT_DOUBLE_EQ(away.arg, 1.0);
  EXPECT_DOUBLE_EQ(parse_fault("disconnect@3:0.3").arg, 0.3);
  EXPECT_EQ(parse_fault("reset@8").kind, FaultKind::reset);
  EXPECT_EQ(parse_fault("garble=0.001").kind, FaultKind::garble);
}

TEST(ParseFault, WhatIsRefusedIsNamed) {
  struct Case {
    const char* spec;
    const char* says;
  };
  for (const Case& c :
       {Case{"drop", "expected KIND=RATE[:ARG] or KIND@SECONDS[:ARG]"},
        Case{"lose=0.1", "unknown kind 'lose'"},
        Case{"drop=1.5", "RATE must be a number from 0 to 1, got '1.5'"},
        Case{"drop=-0.1", "RATE must be a number from 0 to 1"}, Case{"drop=abc", "got 'abc'"},
        Case{"drop=", "got ''"}, Case{"reset@inf", "SECONDS must be a number"},
        Case{"reset@nan", "SECONDS must be a number"},
        Case{"reset@86401", "SECONDS must be a number from 0 to 86400"},
        Case{"delay=0.1:1e9", "the delay in ms"},
        Case{"disconnect@1:-2", "the time away in seconds"}, Case{"drop=0.1:5", "takes no ':ARG'"},
        Case{"garble@3", "garble takes a rate, not a time"}}) {
    const std::string why = refusal(c.spec);
    EXPECT_NE(why.find(c.says), std::string::npos) << c.spec << ": " << why;
    EXPECT_NE(why.find(std::string("'") + c.spec + "'"), std::string::npos)
        << "names the spec: " << why;
  }
}

TEST(FaultInjector, ATimedFaultFiresOnceItsTimeHasCome) {
  FaultInjector f({parse_fault("reset@2"), parse_fault("disconnect@3:0.5")}, 1);
  EXPECT_FALSE(f.reset_due(1.99));
  EXPECT_FALSE(f.disconnect_due(2.5));
  EXPECT_TRUE(f.reset_due(2.0));
  EXPECT_FALSE(f.reset_due(2.02)) << "once";
  const auto away = f.disconnect_due(10.0);  // late: it fires at the first command after
  ASSERT_TRUE(away);
  EXPECT_DOUBLE_EQ(*away, 0.5);
  EXPECT_FALSE(f.disconnect_due(11.0));
  EXPECT_EQ(f.counts().resets, 1u);
  EXPECT_EQ(f.counts().disconnects, 1u);
}

TEST(FaultInjector, RatesZeroAndOneAndGarblePerByte) {
  FaultInjector never({parse_fault("drop=0"), parse_fault("garble=0")}, 1);
  std::string reply = "n,1,2,3,4,5,6,7,8\r\n";
  const std::string clean = reply;
  EXPECT_FALSE(never.on_reply(reply, 0.0).drop);
  EXPECT_EQ(reply, clean);

  FaultInjector always({parse_fault("drop=1"), parse_fault("delay=1:30"), parse_fault("garble=1")},
                       1);
  const auto fate = always.on_reply(reply, 0.0);
  EXPECT_TRUE(fate.drop);
  EXPECT_DOUBLE_EQ(fate.delay_ms, 30.0);
  ASSERT_EQ(reply.size(), clean.size());
  for (std::size_t i = 0; i < reply.size(); ++i) {
    const int flipped = static_cast<unsigned char>(reply[i] ^ clean[i]);
    EXPECT_EQ(__builtin_popcount(static_cast<unsigned>(flipped)), 1) << "byte " << i;
  }
  EXPECT_EQ(always.counts().garbled_bytes, clean.size());
  EXPECT_EQ(always.counts().dropped, 1u);
  EXPECT_EQ(always.counts().delayed, 1u);
}

TEST(FaultInjector, TheSameSeedGivesTheSameFaults) {
  const auto run = [](std::uint64_t seed) {
    FaultInjector f({parse_fault("drop=0.3"), parse_fault("garble=0.05")}, seed);
    std::string all;
    for (int i = 0; i < 200; ++i) {
      std::string reply = "h,100,200\r\n";
      all += f.on_reply(reply, i * 0.02).drop ? "-" : reply;
    }
    return all;
  };
  EXPECT_EQ(run(7), run(7));
  EXPECT_NE(run(7), run(8));
}

}  // namespace
}  // namespace coverd::emu
