#include "daemon/service/json_rpc.hpp"

namespace coverd::daemon::rpc {
namespace {

using nlohmann::json;

const char* default_class(Code code) {
  switch (code) {
    case Code::parse_error:
      return "parse_error";
    case Code::invalid_request:
      return "invalid_request";
    case Code::method_not_found:
      return "method_not_found";
    case Code::invalid_params:
      return "invalid_params";
    case Code::internal_error:
      return "internal";
    case Code::run_active:
      return "run_active";
    case Code::no_run:
      return "no_run";
    case Code::not_allowed:
      return "not_allowed";
    case Code::device_unavailable:
      return "device_unavailable";
  }
  return "internal";
}

bool valid_id(const json& id) {
  return id.is_null() || id.is_string() || id.is_number();
}

}  // namespace

Error make_error(Code code, std::string message) {
  return {code, default_class(code), std::move(message)};
}

Error make_error(Code code, std::string cls, std::string message) {
  return {code, std::move(cls), std::move(message)};
}

Parsed parse_request(std::string_view line) {
  Parsed out;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.size() > kMaxLineBytes) {
    out.error = make_error(Code::invalid_request, "line_too_long",
                           "a request line may hold at most 65536 bytes");
    return out;
  }
  bool too_deep = false;
  json doc;
  try {
    doc = json::parse(
        line.begin(), line.end(),
        [&too_deep](int depth, json::parse_event_t, json&) {
          if (depth > kMaxDepth) too_deep = true;
          return !too_deep;
        },
        true);
  } catch (const json::exception& e) {
    out.error = make_error(Code::parse_error, std::string("not valid JSON: ") + e.what());
    return out;
  }
  if (too_deep) {
    out.error = make_error(Code::invalid_request, "too_deep",
                           "nested deeper than " + std::to_string(kMaxDepth) + " levels");
    return out;
  }
  if (!doc.is_object()) {
    out.error = make_error(Code::invalid_request, "a request must be a JSON object");
    return out;
  }
  const auto id = doc.find("id");
  if (id != doc.end() && valid_id(*id)) out.id = *id;
  const auto version = doc.find("jsonrpc");
  if (version == doc.end() || *version != "2.0") {
    out.error = make_error(Code::invalid_request, "\"jsonrpc\" must be \"2.0\"");
    return out;
  }
  if (id != doc.end() && !valid_id(*id)) {
    out.error = make_error(Code::invalid_request, "\"id\" must be a string, a number or null");
    return out;
  }
  const auto method = doc.find("method");
  if (method == doc.end() || !method->is_string()) {
    out.error = make_error(Code::invalid_request, "\"method\" must be a string");
    return out;
  }
  Request r;
  r.notification = id == doc.end();
  r.id = out.id;
  r.method = method->get<std::string>();
  if (const auto params = doc.find("params"); params != doc.end()) {
    if (!params->is_object() && !params->is_array()) {
      out.error = make_error(Code::invalid_request, "\"params\" must be an object or an array");
      return out;
    }
    if (params->is_array()) {
      out.error = make_error(Code::invalid_params, "params must be an object (named parameters)");
      out.notification = r.notification;
      return out;
    }
    r.params = std::move(*params);
  }
  out.request = std::move(r);
  return out;
}

std::string dump(const json& value) {
  return value.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string result_line(const json& id, const json& result) {
  return dump(json{{"jsonrpc", "2.0"}, {"id", id}, {"result", result}}) + '\n';
}

std::string error_line(const json& id, const Error& error) {
  return dump(json{{"jsonrpc", "2.0"},
                   {"id", id},
                   {"error",
                    {{"code", static_cast<int>(error.code)},
                     {"message", error.message},
                     {"data", {{"class", error.cls}}}}}}) +
         '\n';
}

std::string notification_line(std::string_view method, const json& params) {
  return dump(json{{"jsonrpc", "2.0"}, {"method", method}, {"params", params}}) + '\n';
}

}  // namespace coverd::daemon::rpc
