#include "config/json_reader.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "config/error.hpp"

namespace coverd::config::detail {

namespace {

constexpr std::size_t kMaxQuoted = 40;

std::string quote(const std::string& s) {
  using nlohmann::json;
  std::string text = json(s).dump(-1, ' ', false, json::error_handler_t::replace);
  if (text.size() > kMaxQuoted + 2) text = text.substr(0, kMaxQuoted + 1) + "...\"";
  return text;
}

std::string elements(std::size_t n) {
  if (n == 0) return "an empty array";
  return "an array of " + std::to_string(n) + (n == 1 ? " element" : " elements");
}

// The part of nlohmann's message after its own "parse error at line L, column C: ".
std::string parse_error_detail(const std::string& what) {
  const auto column = what.find(", column ");
  if (column != std::string::npos) {
    const auto colon = what.find(": ", column);
    if (colon != std::string::npos) return what.substr(colon + 2);
  }
  const auto bracket = what.find("] ");
  return bracket == std::string::npos ? what : what.substr(bracket + 2);
}

std::string read_text(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(file.c_str(), "rb"), &std::fclose);
  if (!f) throw InputError(file, "", std::string("cannot read: ") + std::strerror(errno));
  std::string text;
  char buf[8192];
  std::size_t n = 0;
  do {
    n = std::fread(buf, 1, sizeof buf, f.get());
    if (n < sizeof buf && std::ferror(f.get())) {
      throw InputError(file, "", std::string("cannot read: ") + std::strerror(errno));
    }
    text.append(buf, n);
  } while (n == sizeof buf);
  return text;
}

}  // namespace

std::string format_number(double x) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, res.ptr);
}

std::string describe(const nlohmann::json& value) {
  using T = nlohmann::json::value_t;
  switch (value.type()) {
    case T::null:
      return "null";
    case T::boolean:
      return std::string("the boolean ") + (value.get<bool>() ? "true" : "false");
    case T::number_integer:
    case T::number_unsigned:
      return "the number " + value.dump();
    case T::number_float:
      return "the number " + format_number(value.get<double>());
    case T::string:
      return "the string " + quote(value.get_ref<const std::string&>());
    case T::array:
      return elements(value.size());
    case T::object:
      return "an object";
    case T::binary:
      return "a binary value";
    case T::discarded:
      break;
  }
  return "nothing";
}

nlohmann::json read_json_file(const std::filesystem::path& path) {
  return parse_json_text(read_text(path), path.string());
}

namespace {

// Where the parser is, for naming a duplicated key: nlohmann keeps the last of two silently,
// so a file with two "arena" objects meant the second one without a word.
struct Frame {
  bool array = false;
  std::size_t next = 0;  // arrays: the next element's index
  std::string path;
  std::string key;  // objects: the key being read
  std::vector<std::string> keys;
};

std::string child_path(Frame& f) {
  if (f.array) return f.path + "[" + std::to_string(f.next++) + "]";
  return f.path.empty() ? f.key : f.path + "." + f.key;
}

}  // namespace

nlohmann::json parse_json_text(const std::string& text, const std::string& source) {
  std::vector<Frame> stack;
  const nlohmann::json::parser_callback_t track = [&](int, nlohmann::json::parse_event_t event,
                                                      nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start: {
        Frame f;
        f.array = event == E::array_start;
        if (!stack.empty()) f.path = child_path(stack.back());
        stack.push_back(std::move(f));
        break;
      }
      case E::object_end:
      case E::array_end:
        if (!stack.empty()) stack.pop_back();
        break;
      case E::key: {
        Frame& f = stack.back();
        f.key = parsed.get<std::string>();
        if (std::find(f.keys.begin(), f.keys.end(), f.key) != f.keys.end())
          throw InputError(source, f.path.empty() ? f.key : f.path + "." + f.key,
                           "duplicate key: the file gives it twice, and only one can count");
        f.keys.push_back(f.key);
        break;
      }
      case E::value:
        if (!stack.empty() && stack.back().array) ++stack.back().next;
        break;
    }
    return true;
  };
  try {
    return nlohmann::json::parse(text, track);
  } catch (const nlohmann::json::parse_error& e) {
    const std::size_t offset = std::min(e.byte == 0 ? 0 : e.byte - 1, text.size());
    const auto begin = text.begin();
    const auto line = 1 + std::count(begin, begin + static_cast<std::ptrdiff_t>(offset), '\n');
    const auto last_newline = text.rfind('\n', offset == 0 ? 0 : offset - 1);
    const std::size_t line_start =
        (last_newline == std::string::npos || last_newline >= offset) ? 0 : last_newline + 1;
    throw InputError(source, "",
                     "invalid JSON at line " + std::to_string(line) + ", column " +
                         std::to_string(offset - line_start + 1) + ": " +
                         parse_error_detail(e.what()));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source, "", std::string("invalid JSON: ") + e.what());
  }
}

