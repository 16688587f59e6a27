// Khepera serial codec: see codec.hpp and docs/khepera-protocol.md.
//
// Everything here is pure: no I/O, no clock, no exceptions (beyond std::bad_alloc from the
// std::string results). Numbers are parsed with std::from_chars, never std::stoi.
//
// Success is reported as make_error_code(CodecError::ok): false in a boolean test, and equal
// to CodecError::ok (a default std::error_code{} is not, being in the system category).

#include "khepera/codec.hpp"

#include <cassert>
#include <charconv>
#include <limits>

namespace coverd::khepera {

// --- error category --------------------------------------------------------------------------

namespace {

class CodecCategory final : public std::error_category {
 public:
  const char* name() const noexcept override { return "khepera.codec"; }

  std::string message(int value) const override {
    switch (static_cast<CodecError>(value)) {
      case CodecError::ok:
        return "success";
      case CodecError::empty_line:
        return "empty line";
      case CodecError::line_too_long:
        return "line longer than 255 characters";
      case CodecError::not_a_command:
        return "line does not start with an upper-case command letter";
      case CodecError::command_not_found:
        return "robot answered \"Command not found\"";
      case CodecError::protocol_error:
        return "robot answered with a \"z,\" protocol error";
      case CodecError::wrong_letter:
        return "reply letter does not match the command";
      case CodecError::bad_syntax:
        return "malformed line: expected letter(,signed-decimal)*";
      case CodecError::wrong_field_count:
        return "reply has the wrong number of values";
      case CodecError::number_out_of_range:
        return "value out of the allowed range";
    }
    return "unknown khepera.codec error";
  }
};

constexpr bool is_upper(char c) {
  return c >= 'A' && c <= 'Z';
}
[[maybe_unused]] constexpr bool is_lower(char c) {
  return c >= 'a' && c <= 'z';
}
constexpr bool is_digit(char c) {
  return c >= '0' && c <= '9';
}
constexpr bool is_terminator(char c) {
  return c == '\r' || c == '\n';
}
constexpr char to_lower(char c) {
  return is_upper(c) ? static_cast<char>(c - 'A' + 'a') : c;
}

// Syntax of one numeric field: an optional '-' then one or more digits, nothing else.
constexpr bool is_decimal(std::string_view field) {
  if (!field.empty() && field.front() == '-') field.remove_prefix(1);
  if (field.empty()) return false;
  for (char c : field) {
    if (!is_digit(c)) return false;
  }
  return true;
}

// Value of a field that passed is_decimal(); nullopt when it does not fit int32.
std::optional<std::int32_t> decimal_value(std::string_view field) {
  std::int32_t value = 0;
  const char* const end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, value);
  if (ec != std::errc{} || ptr != end) return std::nullopt;
  return value;
}

// Walks the comma-separated fields of `rest` (the part after "x,"). Calls f(field) for each;
// stops early when f returns false. Returns the number of fields visited.
template <typename F>
std::size_t for_each_field(std::string_view rest, F&& f) {
  std::size_t n = 0;
  while (true) {
    const std::size_t comma = rest.find(',');
    const std::string_view field = rest.substr(0, comma);
    ++n;
    if (!f(field)) return n;
    if (comma == std::string_view::npos) return n;
    rest.remove_prefix(comma + 1);
  }
}

// Lines the robot sends instead of a reply.
std::error_code classify_robot_error(std::string_view line) {
  if (line.empty()) return CodecError::empty_line;
  if (line.size() > kMaxLineLength) return CodecError::line_too_long;
  if (line == kCommandNotFound.substr(0, kCommandNotFound.size() - 2)) {
    return CodecError::command_not_found;
  }
  if (line == "z" || line.starts_with("z,")) return CodecError::protocol_error;
  return {};
}

void append_int(std::string& s, std::int32_t v) {
  char buf[16];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  (void)ec;  // 16 characters always hold an int32
  s.append(buf, ptr);
}

}  // namespace

const std::error_category& codec_category() {
  static const CodecCategory category;
  return category;
}

std::error_code make_error_code(CodecError e) {
  return {static_cast<int>(e), codec_category()};
}

// --- LineFramer ------------------------------------------------------------------------------

