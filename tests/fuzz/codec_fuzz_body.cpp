// Fuzz body for the Khepera codec (khepera/codec.hpp). The same input is used three ways:
//   1. as a byte stream for LineFramer, fed whole, byte by byte, in data-driven chunks and
//      across a clear(); all must agree with a small independent reference framer;
//   2. every framed line (and the raw input as one line) goes through parse_command,
//      parse_reply (several shapes) and parse_version_reply, compared with an independent
//      reference grammar (exact error code and values) and round-tripped on success;
//   3. as a structured source of letters and int32 values for encode_command/encode_reply
//      round trips and counter_delta.
// Any violated invariant prints a message and aborts, which libFuzzer reports as a crash and
// the GoogleTest corpus runner reports as a failed test.

#include "codec_fuzz_body.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "khepera/codec.hpp"

namespace {

using namespace coverd::khepera;

[[noreturn]] void fail(const char* what, const char* file, int line) {
  std::fprintf(stderr, "codec fuzz invariant violated: %s (%s:%d)\n", what, file, line);
  std::abort();
}

#define FUZZ_CHECK(cond)                          \
  do {                                            \
    if (!(cond)) fail(#cond, __FILE__, __LINE__); \
  } while (0)

constexpr bool is_upper(char c) {
  return c >= 'A' && c <= 'Z';
}
constexpr char to_lower(char c) {
  return is_upper(c) ? static_cast<char>(c - 'A' + 'a') : c;
}

bool same_lines(const std::vector<LineFramer::Line>& a, const std::vector<LineFramer::Line>& b) {
  return std::equal(a.begin(), a.end(), b.begin(), b.end(), [](const auto& x, const auto& y) {
    return x.text == y.text && x.overlong == y.overlong;
  });
}

void check_codec_error(std::error_code ec) {
  if (!ec) return;
  FUZZ_CHECK(ec.category() == codec_category());
  FUZZ_CHECK(std::strcmp(ec.category().name(), "khepera.codec") == 0);
  FUZZ_CHECK(!ec.message().empty());
}

// --- framing -------------------------------------------------------------------------------------

// Independent byte-at-a-time model of the framing rules in codec.hpp.
std::vector<LineFramer::Line> reference_frame(std::string_view in) {
  std::vector<LineFramer::Line> lines;
  std::string cur;
  bool discarding = false;
  bool last_cr = false;
  for (char c : in) {
    if (last_cr) {
      last_cr = false;
      if (c == '\n') continue;
    }
    if (c == '\r' || c == '\n') {
      if (!discarding && !cur.empty()) lines.push_back({cur, false});
      cur.clear();
      discarding = false;
      last_cr = c == '\r';
      continue;
    }
    if (discarding) continue;
    cur.push_back(c);
    if (cur.size() > kMaxLineLength) {
      lines.push_back({"", true});
      cur.clear();
      discarding = true;
    }
  }
  return lines;
}

void check_line(const LineFramer::Line& line) {
  FUZZ_CHECK(line.text.size() <= kMaxLineLength);
  FUZZ_CHECK(line.text.find_first_of("\r\n") == std::string::npos);
  if (line.overlong) {
    FUZZ_CHECK(line.text.empty());
  } else {
    FUZZ_CHECK(!line.text.empty());
  }
}

void drain(LineFramer& framer, std::vector<LineFramer::Line>& lines) {
  while (auto line = framer.next()) {
    check_line(*line);
    lines.push_back(std::move(*line));
  }
  // Nothing left but a partial line shorter than the limit: memory stays bounded.
  FUZZ_CHECK(framer.pending_bytes() <= kMaxLineLength);
  FUZZ_CHECK(!framer.next().has_value());
}

std::vector<LineFramer::Line> frame_whole(std::string_view in) {
  LineFramer framer;
  framer.feed(in);
  std::vector<LineFramer::Line> lines;
  drain(framer, lines);
  return lines;
}

std::vector<LineFramer::Line> frame_bytewise(std::string_view in) {
  LineFramer framer;
  std::vector<LineFramer::Line> lines;
  for (std::size_t i = 0; i < in.size(); ++i) {
    framer.feed(in.substr(i, 1));
    drain(framer, lines);
  }
  return lines;
}

// Chunk sizes 1..16 taken from the data itself; next() is only called after every other
// chunk, so some feeds land on top of unread lines.
std::vector<LineFramer::Line> frame_chunked(std::string_view in) {
  LineFramer framer;
  std::vector<LineFramer::Line> lines;
  std::size_t pos = 0;
  std::size_t round = 0;
  while (pos < in.size()) {
    const std::size_t n =
        std::min<std::size_t>(in.size() - pos, (static_cast<unsigned char>(in[pos]) % 16) + 1);
    framer.feed(in.substr(pos, n));
    framer.feed({});  // an empty feed changes nothing
    pos += n;
    if (++round % 2 == 0) drain(framer, lines);
  }
  drain(framer, lines);
  return lines;
}

std::vector<LineFramer::Line> check_framing(std::string_view in) {
  const std::vector<LineFramer::Line> expected = reference_frame(in);
  FUZZ_CHECK(same_lines(frame_whole(in), expected));
  FUZZ_CHECK(same_lines(frame_bytewise(in), expected));
  FUZZ_CHECK(same_lines(frame_chunked(in), expected));

  // After clear() the framer behaves like a new one.
  const std::size_t half = in.size() / 2;
  LineFramer framer;
  std::vector<LineFramer::Line> ignored;
  framer.feed(in.substr(0, half));
  if (half % 2 == 0) drain(framer, ignored);
  framer.clear();
  FUZZ_CHECK(framer.pending_bytes() == 0);
  framer.feed(in.substr(half));
  std::vector<LineFramer::Line> second;
  drain(framer, second);
  FUZZ_CHECK(same_lines(second, reference_frame(in.substr(half))));
  return expected;
}

// --- parsers -------------------------------------------------------------------------------------

// Reference grammar, written independently of codec.cpp: splits `rest` at every comma and
// classifies each field. A field is -?[0-9]+; its value saturates far beyond int32.
struct RefField {
  bool syntax_ok = false;
  std::int64_t value = 0;
};

std::vector<RefField> ref_fields(std::string_view rest) {
  std::vector<RefField> fields(1);
  bool neg = false;
  std::size_t digits = 0;
  auto finish = [&] {
    RefField& f = fields.back();
    f.syntax_ok = f.syntax_ok && digits > 0;
    if (neg) f.value = -f.value;
  };
  fields.back().syntax_ok = true;
  for (std::size_t i = 0; i < rest.size(); ++i) {
    const char c = rest[i];
    RefField& f = fields.back();
    if (c == ',') {
      finish();
      fields.push_back({true, 0});
      neg = false;
      digits = 0;
    } else if (c == '-' && digits == 0 && !neg) {
      neg = true;
    } else if (c >= '0' && c <= '9') {
      ++digits;
      if (f.value < (std::int64_t{1} << 40)) f.value = f.value * 10 + (c - '0');
    } else {
      f.syntax_ok = false;
    }
  }
  finish();
  return fields;
}

bool fits_int32(std::int64_t v) {
  return v >= INT32_MIN && v <= INT32_MAX;
}

// What parse_reply must return for `line`, and the values on success.
CodecError ref_reply(std::string_view line, const ReplyShape& shape,
                     std::vector<std::int32_t>& values) {
  if (line.empty()) return CodecError::empty_line;
  if (line.size() > kMaxLineLength) return CodecError::line_too_long;
  if (line == "Command not found") return CodecError::command_not_found;
  if (line == "z" || (line.size() >= 2 && line[0] == 'z' && line[1] == ',')) {
    return CodecError::protocol_error;
  }
  if (line[0] != to_lower(shape.command)) return CodecError::wrong_letter;
  if (line.size() == 1) return shape.count == 0 ? CodecError::ok : CodecError::wrong_field_count;
  if (line[1] != ',') return CodecError::bad_syntax;
  const std::vector<RefField> fields = ref_fields(line.substr(2));
  for (const RefField& f : fields) {
    if (!f.syntax_ok) return CodecError::bad_syntax;
  }
  if (fields.size() != shape.count) return CodecError::wrong_field_count;
  for (const RefField& f : fields) {
    if (!fits_int32(f.value) || f.value < shape.min || f.value > shape.max) {
      return CodecError::number_out_of_range;
    }
  }
  for (const RefField& f : fields) values.push_back(static_cast<std::int32_t>(f.value));
  return CodecError::ok;
}

// What parse_command must return for `line` (T's text is checked separately).
CodecError ref_command(std::string_view line, std::vector<std::int32_t>& args) {
  if (line.empty()) return CodecError::empty_line;
  if (line.size() > kMaxLineLength) return CodecError::line_too_long;
  if (!is_upper(line[0])) return CodecError::not_a_command;
  if (line.size() == 1) return CodecError::ok;
  if (line[1] != ',') return CodecError::bad_syntax;
  std::string_view rest = line.substr(2);
  if (line[0] == 'T') rest = rest.substr(0, rest.find(','));
  const std::vector<RefField> fields = ref_fields(rest);
  for (const RefField& f : fields) {
    if (!f.syntax_ok) return CodecError::bad_syntax;
  }
  if (fields.size() > 8) return CodecError::bad_syntax;
  for (const RefField& f : fields) {
    if (!fits_int32(f.value)) return CodecError::number_out_of_range;
  }
  for (const RefField& f : fields) args.push_back(static_cast<std::int32_t>(f.value));
  return CodecError::ok;
}

CodecError ref_version(std::string_view line) {
  if (line.empty()) return CodecError::empty_line;
  if (line.size() > kMaxLineLength) return CodecError::line_too_long;
  if (line == "Command not found") return CodecError::command_not_found;
  if (line == "z" || (line.size() >= 2 && line[0] == 'z' && line[1] == ',')) {
    return CodecError::protocol_error;
  }
  if (line[0] != 'b') return CodecError::wrong_letter;
  if (line.size() == 1) return CodecError::wrong_field_count;
  if (line[1] != ',') return CodecError::bad_syntax;
  std::size_t n = 1;
  bool empty_field = true;
  for (char c : line.substr(2)) {
    if (c == ',') {
      if (empty_field) return CodecError::bad_syntax;
      ++n;
      empty_field = true;
    } else if ((c >= '0' && c <= '9') || c == '.') {
      empty_field = false;
    } else {
      return CodecError::bad_syntax;
    }
  }
  if (empty_field) return CodecError::bad_syntax;
  return n == 2 ? CodecError::ok : CodecError::wrong_field_count;
}

bool same_command(const ParsedCommand& a, const ParsedCommand& b) {
  return a.letter == b.letter && a.argc == b.argc &&
         std::equal(a.args.begin(), a.args.begin() + static_cast<std::ptrdiff_t>(a.argc),
                    b.args.begin()) &&
         a.text == b.text;
}

void check_command(std::string_view line) {
  ParsedCommand pc;
  pc.letter = '?';
  pc.args.fill(0x5A5A5A5A);
  pc.argc = 99;
  const std::error_code ec = parse_command(line, pc);
  check_codec_error(ec);
  std::vector<std::int32_t> ref_args;
  FUZZ_CHECK(ec == ref_command(line, ref_args));
  if (!ec) {
    FUZZ_CHECK(pc.argc == ref_args.size());
    FUZZ_CHECK(std::equal(ref_args.begin(), ref_args.end(), pc.args.begin()));
  }

  if (line.empty()) FUZZ_CHECK(ec == CodecError::empty_line);
  if (line.size() > kMaxLineLength) FUZZ_CHECK(ec == CodecError::line_too_long);
  if (!line.empty() && line.size() <= kMaxLineLength && !is_upper(line[0])) {
    FUZZ_CHECK(ec == CodecError::not_a_command);
  }

  if (ec) {
    FUZZ_CHECK(ec == CodecError::empty_line || ec == CodecError::line_too_long ||
               ec == CodecError::not_a_command || ec == CodecError::bad_syntax ||
               ec == CodecError::number_out_of_range);
    FUZZ_CHECK(pc.letter == '?' && pc.argc == 99);  // untouched on error
    return;
  }

  FUZZ_CHECK(pc.letter == line[0]);
  FUZZ_CHECK(pc.argc <= pc.args.size());
  if (pc.argc == 0) FUZZ_CHECK(line.size() == 1);
  const std::span<const std::int32_t> args(pc.args.data(), pc.argc);

  std::string again = encode_command(pc.letter, args);
  FUZZ_CHECK(again.ends_with(kCommandTerminator));
  again.resize(again.size() - kCommandTerminator.size());
  if (pc.letter == 'T') {
    FUZZ_CHECK(pc.argc <= 1);
    if (!pc.text.empty()) {
      // text is a view into the line, at its end.
      FUZZ_CHECK(pc.text.data() >= line.data());
      FUZZ_CHECK(pc.text.data() + pc.text.size() == line.data() + line.size());
      again += ',';
      again += pc.text;
    }
  } else {
    FUZZ_CHECK(pc.text.empty());
    FUZZ_CHECK(again.size() <= line.size());  // the canonical form is never longer
  }

  ParsedCommand pc2;
  FUZZ_CHECK(!parse_command(again, pc2));
  FUZZ_CHECK(same_command(pc, pc2));
}

constexpr std::int32_t kSentinel = 0x5A5A5A5A;

void check_reply(std::string_view line, const ReplyShape& shape) {
  if (shape.count > 12) return;
  std::array<std::int32_t, 16> buf;
  buf.fill(kSentinel);
  const std::error_code ec = parse_reply(line, shape, std::span(buf.data(), shape.count));
  check_codec_error(ec);
  std::vector<std::int32_t> ref_values;
  FUZZ_CHECK(ec == ref_reply(line, shape, ref_values));
  if (!ec) FUZZ_CHECK(std::equal(ref_values.begin(), ref_values.end(), buf.begin()));

  // Never writes beyond shape.count.
  for (std::size_t i = shape.count; i < buf.size(); ++i) FUZZ_CHECK(buf[i] == kSentinel);

  if (line.empty()) FUZZ_CHECK(ec == CodecError::empty_line);
  if (line.size() > kMaxLineLength) FUZZ_CHECK(ec == CodecError::line_too_long);
  if (line == "Command not found") FUZZ_CHECK(ec == CodecError::command_not_found);
  if (line.size() <= kMaxLineLength && (line == "z" || line.starts_with("z,"))) {
    FUZZ_CHECK(ec == CodecError::protocol_error);
  }

  if (ec) {
    FUZZ_CHECK(ec == CodecError::empty_line || ec == CodecError::line_too_long ||
               ec == CodecError::command_not_found || ec == CodecError::protocol_error ||
               ec == CodecError::wrong_letter || ec == CodecError::bad_syntax ||
               ec == CodecError::wrong_field_count || ec == CodecError::number_out_of_range);
    for (std::int32_t v : buf) FUZZ_CHECK(v == kSentinel);  // untouched on error
    if (ec == CodecError::wrong_letter) FUZZ_CHECK(line[0] != to_lower(shape.command));
    return;
  }

  FUZZ_CHECK(line[0] == to_lower(shape.command));
  const std::span<const std::int32_t> values(buf.data(), shape.count);
  for (std::int32_t v : values) FUZZ_CHECK(v >= shape.min && v <= shape.max);

  // encode_reply wants a letter (asserted); a data-made shape may use any byte.
  const bool letter = is_upper(shape.command) || (shape.command >= 'a' && shape.command <= 'z');
  if (!letter) return;
  const std::string again = encode_reply(shape.command, values);
  FUZZ_CHECK(again.ends_with("\r\n"));
  FUZZ_CHECK(again.size() - 2 <= line.size());
  std::array<std::int32_t, 16> buf2;
  buf2.fill(kSentinel);
  FUZZ_CHECK(!parse_reply(std::string_view(again).substr(0, again.size() - 2), shape,
                          std::span(buf2.data(), shape.count)));
  FUZZ_CHECK(std::equal(values.begin(), values.end(), buf2.begin()));
}

void check_version(std::string_view line) {
  Version v{"?", "?"};
  const std::error_code ec = parse_version_reply(line, v);
  check_codec_error(ec);
  FUZZ_CHECK(ec == ref_version(line));
  if (ec) {
    FUZZ_CHECK(v.bios == "?" && v.protocol == "?");
    return;
  }
  for (const std::string& s : {v.bios, v.protocol}) {
    FUZZ_CHECK(!s.empty());
    FUZZ_CHECK(s.find_first_not_of("0123456789.") == std::string::npos);
  }
  FUZZ_CHECK("b," + v.bios + "," + v.protocol == line);
}

void check_line_parsers(std::string_view line, std::string_view data) {
  check_command(line);
  check_version(line);
  static constexpr std::array kShapes = {
      reply::kEncoders, reply::kSpeeds,  reply::kProximity, reply::kAmbient, reply::kStatus,
      reply::kAnalog,   reply::kBusByte, reply::ack('D'),   reply::ack('G'), reply::ack('Z'),
  };
  for (const ReplyShape& shape : kShapes) check_reply(line, shape);

  // A shape made from the input: the line's own letter, so parsing gets past the letter check.
  if (!line.empty() && data.size() >= 3) {
    ReplyShape shape;
    shape.command = line[0];
    shape.count = static_cast<unsigned char>(data[0]) % 11;
    const auto a = static_cast<std::int32_t>(static_cast<signed char>(data[1])) * 8;
    const auto b = static_cast<std::int32_t>(static_cast<signed char>(data[2])) * 8;
    shape.min = std::min(a, b);
    shape.max = std::max(a, b);
    check_reply(line, shape);
    shape.min = INT32_MIN;
    shape.max = INT32_MAX;
    check_reply(line, shape);
  }
}

// --- encoders ------------------------------------------------------------------------------------

class Reader {
 public:
  explicit Reader(std::string_view d) : d_(d) {}
  std::uint8_t byte() { return pos_ < d_.size() ? static_cast<std::uint8_t>(d_[pos_++]) : 0; }
  std::int32_t int32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | byte();
    return static_cast<std::int32_t>(v);
  }

 private:
  std::string_view d_;
  std::size_t pos_ = 0;
};

void check_encoders(std::string_view data) {
  Reader r(data);
  const char letter = static_cast<char>('A' + r.byte() % 26);
  const std::size_t argc = r.byte() % 9;
  std::array<std::int32_t, 8> args{};
  for (std::size_t i = 0; i < argc; ++i) args[i] = r.int32();
  const std::span<const std::int32_t> in(args.data(), argc);

  // encode_command -> framer -> parse_command.
  const std::string cmd = encode_command(letter, in);
  FUZZ_CHECK(cmd.size() <= 1 + 8 * 12 + 1);
  LineFramer framer;
  framer.feed(cmd);
  const std::optional<LineFramer::Line> line = framer.next();
  FUZZ_CHECK(line && !line->overlong);
  FUZZ_CHECK(!framer.next() && framer.pending_bytes() == 0);
  FUZZ_CHECK(line->text + std::string(kCommandTerminator) == cmd);
  ParsedCommand pc;
  FUZZ_CHECK(!parse_command(line->text, pc));
  FUZZ_CHECK(pc.letter == letter);
  if (letter == 'T' && argc > 1) {
    FUZZ_CHECK(pc.argc == 1 && pc.args[0] == args[0]);
    const std::size_t second_comma = line->text.find(',', 2);
    FUZZ_CHECK(pc.text == std::string_view(line->text).substr(second_comma + 1));
  } else {
    FUZZ_CHECK(pc.argc == argc);
    FUZZ_CHECK(std::equal(in.begin(), in.end(), pc.args.begin()));
  }

  // encode_reply -> framer -> parse_reply, and the wrong shapes.
  const std::string rep = encode_reply(letter, in);
  FUZZ_CHECK(rep.ends_with("\r\n"));
  framer.feed(rep);
  const std::optional<LineFramer::Line> rline = framer.next();
  FUZZ_CHECK(rline && !rline->overlong && rline->text[0] == to_lower(letter));
  FUZZ_CHECK(!framer.next() && framer.pending_bytes() == 0);
  std::array<std::int32_t, 9> out{};
  const ReplyShape shape{letter, argc, INT32_MIN, INT32_MAX};
  if (letter == 'Z') {
    // "z" and "z,..." are the robot's protocol error, whatever the expected letter.
    FUZZ_CHECK(parse_reply(rline->text, shape, out) == CodecError::protocol_error);
  } else {
    FUZZ_CHECK(!parse_reply(rline->text, shape, out));
    FUZZ_CHECK(std::equal(in.begin(), in.end(), out.begin()));
    FUZZ_CHECK(parse_reply(rline->text, {letter, argc + 1, INT32_MIN, INT32_MAX}, out) ==
               CodecError::wrong_field_count);
    const char other = letter == 'A' ? 'B' : 'A';
    FUZZ_CHECK(parse_reply(rline->text, {other, argc, INT32_MIN, INT32_MAX}, out) ==
               CodecError::wrong_letter);
  }

  // counter_delta is the wrap-around distance.
  const std::int32_t before = r.int32();
  const std::int32_t after = r.int32();
  const std::int32_t delta = counter_delta(before, after);
  FUZZ_CHECK(static_cast<std::uint32_t>(before) + static_cast<std::uint32_t>(delta) ==
             static_cast<std::uint32_t>(after));
  FUZZ_CHECK(counter_delta(before, before) == 0);
  if (delta != INT32_MIN) FUZZ_CHECK(counter_delta(after, before) == -delta);
}

}  // namespace

int coverd_fuzz_codec(const std::uint8_t* data, std::size_t size) {
  if (size > 1 << 16) return 0;  // keep single runs fast; longer inputs add nothing
  const std::string_view in(reinterpret_cast<const char*>(data), size);

  const std::vector<LineFramer::Line> lines = check_framing(in);
  for (const LineFramer::Line& line : lines) check_line_parsers(line.text, in);
  // The raw input as one line: control bytes, terminators and overlong text included.
  if (size <= 2 * kMaxLineLength) check_line_parsers(in, in);

  check_encoders(in);
  return 0;
}