Reader::Reader(const nlohmann::json& value, const std::string& source, std::string path)
    : value_(&value), source_(&source), path_(std::move(path)) {}

void Reader::fail(const std::string& expected) const {
  throw InputError(*source_, path_, "expected " + expected + "; got " + describe(*value_));
}

void Reader::fail_message(const std::string& message) const {
  throw InputError(*source_, path_, message);
}

double Reader::number() const {
  if (!value_->is_number()) fail("a number");
  const double x = value_->get<double>();
  if (!std::isfinite(x)) fail("a finite number");
  return x;
}

double Reader::positive() const {
  if (!value_->is_number()) fail("a number > 0");
  const double x = value_->get<double>();
  if (!std::isfinite(x) || !(x > 0.0)) fail("a number > 0");
  return x;
}

double Reader::number_in(double lo_exclusive, double hi_inclusive) const {
  const std::string expected =
      "a number > " + format_number(lo_exclusive) + " and <= " + format_number(hi_inclusive);
  if (!value_->is_number()) fail(expected);
  const double x = value_->get<double>();
  if (!std::isfinite(x) || !(x > lo_exclusive) || !(x <= hi_inclusive)) fail(expected);
  return x;
}

int Reader::integer(int lo, int hi) const {
  std::string expected = "an integer";
  if (lo != std::numeric_limits<int>::min() || hi != std::numeric_limits<int>::max()) {
    expected += " in " + std::to_string(lo) + ".." + std::to_string(hi);
  }
  std::int64_t i = 0;
  if (value_->is_number_unsigned()) {
    const auto u = value_->get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) fail(expected);
    i = static_cast<std::int64_t>(u);
  } else if (value_->is_number_integer()) {
    i = value_->get<std::int64_t>();
  } else if (value_->is_number_float()) {
    const double x = value_->get<double>();
    if (!std::isfinite(x) || std::trunc(x) != x || x < lo || x > hi) fail(expected);
    i = static_cast<std::int64_t>(x);
  } else {
    fail(expected);
  }
  if (i < lo || i > hi) fail(expected);
  return static_cast<int>(i);
}

std::string Reader::string() const {
  if (!value_->is_string()) fail("a string");
  return value_->get<std::string>();
}

std::string Reader::non_empty_string() const {
  if (!value_->is_string() || value_->get_ref<const std::string&>().empty()) {
    fail("a non-empty string");
  }
  return value_->get<std::string>();
}

std::size_t Reader::array(const std::string& expected, std::size_t min_size,
                          std::size_t max_size) const {
  if (!value_->is_array() || value_->size() < min_size || value_->size() > max_size) {
    fail(expected);
  }
  return value_->size();
}

Reader Reader::at(std::size_t index) const {
  return Reader((*value_)[index], *source_, path_ + "[" + std::to_string(index) + "]");
}

std::array<double, 2> Reader::point() const {
  array("a point [x, y] of 2 numbers", 2, 2);
  return {at(0).number(), at(1).number()};
}

ObjectReader Reader::object() const {
  return ObjectReader(*this);
}

ObjectReader::ObjectReader(const Reader& reader) : reader_(reader) {
  if (!reader_.json().is_object()) reader_.fail("an object");
}

std::string ObjectReader::child_path(std::string_view key) const {
  if (reader_.path().empty()) return std::string(key);
  return reader_.path() + "." + std::string(key);
}

std::optional<Reader> ObjectReader::optional(std::string_view key) {
  if (std::find(known_.begin(), known_.end(), key) == known_.end()) known_.emplace_back(key);
  const auto& obj = reader_.json();
  const auto it = obj.find(std::string(key));
  if (it == obj.end()) return std::nullopt;
  return Reader(*it, reader_.source(), child_path(key));
}

Reader ObjectReader::required(std::string_view key, const std::string& expected) {
  if (auto r = optional(key)) return *r;
  throw InputError(reader_.source(), child_path(key),
                   "expected " + expected + "; got nothing (the key is required)");
}

void ObjectReader::finish() const {
  for (const auto& [key, value] : reader_.json().items()) {
    if (std::find(known_.begin(), known_.end(), key) != known_.end()) continue;
    std::string list;
    for (const auto& k : known_) list += (list.empty() ? "" : ", ") + k;
    throw InputError(reader_.source(), child_path(key), "unknown key; expected one of: " + list);
  }
}

}  // namespace coverd::config::detail
