#pragma once
// Shared by the config and world fuzz bodies: the input's text layer (parse_json_text) and the
// checks every InputError must pass, whatever the loader.

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "config/error.hpp"
#include "config/json_reader.hpp"
#include "fuzz_check.hpp"

namespace coverd::fuzz {

inline constexpr const char* kSource = "fuzz.json";

// "invalid JSON at line L, column C": the place must exist in the text.
inline void check_location(const std::string& text, const std::string& what) {
  const auto at = what.find("invalid JSON at line ");
  if (at == std::string::npos) return;  // e.g. a number out of range: no place is given
  unsigned long line = 0, column = 0;
  FUZZ_CHECK(
      std::sscanf(what.c_str() + at, "invalid JSON at line %lu, column %lu", &line, &column) == 2);
  FUZZ_CHECK(line >= 1 && column >= 1);
  std::size_t begin = 0;
  for (unsigned long l = 1; l < line; ++l) {
    begin = text.find('\n', begin);
    FUZZ_CHECK(begin != std::string::npos);
    ++begin;
  }
  const std::size_t end = std::min(text.find('\n', begin), text.size());
  FUZZ_CHECK(column <= end - begin + 1);
}

// The document, or nullopt when the text is no JSON (after checking the error).
inline std::optional<nlohmann::json> parse_text(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    return config::detail::parse_json_text(text, kSource);
  } catch (const config::InputError& e) {
    FUZZ_CHECK(e.file() == kSource);
    if (std::string_view(e.what()).find(": duplicate key: ") != std::string_view::npos) {
      FUZZ_CHECK(std::string_view(e.what()).starts_with("fuzz.json: "));  // names the key
      return std::nullopt;
    }
    FUZZ_CHECK(e.key().empty());
    FUZZ_CHECK(std::string_view(e.what()).starts_with("fuzz.json: invalid JSON"));
    check_location(text, e.what());
  } catch (const std::exception&) {
    FUZZ_CHECK(!"parse_json_text threw something else than an InputError");
  }
  return std::nullopt;
}

// The key an InputError names lies under one of the document's own top-level keys (it may name
// a missing required key below it), or is one of the loader's required top-level keys; it is
// empty only when the document is not an object.
inline bool names_a_key_of(const std::string& key, const nlohmann::json& doc,
                           std::initializer_list<std::string_view> required = {}) {
  if (!doc.is_object()) return key.empty();
  if (std::find(required.begin(), required.end(), key) != required.end()) return true;
  for (const auto& [top, value] : doc.items()) {
    if (key == top) return true;
    if (key.size() > top.size() && key.starts_with(top) &&
        (key[top.size()] == '.' || key[top.size()] == '['))
      return true;
  }
  return false;
}

// Every InputError from a loader, once the JSON itself parsed.
inline void check_input_error(const config::InputError& e, const nlohmann::json& doc,
                              std::initializer_list<std::string_view> required = {}) {
  FUZZ_CHECK(e.file() == kSource);
  const std::string_view what = e.what();
  FUZZ_CHECK(what.starts_with(std::string(kSource) + ": "));
  if (!e.key().empty()) FUZZ_CHECK(what.starts_with(std::string(kSource) + ": " + e.key() + ": "));
  // The document held valid UTF-8 (the parser checks); so must the message, for a terminal.
  FUZZ_CHECK(valid_utf8(what));
  FUZZ_CHECK(names_a_key_of(e.key(), doc, required));
}

}  // namespace coverd::fuzz
