// Fuzz body for the control socket's request parser (daemon/service/json_rpc.hpp). The input is
// one line as the ControlServer hands it over (its newline already cut off). parse_request must
// give exactly one of a request and an error; which one, and which code, is predicted by an
// independent reference built on a plain parse of the same bytes and a depth scan of its own.
// Every answer the daemon would send for it must be one valid JSON line.

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "daemon/service/json_rpc.hpp"
#include "fuzz_bodies.hpp"
#include "fuzz_check.hpp"

namespace {

using nlohmann::json;
namespace rpc = coverd::daemon::rpc;
using rpc::Code;

// Greatest number of containers around any value or key of a valid JSON text (a container
// counts the ones around it, not itself): what the parser's depth limit applies to.
int deepest_value(std::string_view text) {
  int open = 0;
  int deepest = 0;
  bool in_string = false;
  bool escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    switch (c) {
      case ' ':
      case '\t':
      case '\n':
      case '\r':
      case ',':
      case ':':
        continue;
      case ']':
      case '}':
        --open;
        continue;
      default:
        break;
    }
    // A value or a key starts here; inside a number or a literal this repeats harmlessly.
    deepest = std::max(deepest, open);
    if (c == '"') in_string = true;
    if (c == '[' || c == '{') ++open;
  }
  return deepest;
}

// What parse_request must answer for `line` (already without its CR): nullopt for a request.
std::optional<Code> expected_error(std::string_view line, json& doc) {
  if (line.size() > rpc::kMaxLineBytes) return Code::invalid_request;
  if (!json::accept(line.begin(), line.end())) return Code::parse_error;
  if (deepest_value(line) > rpc::kMaxDepth) return Code::invalid_request;
  doc = json::parse(line.begin(), line.end());
  if (!doc.is_object()) return Code::invalid_request;
  const auto version = doc.find("jsonrpc");
  if (version == doc.end() || !version->is_string() || *version != "2.0")
    return Code::invalid_request;
  const auto id = doc.find("id");
  if (id != doc.end() && !id->is_null() && !id->is_string() && !id->is_number())
    return Code::invalid_request;
  const auto method = doc.find("method");
  if (method == doc.end() || !method->is_string()) return Code::invalid_request;
  const auto params = doc.find("params");
  if (params != doc.end() && !params->is_object()) {
    return params->is_array() ? Code::invalid_params : Code::invalid_request;
  }
  return std::nullopt;
}

// One line, valid UTF-8, the JSON-RPC 2.0 envelope, with the given id.
json check_sent_line(const std::string& line, const json& id) {
  FUZZ_CHECK(!line.empty() && line.back() == '\n');
  FUZZ_CHECK(line.find('\n') == line.size() - 1);
  FUZZ_CHECK(coverd::fuzz::valid_utf8(line));
  const json sent = json::parse(line);
  FUZZ_CHECK(sent.is_object() && sent.at("jsonrpc") == "2.0");
  FUZZ_CHECK(sent.at("id") == id);
  return sent;
}

void check_error(const rpc::Parsed& parsed, Code expected, std::string_view line, const json& doc) {
  FUZZ_CHECK(!parsed.request);
  FUZZ_CHECK(parsed.error);
  const rpc::Error& e = *parsed.error;
  FUZZ_CHECK(e.code == expected);
  FUZZ_CHECK(!e.cls.empty() && !e.message.empty());
  if (line.size() > rpc::kMaxLineBytes) FUZZ_CHECK(e.cls == "line_too_long");
  // The id answered with is null, a string or a number: never an object, array or boolean.
  FUZZ_CHECK(parsed.id.is_null() || parsed.id.is_string() || parsed.id.is_number());
  // A readable id is answered with, whatever else is wrong with the request.
  if (doc.is_object() && doc.contains("id")) {
    const json& id = doc.at("id");
    if (id.is_string() || id.is_number()) FUZZ_CHECK(parsed.id == id);
  }
  const json sent = check_sent_line(rpc::error_line(parsed.id, e), parsed.id);
  FUZZ_CHECK(sent.at("error").at("code") == static_cast<int>(expected));
  FUZZ_CHECK(sent.at("error").at("data").at("class") == e.cls);
}

void check_request(const rpc::Parsed& parsed, const json& doc) {
  FUZZ_CHECK(!parsed.error);
  FUZZ_CHECK(parsed.request);
  const rpc::Request& r = *parsed.request;
  FUZZ_CHECK(r.notification == !doc.contains("id"));
  if (!r.notification) FUZZ_CHECK(r.id == doc.at("id"));
  FUZZ_CHECK(r.method == doc.at("method").get<std::string>());
  FUZZ_CHECK(r.params.is_object());
  FUZZ_CHECK(r.params == doc.value("params", json::object()));
  check_sent_line(rpc::result_line(r.id, r.params), r.id);
  check_sent_line(rpc::error_line(r.id, rpc::make_error(Code::method_not_found, r.method)), r.id);
}

}  // namespace

int coverd_fuzz_jsonrpc(const std::uint8_t* data, std::size_t size) {
  if (size > rpc::kMaxLineBytes + 16) return 0;  // longer lines are cut before any parsing
  const std::string_view raw(reinterpret_cast<const char*>(data), size);
  std::string_view line = raw;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);

  const rpc::Parsed parsed = rpc::parse_request(raw);
  json doc;
  if (const auto code = expected_error(line, doc)) {
    check_error(parsed, *code, line, doc);
  } else {
    check_request(parsed, doc);
  }
  return 0;
}
