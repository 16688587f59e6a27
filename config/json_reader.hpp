#pragma once
// Internal to coverd_config: strict reading of JSON input files. Every value read carries its key
// path ("obstacles[2].rect", "serial.baud") so that each failure becomes an InputError naming
// the key, what was expected and what the file holds. No coercions between JSON types, except
// that an integer is a valid number.

#include <array>
#include <cstddef>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace coverd::config::detail {

// "the string \"38400\"", "the number 7", "an array of 3 elements", "null", ...
std::string describe(const nlohmann::json& value);
// Shortest decimal text that reads back as `x`.
std::string format_number(double x);

// Reads the file and parses it as JSON. InputError(file, "", "cannot read: ...") or
// InputError(file, "", "invalid JSON at line L, column C: ...").
nlohmann::json read_json_file(const std::filesystem::path& path);
// The parsing half of read_json_file, on text already read; `source` names it in messages.
nlohmann::json parse_json_text(const std::string& text, const std::string& source);

class ObjectReader;

// One JSON value at a key path. Holds references: the document must outlive the reader.
class Reader {
 public:
  Reader(const nlohmann::json& value, const std::string& source, std::string path);

  const nlohmann::json& json() const { return *value_; }
  const std::string& path() const { return path_; }
  const std::string& source() const { return *source_; }

  // InputError at this path: "expected <expected>; got <describe(value)>".
  [[noreturn]] void fail(const std::string& expected) const;
  // InputError at this path with a free-form message.
  [[noreturn]] void fail_message(const std::string& message) const;

  double number() const;    // any finite number
  double positive() const;  // finite, > 0
  double number_in(double lo_exclusive, double hi_inclusive) const;
  int integer(int lo = std::numeric_limits<int>::min(),
              int hi = std::numeric_limits<int>::max()) const;  // inclusive range
  std::string string() const;
  std::string non_empty_string() const;

  // Checks this is an array of min..max elements; `expected` describes the whole array.
  std::size_t array(const std::string& expected, std::size_t min_size,
                    std::size_t max_size = std::numeric_limits<std::size_t>::max()) const;
  Reader at(std::size_t index) const;  // only after array()
  // [x, y] of two finite numbers.
  std::array<double, 2> point() const;

  ObjectReader object() const;

 private:
  const nlohmann::json* value_;
  const std::string* source_;
  std::string path_;
};

// A JSON object whose keys are consumed one by one; finish() rejects the rest.
class ObjectReader {
 public:
  explicit ObjectReader(const Reader& reader);

  // The key's value if present; in both cases the key becomes a known one.
  std::optional<Reader> optional(std::string_view key);
  // The key's value; if absent, InputError "expected <expected>; got nothing (...)".
  Reader required(std::string_view key, const std::string& expected);
  // Throws InputError naming the first key not asked for, listing the known ones.
  void finish() const;

  const std::string& path() const { return reader_.path(); }

 private:
  std::string child_path(std::string_view key) const;

  Reader reader_;
  std::vector<std::string> known_;
};

}  // namespace coverd::config::detail
