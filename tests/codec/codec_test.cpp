// Unit tests for the Khepera serial codec (khepera/codec.hpp).

#include "khepera/codec.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <ostream>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace coverd::khepera {
namespace {

using namespace std::string_literals;
using namespace std::string_view_literals;

constexpr std::int32_t kMin = INT32_MIN;
constexpr std::int32_t kMax = INT32_MAX;

// A framed line as a short string: "text" or "<overlong>".
std::string show(const LineFramer::Line& line) {
  return line.overlong ? "<overlong>" : line.text;
}

std::vector<std::string> drain(LineFramer& framer) {
  std::vector<std::string> out;
  while (auto line = framer.next()) out.push_back(show(*line));
  return out;
}

// Readable and stable text for test names and messages: control bytes escaped, long text cut.
std::string escape(std::string_view s) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (i == 40) return out + "...(" + std::to_string(s.size()) + " bytes)";
    const auto c = static_cast<unsigned char>(s[i]);
    if (c == '\r') {
      out += "\\r";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c < 0x20 || c >= 0x7f) {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

std::vector<std::string> frame(std::string_view bytes) {
  LineFramer framer;
  framer.feed(bytes);
  return drain(framer);
}

// --- error category -----------------------------------------------------------------------------

TEST(codecCategory, NameAndMessages) {
  EXPECT_STREQ(codec_category().name(), "khepera.codec");
  std::set<std::string> messages;
  for (int v = static_cast<int>(CodecError::empty_line);
       v <= static_cast<int>(CodecError::number_out_of_range); ++v) {
    const std::error_code ec = static_cast<CodecError>(v);
    EXPECT_TRUE(ec) << v;
    EXPECT_EQ(&ec.category(), &codec_category());
    EXPECT_FALSE(ec.message().empty()) << v;
    messages.insert(ec.message());
  }
  EXPECT_EQ(messages.size(), 9u) << "every error has its own message";
  EXPECT_FALSE(std::error_code(CodecError::ok));
  EXPECT_FALSE(std::error_code(static_cast<CodecError>(1234)).message().empty());
}

TEST(codecCategory, ComparesWithEnum) {
  const std::error_code ec = make_error_code(CodecError::bad_syntax);
  EXPECT_EQ(ec, CodecError::bad_syntax);
  EXPECT_NE(ec, CodecError::wrong_letter);
  EXPECT_NE(ec, std::error_code(static_cast<int>(CodecError::bad_syntax), std::generic_category()));
}

// --- LineFramer ---------------------------------------------------------------------------------

struct FrameCase {
  const char* name;
  std::string bytes;
  std::vector<std::string> lines;
};

void PrintTo(const FrameCase& c, std::ostream* os) {
  *os << "'" << escape(c.bytes) << "'";
}

class FramerTable : public ::testing::TestWithParam<FrameCase> {};

TEST_P(FramerTable, WholeFeed) {
  EXPECT_EQ(frame(GetParam().bytes), GetParam().lines);
}

// The same stream split into two feeds at every byte boundary, and into three feeds at every
// pair of boundaries, gives the same lines.
TEST_P(FramerTable, EverySplit) {
  const std::string& bytes = GetParam().bytes;
  for (std::size_t i = 0; i <= bytes.size(); ++i) {
    LineFramer framer;
    framer.feed(std::string_view(bytes).substr(0, i));
    std::vector<std::string> got = drain(framer);
    framer.feed(std::string_view(bytes).substr(i));
    for (auto& l : drain(framer)) got.push_back(l);
    EXPECT_EQ(got, GetParam().lines) << "split at " << i;
  }
  if (bytes.size() > 80) return;
  for (std::size_t i = 0; i <= bytes.size(); ++i) {
    for (std::size_t j = i; j <= bytes.size(); ++j) {
      LineFramer framer;
      framer.feed(std::string_view(bytes).substr(0, i));
      std::vector<std::string> got = drain(framer);
      framer.feed(std::string_view(bytes).substr(i, j - i));
      for (auto& l : drain(framer)) got.push_back(l);
      framer.feed(std::string_view(bytes).substr(j));
      for (auto& l : drain(framer)) got.push_back(l);
      EXPECT_EQ(got, GetParam().lines) << "splits at " << i << ", " << j;
    }
  }
}

TEST_P(FramerTable, ByteByByte) {
  LineFramer framer;
  std::vector<std::string> got;
  for (char c : GetParam().bytes) {
    framer.feed(std::string_view(&c, 1));
    for (auto& l : drain(framer)) got.push_back(l);
  }
  EXPECT_EQ(got, GetParam().lines);
}

const std::string k255(255, 'x');
const std::string k256(256, 'y');

INSTANTIATE_TEST_SUITE_P(
    codec, FramerTable,
    ::testing::Values(
        FrameCase{"Lf", "h,1,2\nd\n", {"h,1,2", "d"}},
        FrameCase{"Cr", "h,1,2\rd\r", {"h,1,2", "d"}},
        FrameCase{"CrLf", "h,1,2\r\nd\r\n", {"h,1,2", "d"}},
        FrameCase{"Mixed", "a\rb\nc\r\nd\n\re", {"a", "b", "c", "d"}},
        FrameCase{"EmptyLinesSkipped", "\r\n\r\n\n\n\r\rh\r\n\n\r\n", {"h"}},
        FrameCase{"LfCrIsTwoTerminators", "a\n\rb\n", {"a", "b"}},
        FrameCase{"NoTerminatorYet", "h,1,2", {}}, FrameCase{"Empty", "", {}},
        FrameCase{"ControlBytesKept", "a\0b\x01\xff\n"s, {"a\0b\x01\xff"s}},
        FrameCase{"BootBanner",
                  "\xfe\x00garbage\r\nROM of minirobot KHEPERA, Edoardo Franzi K-Team S.A. "
                  "October 22, 1998 Rev. 5.01\r\nSerial Communication Protocol\r\nh,0,0\r\n"s,
                  {"\xfe\x00garbage"s,
                   "ROM of minirobot KHEPERA, Edoardo Franzi K-Team S.A. October 22, 1998 Rev. "
                   "5.01",
                   "Serial Communication Protocol", "h,0,0"}},
        FrameCase{"MaxLength", k255 + "\r\n", {k255}},
        FrameCase{"OverlongThenGood", k256 + "\r\nh,5,6\r\n", {"<overlong>", "h,5,6"}},
        FrameCase{"OverlongCrOnly", k256 + "\rd\r", {"<overlong>", "d"}},
        FrameCase{"OverlongReportedOnce", std::string(1000, 'q') + "\nok\n", {"<overlong>", "ok"}},
        FrameCase{"TwoOverlong",
                  k256 + "\n" + k256 + "z\n" + k255 + "\n",
                  {"<overlong>", "<overlong>", k255}},
        FrameCase{"OverlongUnterminated", k256 + "abc", {"<overlong>"}}),
    [](const auto& p) { return p.param.name; });

TEST(codecFramer, CrLfSplitAcrossFeedsIsOneTerminator) {
  LineFramer framer;
  framer.feed("h,1,2\r");
  EXPECT_EQ(drain(framer), (std::vector<std::string>{"h,1,2"}));
  framer.feed("\n");
  EXPECT_EQ(drain(framer), std::vector<std::string>{});
  EXPECT_EQ(framer.pending_bytes(), 0u);
  framer.feed("d\r");
  framer.feed("\nx\r");
  EXPECT_EQ(drain(framer), (std::vector<std::string>{"d", "x"}));
}

TEST(codecFramer, LoneCrThenText) {
  LineFramer framer;
  framer.feed("a\r");
  EXPECT_EQ(drain(framer), (std::vector<std::string>{"a"}));
  framer.feed("b\n");
  EXPECT_EQ(drain(framer), (std::vector<std::string>{"b"}));
}

TEST(codecFramer, OverlongIsReportedBeforeItsTerminator) {
  LineFramer framer;
  framer.feed(std::string(255, 'a'));
  EXPECT_FALSE(framer.next());
  EXPECT_EQ(framer.pending_bytes(), 255u);
  framer.feed("b");
  auto line = framer.next();
  ASSERT_TRUE(line);
  EXPECT_TRUE(line->overlong);
  EXPECT_TRUE(line->text.empty());
  EXPECT_FALSE(framer.next());
  // The rest of that line is dropped as it arrives and never reported again.
  for (int i = 0; i < 10000; ++i) {
    framer.feed("cccccccccc");
    EXPECT_FALSE(framer.next());
    ASSERT_EQ(framer.pending_bytes(), 0u);
  }
  framer.feed("\r\nh,1,2\r\n");
  EXPECT_EQ(drain(framer), (std::vector<std::string>{"h,1,2"}));
}

TEST(codecFramer, LongStreamStaysBounded) {
  // 200 000 replies in 7-byte chunks, so lines straddle feeds; what is left between reads is
  // never more than one partial line.
  std::string stream;
  for (int i = 0; i < 1000; ++i)
    stream += "h," + std::to_string(i) + ",-" + std::to_string(i) + "\r\n";
  LineFramer framer;
  std::size_t lines = 0;
  for (int round = 0; round < 200; ++round) {
    for (std::size_t pos = 0; pos < stream.size(); pos += 7) {
      framer.feed(std::string_view(stream).substr(pos, 7));
      while (framer.next()) ++lines;
      ASSERT_LT(framer.pending_bytes(), 16u);
    }
  }
  EXPECT_EQ(lines, 200000u);
  EXPECT_EQ(framer.pending_bytes(), 0u);
}

TEST(codecFramer, ManyLinesFedBeforeReading) {
  std::string stream;
  for (int i = 0; i < 5000; ++i) stream += "d\r\n";
  LineFramer framer;
  framer.feed(stream);
  framer.feed(stream);
  std::size_t n = 0;
  while (framer.next()) ++n;
  EXPECT_EQ(n, 10000u);
  EXPECT_EQ(framer.pending_bytes(), 0u);
}

TEST(codecFramer, ClearDropsPartialLineAndState) {
  LineFramer framer;
  framer.feed("h,1,");
  EXPECT_EQ(framer.pending_bytes(), 4u);
  framer.clear();
  EXPECT_EQ(framer.pending_bytes(), 0u);
  framer.feed("d\r\n");
  EXPECT_EQ(drain(framer), (std::vector<std::string>{"d"}));

  // Inside an overlong line: after clear() the next bytes start a new line.
  framer.feed(std::string(300, 'x'));
  ASSERT_TRUE(framer.next()->overlong);
  framer.clear();
  framer.feed("g\n");
  EXPECT_EQ(drain(framer), (std::vector<std::string>{"g"}));
}

TEST(codecFramer, PendingBytesCountsUnreadData) {
  LineFramer framer;
  framer.feed("d\r\nh,1");
  EXPECT_EQ(framer.pending_bytes(), 6u);
  ASSERT_EQ(framer.next()->text, "d");
  EXPECT_FALSE(framer.next());
  EXPECT_EQ(framer.pending_bytes(), 3u);  // "h,1"
}

// --- parse_reply --------------------------------------------------------------------------------

struct ReplyCase {
  std::string line;
  ReplyShape shape;
  CodecError error;
  std::vector<std::int32_t> values;  // when error == ok
};

void PrintTo(const ReplyCase& c, std::ostream* os) {
  *os << "'" << escape(c.line) << "' as " << c.shape.command << "/" << c.shape.count;
}

class ReplyTable : public ::testing::TestWithParam<ReplyCase> {};

TEST_P(ReplyTable, Parses) {
  const ReplyCase& c = GetParam();
  std::array<std::int32_t, 12> out;
  out.fill(777);
  const std::error_code ec = parse_reply(c.line, c.shape, std::span(out.data(), c.shape.count));
  EXPECT_EQ(ec, c.error) << ec.message();
  if (c.error == CodecError::ok) {
    EXPECT_EQ(std::vector<std::int32_t>(out.begin(), out.begin() + c.shape.count), c.values);
  } else {
    for (std::int32_t v : out) EXPECT_EQ(v, 777) << "out is untouched on error";
  }
  for (std::size_t i = c.shape.count; i < out.size(); ++i) EXPECT_EQ(out[i], 777);
}

const ReplyShape kH = reply::kEncoders;

INSTANTIATE_TEST_SUITE_P(
    codecGood, ReplyTable,
    ::testing::Values(ReplyCase{"h,120,-35", kH, CodecError::ok, {120, -35}},
                      ReplyCase{"h,0,0", kH, CodecError::ok, {0, 0}},
                      ReplyCase{"h,-2147483648,2147483647", kH, CodecError::ok, {kMin, kMax}},
                      ReplyCase{"h,007,-00", kH, CodecError::ok, {7, 0}},
                      ReplyCase{"d", reply::ack('D'), CodecError::ok, {}},
                      ReplyCase{"g", reply::ack('G'), CodecError::ok, {}},
                      ReplyCase{"e,32767,-32768", reply::kSpeeds, CodecError::ok, {32767, -32768}},
                      ReplyCase{"n,0,1023,5,6,7,8,9,10",
                                reply::kProximity,
                                CodecError::ok,
                                {0, 1023, 5, 6, 7, 8, 9, 10}},
                      ReplyCase{"o,500,499,498,497,496,495,494,50",
                                reply::kAmbient,
                                CodecError::ok,
                                {500, 499, 498, 497, 496, 495, 494, 50}},
                      ReplyCase{"k,1,0,-12,0,1,2147483647",
                                reply::kStatus,
                                CodecError::ok,
                                {1, 0, -12, 0, 1, kMax}},
                      ReplyCase{"i,1023", reply::kAnalog, CodecError::ok, {1023}},
                      ReplyCase{"r,255", reply::kBusByte, CodecError::ok, {255}},
                      ReplyCase{"x,5", ReplyShape{'x', 1, kMin, kMax}, CodecError::ok, {5}}));

INSTANTIATE_TEST_SUITE_P(
    codecRobotErrors, ReplyTable,
    ::testing::Values(
        ReplyCase{"Command not found", kH, CodecError::command_not_found, {}},
        ReplyCase{"Command not found", reply::ack('C'), CodecError::command_not_found, {}},
        ReplyCase{"z,Protocol error", kH, CodecError::protocol_error, {}},
        ReplyCase{"z,Protocol error.", reply::ack('D'), CodecError::protocol_error, {}},
        ReplyCase{"z", kH, CodecError::protocol_error, {}},
        ReplyCase{"z,", reply::kProximity, CodecError::protocol_error, {}},
        ReplyCase{"", kH, CodecError::empty_line, {}},
        ReplyCase{"h," + std::string(254, '1'), kH, CodecError::line_too_long, {}}));

INSTANTIATE_TEST_SUITE_P(
    codecWrongLetter, ReplyTable,
    ::testing::Values(
        ReplyCase{"e,1,2", kH, CodecError::wrong_letter, {}},
        ReplyCase{"H,1,2", kH, CodecError::wrong_letter, {}},
        ReplyCase{"d", kH, CodecError::wrong_letter, {}},
        ReplyCase{"zz", kH, CodecError::wrong_letter, {}},
        ReplyCase{"Command not found ", kH, CodecError::wrong_letter, {}},
        ReplyCase{"ROM of minirobot KHEPERA", kH, CodecError::wrong_letter, {}},
        ReplyCase{"Serial Communication Protocol", reply::ack('D'), CodecError::wrong_letter, {}},
        ReplyCase{" h,1,2", kH, CodecError::wrong_letter, {}},
        ReplyCase{"\x00h,1,2"s, kH, CodecError::wrong_letter, {}},
        ReplyCase{"h,1,2", reply::ack('D'), CodecError::wrong_letter, {}}));

INSTANTIATE_TEST_SUITE_P(
    codecWrongCount, ReplyTable,
    ::testing::Values(
        ReplyCase{"h", kH, CodecError::wrong_field_count, {}},
        ReplyCase{"h,1", kH, CodecError::wrong_field_count, {}},
        ReplyCase{"h,1,2,3", kH, CodecError::wrong_field_count, {}},
        ReplyCase{"d,0", reply::ack('D'), CodecError::wrong_field_count, {}},
        ReplyCase{"n,1,2,3,4,5,6,7", reply::kProximity, CodecError::wrong_field_count, {}},
        ReplyCase{"n,1,2,3,4,5,6,7,8,9", reply::kProximity, CodecError::wrong_field_count, {}},
        ReplyCase{"h,99999999999", kH, CodecError::wrong_field_count, {}}));

INSTANTIATE_TEST_SUITE_P(
    codecBadSyntax, ReplyTable,
    ::testing::Values(ReplyCase{"h,1,+2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1, 2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1,2 ", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1,2\r", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,,2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1,", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1,2,", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h1,2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h;1,2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1,-", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,--1,2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1-,2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1x,2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,0x10,2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1.5,2", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1,2\x00"s, kH, CodecError::bad_syntax, {}},
                      ReplyCase{"h,1,2,x", kH, CodecError::bad_syntax, {}},
                      ReplyCase{"d,", reply::ack('D'), CodecError::bad_syntax, {}},
                      ReplyCase{"dd", reply::ack('D'), CodecError::bad_syntax, {}}));

INSTANTIATE_TEST_SUITE_P(
    codecOutOfRange, ReplyTable,
    ::testing::Values(
        ReplyCase{"h,2147483648,0", kH, CodecError::number_out_of_range, {}},
        ReplyCase{"h,0,-2147483649", kH, CodecError::number_out_of_range, {}},
        ReplyCase{"h,99999999999999999999,0", kH, CodecError::number_out_of_range, {}},
        ReplyCase{"e,32768,0", reply::kSpeeds, CodecError::number_out_of_range, {}},
        ReplyCase{"e,0,-32769", reply::kSpeeds, CodecError::number_out_of_range, {}},
        ReplyCase{"n,0,1024,0,0,0,0,0,0", reply::kProximity, CodecError::number_out_of_range, {}},
        ReplyCase{"n,0,0,0,0,0,0,0,-1", reply::kProximity, CodecError::number_out_of_range, {}},
        ReplyCase{"r,256", reply::kBusByte, CodecError::number_out_of_range, {}}));

TEST(codecParseReply, BootBannerThenReply) {
  LineFramer framer;
  framer.feed(
      "\xff\x13partial junk\r\nROM of minirobot KHEPERA, Edoardo Franzi K-Team S.A. "
      "October 22, 1998 Rev. 5.01\r\nSerial Communication Protocol\r\nh,-10,20\r\n");
  std::array<std::int32_t, 2> v{};
  std::vector<CodecError> seen;
  while (auto line = framer.next()) {
    const std::error_code ec = parse_reply(line->text, reply::kEncoders, v);
    if (!ec) break;
    EXPECT_EQ(ec, CodecError::wrong_letter) << line->text;
    seen.push_back(static_cast<CodecError>(ec.value()));
  }
  EXPECT_EQ(seen.size(), 3u);
  EXPECT_EQ(v, (std::array<std::int32_t, 2>{-10, 20}));
}

TEST(codecParseReply, OverlongThenGoodLine) {
  LineFramer framer;
  framer.feed(std::string(400, '7') + "\r\nh,1,2\r\n");
  auto first = framer.next();
  ASSERT_TRUE(first && first->overlong);
  auto second = framer.next();
  ASSERT_TRUE(second && !second->overlong);
  std::array<std::int32_t, 2> v{};
  EXPECT_FALSE(parse_reply(second->text, reply::kEncoders, v));
  EXPECT_EQ(v, (std::array<std::int32_t, 2>{1, 2}));
}

TEST(codecParseReply, RobotErrorConstantsThroughFramer) {
  LineFramer framer;
  framer.feed(kCommandNotFound);
  framer.feed(kProtocolError);
  std::array<std::int32_t, 2> v{};
  EXPECT_EQ(parse_reply(framer.next()->text, reply::kEncoders, v), CodecError::command_not_found);
  EXPECT_EQ(parse_reply(framer.next()->text, reply::kEncoders, v), CodecError::protocol_error);
  EXPECT_FALSE(framer.next());
}

TEST(codecParseReply, LargerOutputSpanIsFine) {
  std::array<std::int32_t, 8> v;
  v.fill(9);
  EXPECT_FALSE(parse_reply("h,1,2", reply::kEncoders, v));
  EXPECT_EQ(v, (std::array<std::int32_t, 8>{1, 2, 9, 9, 9, 9, 9, 9}));
}

// --- parse_version_reply ------------------------------------------------------------------------

struct VersionCase {
  std::string line;
  CodecError error;
  std::string bios, protocol;
};

void PrintTo(const VersionCase& c, std::ostream* os) {
  *os << "'" << escape(c.line) << "'";
}

class VersionTable : public ::testing::TestWithParam<VersionCase> {};

TEST_P(VersionTable, Parses) {
  const VersionCase& c = GetParam();
  Version v{"old", "old"};
  EXPECT_EQ(parse_version_reply(c.line, v), c.error) << c.line;
  EXPECT_EQ(v.bios, c.error == CodecError::ok ? c.bios : "old");
  EXPECT_EQ(v.protocol, c.error == CodecError::ok ? c.protocol : "old");
}

INSTANTIATE_TEST_SUITE_P(
    codec, VersionTable,
    ::testing::Values(VersionCase{"b,5.02,5.01", CodecError::ok, "5.02", "5.01"},
                      VersionCase{"b,5.01,5.00", CodecError::ok, "5.01", "5.00"},
                      VersionCase{"b,6,10.2.3", CodecError::ok, "6", "10.2.3"},
                      VersionCase{"", CodecError::empty_line, "", ""},
                      VersionCase{"Command not found", CodecError::command_not_found, "", ""},
                      VersionCase{"z,Protocol error", CodecError::protocol_error, "", ""},
                      VersionCase{"a,5.02,5.01", CodecError::wrong_letter, "", ""},
                      VersionCase{"B,5.02,5.01", CodecError::wrong_letter, "", ""},
                      VersionCase{"b", CodecError::wrong_field_count, "", ""},
                      VersionCase{"b,5.02", CodecError::wrong_field_count, "", ""},
                      VersionCase{"b,5.02,5.01,1", CodecError::wrong_field_count, "", ""},
                      VersionCase{"b,,5.01", CodecError::bad_syntax, "", ""},
                      VersionCase{"b,5.02,", CodecError::bad_syntax, "", ""},
                      VersionCase{"b,", CodecError::bad_syntax, "", ""},
                      VersionCase{"b5.02,5.01", CodecError::bad_syntax, "", ""},
                      VersionCase{"b,5a,1", CodecError::bad_syntax, "", ""},
                      VersionCase{"b,-5,1", CodecError::bad_syntax, "", ""},
                      VersionCase{"b,5.02,5.01 ", CodecError::bad_syntax, "", ""},
                      VersionCase{"b, 5.02,5.01", CodecError::bad_syntax, "", ""}));

// --- parse_command ------------------------------------------------------------------------------

struct CommandCase {
  std::string line;
  CodecError error;
  char letter;
  std::vector<std::int32_t> args;
  std::string text;
};

void PrintTo(const CommandCase& c, std::ostream* os) {
  *os << "'" << escape(c.line) << "'";
}

class CommandTable : public ::testing::TestWithParam<CommandCase> {};

TEST_P(CommandTable, Parses) {
  const CommandCase& c = GetParam();
  ParsedCommand pc;
  pc.letter = '?';
  const std::error_code ec = parse_command(c.line, pc);
  EXPECT_EQ(ec, c.error) << ec.message();
  if (c.error != CodecError::ok) {
    EXPECT_EQ(pc.letter, '?') << "out is untouched on error";
    return;
  }
  EXPECT_EQ(pc.letter, c.letter);
  EXPECT_EQ(std::vector<std::int32_t>(pc.args.begin(), pc.args.begin() + pc.argc), c.args);
  EXPECT_EQ(pc.text, c.text);
}

INSTANTIATE_TEST_SUITE_P(
    codecGood, CommandTable,
    ::testing::Values(
        CommandCase{"D,10,-10", CodecError::ok, 'D', {10, -10}, ""},
        CommandCase{"B", CodecError::ok, 'B', {}, ""},
        CommandCase{"H", CodecError::ok, 'H', {}, ""},
        CommandCase{"G,0,0", CodecError::ok, 'G', {0, 0}, ""},
        CommandCase{"A,3800,800,100", CodecError::ok, 'A', {3800, 800, 100}, ""},
        CommandCase{"D,500,-500", CodecError::ok, 'D', {500, -500}, ""},
        CommandCase{"C,-2147483648,2147483647", CodecError::ok, 'C', {kMin, kMax}, ""},
        CommandCase{"D,007,-0", CodecError::ok, 'D', {7, 0}, ""},
        CommandCase{"X,1,2,3,4,5,6,7,8", CodecError::ok, 'X', {1, 2, 3, 4, 5, 6, 7, 8}, ""},
        CommandCase{"T,1,D,1", CodecError::ok, 'T', {1}, "D,1"},
        CommandCase{"T,1,H,0", CodecError::ok, 'T', {1}, "H,0"},
        CommandCase{"T,10", CodecError::ok, 'T', {10}, ""},
        CommandCase{"T,10,", CodecError::ok, 'T', {10}, ""},
        CommandCase{"T,1,,, x +", CodecError::ok, 'T', {1}, ",, x +"},
        CommandCase{"T,-3,a", CodecError::ok, 'T', {-3}, "a"},
        CommandCase{"T", CodecError::ok, 'T', {}, ""}));

INSTANTIATE_TEST_SUITE_P(
    codecBad, CommandTable,
    ::testing::Values(CommandCase{"", CodecError::empty_line, 0, {}, ""},
                      CommandCase{"d,1,2", CodecError::not_a_command, 0, {}, ""},
                      CommandCase{"list", CodecError::not_a_command, 0, {}, ""},
                      CommandCase{" D,1,2", CodecError::not_a_command, 0, {}, ""},
                      CommandCase{"1,2", CodecError::not_a_command, 0, {}, ""},
                      CommandCase{",", CodecError::not_a_command, 0, {}, ""},
                      CommandCase{"\x00"s, CodecError::not_a_command, 0, {}, ""},
                      CommandCase{
                          "D," + std::string(300, '1'), CodecError::line_too_long, 0, {}, ""},
                      CommandCase{"X,1,2,3,4,5,6,7,8,9", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D,+1,2", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D, 1,2", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D,1,2 ", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D,1,", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D,,1", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D,", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D1,2", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"DD", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D,1\r", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D,-", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D,1.0", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"T,", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"T,x,1", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"T1", CodecError::bad_syntax, 0, {}, ""},
                      CommandCase{"D,2147483648,0", CodecError::number_out_of_range, 0, {}, ""},
                      CommandCase{"D,0,-2147483649", CodecError::number_out_of_range, 0, {}, ""},
                      CommandCase{"T,99999999999,a", CodecError::number_out_of_range, 0, {}, ""}));

TEST(codecParseCommand, TextViewsIntoLine) {
  const std::string line = "T,2,abc";
  ParsedCommand pc;
  ASSERT_FALSE(parse_command(line, pc));
  EXPECT_EQ(pc.text.data(), line.data() + 4);
}

// --- encoders -----------------------------------------------------------------------------------

TEST(codecEncodeCommand, Examples) {
  EXPECT_EQ(encode_command('D', std::array<std::int32_t, 2>{10, -10}), "D,10,-10\n");
  EXPECT_EQ(encode_command('B'), "B\n");
  EXPECT_EQ(encode_command('G', std::array<std::int32_t, 2>{0, 0}), "G,0,0\n");
  EXPECT_EQ(encode_command('C', std::array<std::int32_t, 2>{kMin, kMax}),
            "C,-2147483648,2147483647\n");
  EXPECT_EQ(encode_command('X', std::array<std::int32_t, 8>{1, 2, 3, 4, 5, 6, 7, 8}),
            "X,1,2,3,4,5,6,7,8\n");
}

#ifndef NDEBUG
TEST(codecEncodeCommandDeathTest, AssertsOnBadInput) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(encode_command('d'), "");
  EXPECT_DEATH(encode_command('D', std::array<std::int32_t, 9>{}), "");
}
#endif

TEST(codecEncodeReply, Examples) {
  EXPECT_EQ(encode_reply('D'), "d\r\n");
  EXPECT_EQ(encode_reply('H', std::array<std::int32_t, 2>{120, -35}), "h,120,-35\r\n");
  EXPECT_EQ(encode_reply('h', std::array<std::int32_t, 2>{120, -35}), "h,120,-35\r\n");
  EXPECT_EQ(encode_reply('N', std::array<std::int32_t, 8>{0, 1, 2, 3, 4, 5, 6, 1023}),
            "n,0,1,2,3,4,5,6,1023\r\n");
  EXPECT_EQ(encode_reply('H', std::array<std::int32_t, 2>{kMin, kMax}),
            "h,-2147483648,2147483647\r\n");
}

const std::vector<std::vector<std::int32_t>> kArgSets = {
    {},
    {0},
    {-1},
    {127, -127},
    {kMin, kMax},
    {kMax, kMin, 0},
    {1, -2, 3, -4, 5, -6},
    {0, 1023, 512, 7, 8, 9, 10, 11},
    {kMin, kMin, kMin, kMin, kMin, kMin, kMin, kMin},
};

TEST(codecRoundTrip, EncodeCommandThenParseCommand) {
  for (char letter = 'A'; letter <= 'Z'; ++letter) {
    for (const auto& args : kArgSets) {
      const std::string wire = encode_command(letter, args);
      ASSERT_TRUE(wire.ends_with(kCommandTerminator));
      const std::string_view line = std::string_view(wire).substr(0, wire.size() - 1);
      ParsedCommand pc;
      ASSERT_FALSE(parse_command(line, pc)) << wire;
      EXPECT_EQ(pc.letter, letter);
      if (letter == 'T' && args.size() > 1) {
        EXPECT_EQ(pc.argc, 1u);
        EXPECT_EQ(pc.args[0], args[0]);
        EXPECT_EQ(pc.text, line.substr(line.find(',', 2) + 1));
      } else {
        EXPECT_EQ(std::vector<std::int32_t>(pc.args.begin(), pc.args.begin() + pc.argc), args)
            << wire;
        EXPECT_TRUE(pc.text.empty());
      }
    }
  }
}

TEST(codecRoundTrip, EncodeReplyThenParseReply) {
  for (char letter = 'A'; letter <= 'Y'; ++letter) {  // 'z' is the robot's error prefix
    for (const auto& values : kArgSets) {
      LineFramer framer;
      framer.feed(encode_reply(letter, values));
      auto line = framer.next();
      ASSERT_TRUE(line);
      EXPECT_FALSE(framer.next());
      std::array<std::int32_t, 8> out{};
      const ReplyShape shape{letter, values.size(), kMin, kMax};
      ASSERT_FALSE(parse_reply(line->text, shape, out)) << line->text;
      EXPECT_EQ(std::vector<std::int32_t>(out.begin(), out.begin() + values.size()), values);
    }
  }
}

TEST(codecRoundTrip, CommandThroughFramerWithEveryTerminator) {
  for (std::string_view term : {"\n"sv, "\r"sv, "\r\n"sv}) {
    LineFramer framer;
    std::string wire = encode_command('D', std::array<std::int32_t, 2>{-127, 127});
    wire.pop_back();
    wire += term;
    wire += wire;
    framer.feed(wire);
    for (int i = 0; i < 2; ++i) {
      auto line = framer.next();
      ASSERT_TRUE(line);
      ParsedCommand pc;
      ASSERT_FALSE(parse_command(line->text, pc));
      EXPECT_EQ(pc.argc, 2u);
      EXPECT_EQ(pc.args[0], -127);
      EXPECT_EQ(pc.args[1], 127);
    }
    EXPECT_FALSE(framer.next());
  }
}

// --- counter_delta ------------------------------------------------------------------------------

static_assert(counter_delta(kMax - 5, kMin + 4) == 10);
static_assert(counter_delta(kMin + 4, kMax - 5) == -10);

struct DeltaCase {
  std::int32_t before, after, delta;
};

void PrintTo(const DeltaCase& c, std::ostream* os) {
  *os << c.before << " to " << c.after << " is " << c.delta;
}

class DeltaTable : public ::testing::TestWithParam<DeltaCase> {};

TEST_P(DeltaTable, Wraps) {
  EXPECT_EQ(counter_delta(GetParam().before, GetParam().after), GetParam().delta);
}

INSTANTIATE_TEST_SUITE_P(codec, DeltaTable,
                         ::testing::Values(DeltaCase{0, 0, 0}, DeltaCase{100, 250, 150},
                                           DeltaCase{250, 100, -150}, DeltaCase{-1, 1, 2},
                                           DeltaCase{1, -1, -2}, DeltaCase{kMax - 5, kMin + 4, 10},
                                           DeltaCase{kMin + 4, kMax - 5, -10},
                                           DeltaCase{kMax, kMin, 1}, DeltaCase{kMin, kMax, -1},
                                           DeltaCase{0, kMax, kMax}, DeltaCase{0, kMin, kMin},
                                           DeltaCase{kMin, 0, kMin}));

}  // namespace
}  // namespace coverd::khepera
