#pragma once
// The control socket's wire format (PRODUCT.md, "Control socket"): newline-delimited JSON-RPC
// 2.0, one object a line of at most 64 KiB. A pure codec: turns a line into a request or the
// error to answer, and builds the lines the daemon sends. No I/O; thread-safe (no state).

#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

namespace coverd::daemon::rpc {

inline constexpr std::size_t kMaxLineBytes = 64 * 1024;  // the newline not counted
inline constexpr int kMaxDepth = 32;                     // nesting of arrays and objects
inline constexpr int kProtoMajor = 1;
// Minor 1: the error event, the graph and dashboard methods, status keys arena, robot, map, http.
// Minor 2: runs in pages that fit a line (param before; result keys more, next_before).
// Minor 3: a map that fits a line (result key shrink).
inline constexpr int kProtoMinor = 3;

// The JSON-RPC codes of PRODUCT.md.
enum class Code : int {
  parse_error = -32700,
  invalid_request = -32600,  // also a line over the limit
  method_not_found = -32601,
  invalid_params = -32602,
  internal_error = -32603,
  run_active = -32001,
  no_run = -32002,
  not_allowed = -32003,
  device_unavailable = -32004,
};

// error.data.class: a machine-readable name; message: for people.
struct Error {
  Code code = Code::internal_error;
  std::string cls;
  std::string message;
};

Error make_error(Code code, std::string message);  // class: the code's default name
Error make_error(Code code, std::string cls, std::string message);

struct Request {
  nlohmann::json id;          // null, a string or a number; meaningless for a notification
  bool notification = false;  // no "id": nothing is answered
  std::string method;
  nlohmann::json params = nlohmann::json::object();  // absent params read as {}
};

struct Parsed {
  std::optional<Request> request;
  std::optional<Error> error;  // when the line is no valid request
  nlohmann::json id;           // the request's id as far as it could be read, for the error
  // A well-formed notification whose params are wrong: JSON-RPC answers no notification, so
  // the error is not sent either.
  bool notification = false;
};

// One line without its newline (a trailing CR is ignored).
Parsed parse_request(std::string_view line);

// Lines to send, each ending in '\n'. Invalid UTF-8 in strings is replaced, never thrown on.
std::string result_line(const nlohmann::json& id, const nlohmann::json& result);
std::string error_line(const nlohmann::json& id, const Error& error);
std::string notification_line(std::string_view method, const nlohmann::json& params);
std::string dump(const nlohmann::json& value);

}  // namespace coverd::daemon::rpc