void LineFramer::feed(std::string_view bytes) {
  if (bytes.empty()) return;

  // Inside an overlong line with nothing else buffered: drop its bytes right here so a stream
  // without terminators never accumulates. Keep the terminator so next() sees the line end.
  if (discarding_ && read_pos_ == buffer_.size()) {
    std::size_t i = 0;
    while (i < bytes.size() && !is_terminator(bytes[i])) ++i;
    bytes.remove_prefix(i);
    if (bytes.empty()) return;
  }

  // Compaction: once at least half of the buffer is consumed, drop the consumed prefix. The
  // cost is amortised over the bytes consumed, and the live part stays bounded by what the
  // caller fed but has not read.
  if (read_pos_ > 0 && read_pos_ * 2 >= buffer_.size()) {
    buffer_.erase(0, read_pos_);
    read_pos_ = 0;
  }
  buffer_.append(bytes);
}

std::optional<LineFramer::Line> LineFramer::next() {
  while (read_pos_ < buffer_.size()) {
    if (last_was_cr_) {
      // A CR ended the previous line: one LF right after it is part of the same terminator,
      // even when it arrives in a later feed().
      last_was_cr_ = false;
      if (buffer_[read_pos_] == '\n') {
        ++read_pos_;
        continue;
      }
    }

    if (discarding_) {
      std::size_t i = read_pos_;
      while (i < buffer_.size() && !is_terminator(buffer_[i])) ++i;
      if (i == buffer_.size()) {
        read_pos_ = i;  // all of it belongs to the overlong line
        break;
      }
      discarding_ = false;
      last_was_cr_ = buffer_[i] == '\r';
      read_pos_ = i + 1;
      continue;
    }

    // Look for a terminator within kMaxLineLength + 1 characters: if none is there, the line is
    // overlong whatever follows.
    const std::size_t avail = buffer_.size() - read_pos_;
    const std::size_t limit = avail < kMaxLineLength + 1 ? avail : kMaxLineLength + 1;
    std::size_t len = 0;
    while (len < limit && !is_terminator(buffer_[read_pos_ + len])) ++len;

    if (len == limit && len > kMaxLineLength) {
      // More than kMaxLineLength characters and no terminator among them.
      discarding_ = true;
      read_pos_ += len;
      return Line{{}, true};
    }
    if (len == avail) break;  // partial line, wait for more bytes

    const std::size_t start = read_pos_;
    last_was_cr_ = buffer_[start + len] == '\r';
    read_pos_ = start + len + 1;
    if (len == 0) continue;  // empty line
    return Line{buffer_.substr(start, len), false};
  }

  if (read_pos_ == buffer_.size() && read_pos_ > 0) {
    buffer_.clear();  // keeps the capacity: no new allocation for the next feed()
    read_pos_ = 0;
  }
  return std::nullopt;
}

void LineFramer::clear() {
  buffer_.clear();
  read_pos_ = 0;
  discarding_ = false;
  last_was_cr_ = false;
}

// --- Driver side ---------------------------------------------------------------------------------

std::string encode_command(char letter, std::span<const std::int32_t> args) {
  assert(is_upper(letter));
  assert(args.size() <= 8);
  std::string s;
  s.reserve(1 + args.size() * 12 + kCommandTerminator.size());
  s.push_back(letter);
  for (std::int32_t v : args) {
    s.push_back(',');
    append_int(s, v);
  }
  s.append(kCommandTerminator);
  return s;
}

