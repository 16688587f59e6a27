#pragma once
// The Khepera I/II serial ASCII protocol as pure functions and a byte framer: no file
// descriptor, no clock, no exceptions. Used by the driver (commands out, replies in) and by the
// emulator (commands in, replies out). See khepera-protocol.md in docs/.

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <system_error>

namespace coverd::khepera {

// Longest line either side accepts (khepera-protocol.md: emulator accepts up to 255 characters).
inline constexpr std::size_t kMaxLineLength = 255;

enum class CodecError {
  ok = 0,
  empty_line = 1,       // nothing but a terminator
  line_too_long,        // more than kMaxLineLength characters before a terminator
  not_a_command,        // first character is not an upper-case letter
  command_not_found,    // the robot's "Command not found" reply
  protocol_error,       // the robot's "z,..." reply
  wrong_letter,         // a reply whose first letter is not the expected lower-case letter
  bad_syntax,           // not letter(,signed-decimal)* : stray characters, empty field, '+'
  wrong_field_count,    // the right letter with the wrong number of values
  number_out_of_range,  // a value outside the range the reply or command allows
};

// Success is an error code equal to CodecError::ok: false in a boolean test.
const std::error_category& codec_category();
std::error_code make_error_code(CodecError e);

}  // namespace coverd::khepera

template <>
struct std::is_error_code_enum<coverd::khepera::CodecError> : std::true_type {};

namespace coverd::khepera {

// Splits a byte stream into lines. A line ends with CR, LF or CRLF (CRLF counts once; a lone CR
// followed later by LF never yields an empty line). Empty lines are skipped. A line longer than
// kMaxLineLength is reported once as overlong and its bytes are dropped up to the next
// terminator. NUL and other control bytes stay in the line (parsers reject them).
class LineFramer {
 public:
  struct Line {
    std::string text;       // without its terminator
    bool overlong = false;  // text is empty when true
  };

  void feed(std::string_view bytes);
  std::optional<Line> next();  // the next complete line, or nullopt until more bytes arrive
  void clear();                // drop everything buffered, including a partial line
  std::size_t pending_bytes() const { return buffer_.size() - read_pos_; }

 private:
  std::string buffer_;
  std::size_t read_pos_ = 0;
  bool discarding_ = false;   // inside an overlong line
  bool last_was_cr_ = false;  // the previous terminator was CR: swallow one LF
};

// --- Driver side: commands to bytes ------------------------------------------------------------

// The terminator the driver sends after every command.
inline constexpr std::string_view kCommandTerminator = "\n";

// "X,a,b,...\n". letter must be an upper-case ASCII letter; at most 8 arguments.
std::string encode_command(char letter, std::span<const std::int32_t> args = {});

// Expected shape of a reply: the lower-case letter of the command, `count` values, each within
// [min, max] (inclusive).
struct ReplyShape {
  char command = 'H';  // the upper-case command letter this reply answers
  std::size_t count = 0;
  std::int32_t min = INT32_MIN;
  std::int32_t max = INT32_MAX;
};

// Shapes of the replies the driver reads (khepera-protocol.md section 3).
namespace reply {
inline constexpr ReplyShape ack(char command) {
  return {command, 0, 0, 0};
}
inline constexpr ReplyShape kEncoders{'H', 2, INT32_MIN, INT32_MAX};
inline constexpr ReplyShape kSpeeds{'E', 2, -32768, 32767};
inline constexpr ReplyShape kProximity{'N', 8, 0, 1023};
inline constexpr ReplyShape kAmbient{'O', 8, 0, 1023};
inline constexpr ReplyShape kStatus{'K', 6, INT32_MIN, INT32_MAX};
inline constexpr ReplyShape kAnalog{'I', 1, 0, 1023};
inline constexpr ReplyShape kBusByte{'R', 1, 0, 255};
}  // namespace reply

// Parse one reply line (without terminator) against `shape`, writing the values to
// out[0..shape.count). Classifies "Command not found" and "z,..." lines. out.size() must be at
// least shape.count.
std::error_code parse_reply(std::string_view line, const ReplyShape& shape,
                            std::span<std::int32_t> out);

// The B reply: "b,<bios>,<protocol>", versions kept as text (e.g. "5.01").
struct Version {
  std::string bios;
  std::string protocol;
};
std::error_code parse_version_reply(std::string_view line, Version& out);

// --- Emulator side: bytes to commands, replies to bytes --------------------------------------

struct ParsedCommand {
  char letter = 0;
  std::array<std::int32_t, 8> args{};
  std::size_t argc = 0;
  std::string_view text;  // for T: everything after "T,<id>," (may be empty); else empty
};

// Parse one command line (without terminator): an upper-case letter, then zero or more
// ",<signed decimal int32>" (at most 8). T keeps its turret command as text after the id.
// Returns not_a_command for a line not starting with an upper-case letter, bad_syntax or
// number_out_of_range (does not fit int32) otherwise.
std::error_code parse_command(std::string_view line, ParsedCommand& out);

// "x,v0,v1,...\r\n" with x the lower-case form of `command`.
std::string encode_reply(char command, std::span<const std::int32_t> values = {});
inline constexpr std::string_view kCommandNotFound = "Command not found\r\n";
inline constexpr std::string_view kProtocolError = "z,Protocol error\r\n";

// Counter difference that survives 32-bit wrap-around: the signed distance from `before` to
// `after` on the int32 circle.
constexpr std::int32_t counter_delta(std::int32_t before, std::int32_t after) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(after) -
                                   static_cast<std::uint32_t>(before));
}

}  // namespace coverd::khepera
