#include <nlohmann/json.hpp>

#include "ta/api/http.hpp"
#include "ta/api/service.hpp"

namespace ta::api {
namespace {

using nlohmann::json;

std::string_view pathOf(std::string_view target) {
  const auto q = target.find('?');
  return q == std::string_view::npos ? target : target.substr(0, q);
}

Response jsonResponse(int status, const json& body) {
  Response r;
  r.status = status;
  r.body = body.dump(-1, ' ', false, json::error_handler_t::replace);
  return r;
}

}  // namespace

std::string_view Request::header(std::string_view name) const {
  for (const auto& [k, v] : headers) {
    if (k == name) return v;
  }
  return {};
}

int httpStatusFor(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalid: return 400;
    case ErrorCode::kUnauthorized: return 401;
    case ErrorCode::kForbidden: return 403;
    case ErrorCode::kNotFound: return 404;
    case ErrorCode::kConflict: return 409;
    case ErrorCode::kPrecondition: return 412;
    case ErrorCode::kTooLarge: return 413;
    case ErrorCode::kUnsupported: return 415;
    case ErrorCode::kBusy: return 503;
    case ErrorCode::kCorrupt:
    case ErrorCode::kIo:
    case ErrorCode::kInternal: return 500;
  }
  return 500;
}

Response problem(int status, std::string_view title, std::string_view detail,
                 std::string_view field) {
  json body = {{"type", "about:blank"}, {"title", title}, {"status", status}, {"detail", detail}};
  if (!field.empty()) body["field"] = field;
  Response r = jsonResponse(status, body);
  r.content_type = "application/problem+json";
  return r;
}

Response problemFor(const Error& error) {
  return problem(httpStatusFor(error.code), errorCodeName(error.code), error.detail, error.where);
}

Service::Service(ServiceInfo info) : info_(std::move(info)) {}

Response Service::handle(const Request& request) const {
  const std::string_view path = pathOf(request.target);
  if (path == "/healthz") {
    if (request.method != "GET" && request.method != "HEAD") {
      Response r = problem(405, "method_not_allowed", "/healthz answers GET only");
      r.headers.emplace_back("Allow", "GET, HEAD");
      return r;
    }
    return jsonResponse(200, {{"status", "ok"}, {"version", info_.version}});
  }
  return problem(404, "not_found", "no route for " + std::string(path.substr(0, 200)));
}

}  // namespace ta::api