std::error_code parse_reply(std::string_view line, const ReplyShape& shape,
                            std::span<std::int32_t> out) {
  if (const std::error_code robot = classify_robot_error(line)) return robot;
  if (line.front() != to_lower(shape.command)) return CodecError::wrong_letter;

  assert(out.size() >= shape.count);
  if (out.size() < shape.count) return std::make_error_code(std::errc::invalid_argument);

  if (line.size() == 1) {
    return shape.count == 0 ? make_error_code(CodecError::ok)
                            : make_error_code(CodecError::wrong_field_count);
  }
  if (line[1] != ',') return CodecError::bad_syntax;
  const std::string_view rest = line.substr(2);

  // Pass 1: syntax and count, without looking at values.
  bool syntax_ok = true;
  const std::size_t n = for_each_field(rest, [&](std::string_view f) {
    syntax_ok = is_decimal(f);
    return syntax_ok;
  });
  if (!syntax_ok) return CodecError::bad_syntax;
  if (n != shape.count) return CodecError::wrong_field_count;

  // Pass 2: every value fits int32 and [min, max]. `out` is only written once all are good.
  bool range_ok = true;
  for_each_field(rest, [&](std::string_view f) {
    const std::optional<std::int32_t> v = decimal_value(f);
    range_ok = v && *v >= shape.min && *v <= shape.max;
    return range_ok;
  });
  if (!range_ok) return CodecError::number_out_of_range;

  // Pass 3: store.
  std::size_t i = 0;
  for_each_field(rest, [&](std::string_view f) {
    out[i++] = *decimal_value(f);
    return true;
  });
  return CodecError::ok;
}

std::error_code parse_version_reply(std::string_view line, Version& out) {
  if (const std::error_code robot = classify_robot_error(line)) return robot;
  if (line.front() != 'b') return CodecError::wrong_letter;
  if (line.size() == 1) return CodecError::wrong_field_count;
  if (line[1] != ',') return CodecError::bad_syntax;
  const std::string_view rest = line.substr(2);

  bool syntax_ok = true;
  const std::size_t n = for_each_field(rest, [&](std::string_view f) {
    syntax_ok = !f.empty();
    for (char c : f) {
      if (!is_digit(c) && c != '.') syntax_ok = false;
    }
    return syntax_ok;
  });
  if (!syntax_ok) return CodecError::bad_syntax;
  if (n != 2) return CodecError::wrong_field_count;

  const std::size_t comma = rest.find(',');
  out.bios.assign(rest.substr(0, comma));
  out.protocol.assign(rest.substr(comma + 1));
  return CodecError::ok;
}

// --- Emulator side -------------------------------------------------------------------------------

std::error_code parse_command(std::string_view line, ParsedCommand& out) {
  if (line.empty()) return CodecError::empty_line;
  if (line.size() > kMaxLineLength) return CodecError::line_too_long;
  if (!is_upper(line.front())) return CodecError::not_a_command;

  ParsedCommand cmd;
  cmd.letter = line.front();
  if (line.size() == 1) {
    out = cmd;
    return CodecError::ok;
  }
  if (line[1] != ',') return CodecError::bad_syntax;
  std::string_view rest = line.substr(2);

  if (cmd.letter == 'T') {
    // "T,<id>[,<turret command>]": only the id is numeric; the rest is opaque text.
    const std::size_t comma = rest.find(',');
    const std::string_view id = rest.substr(0, comma);
    if (!is_decimal(id)) return CodecError::bad_syntax;
    const std::optional<std::int32_t> v = decimal_value(id);
    if (!v) return CodecError::number_out_of_range;
    cmd.args[0] = *v;
    cmd.argc = 1;
    if (comma != std::string_view::npos) cmd.text = rest.substr(comma + 1);
    out = cmd;
    return CodecError::ok;
  }

  // Pass 1: syntax and count (at most cmd.args.size() fields).
  bool syntax_ok = true;
  const std::size_t n = for_each_field(rest, [&](std::string_view f) {
    syntax_ok = is_decimal(f);
    return syntax_ok;
  });
  if (!syntax_ok || n > cmd.args.size()) return CodecError::bad_syntax;

  // Pass 2: values.
  bool range_ok = true;
  for_each_field(rest, [&](std::string_view f) {
    const std::optional<std::int32_t> v = decimal_value(f);
    if (v) cmd.args[cmd.argc++] = *v;
    range_ok = v.has_value();
    return range_ok;
  });
  if (!range_ok) return CodecError::number_out_of_range;
  out = cmd;
  return CodecError::ok;
}

std::string encode_reply(char command, std::span<const std::int32_t> values) {
  assert(is_upper(command) || is_lower(command));
  std::string s;
  s.reserve(1 + values.size() * 12 + 2);
  s.push_back(to_lower(command));
  for (std::int32_t v : values) {
    s.push_back(',');
    append_int(s, v);
  }
  s.append("\r\n");
  return s;
}

}  // namespace coverd::khepera
