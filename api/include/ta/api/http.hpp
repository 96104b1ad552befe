#pragma once
// Transport-free HTTP messages: the server turns bytes into a Request, the
// api turns a Request into a Response. Nothing here knows about sockets.

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ta/core/result.hpp"

namespace ta::api {

struct Request {
  std::string method;  // "GET", "PUT", ...
  std::string target;  // path and query, as sent: "/v1/submaps?bbox=0,0,1,1"
  std::vector<std::pair<std::string, std::string>> headers;  // names lower-case
  std::string body;

  // The first header of that (lower-case) name, or empty.
  std::string_view header(std::string_view name) const;
};

struct Response;

// An answer that is not ready yet (a long poll, e.g. waiting for a scan to
// be meshed). The transport calls poll(false) again every `interval`, off
// its I/O threads, until it returns a response, and poll(true) once
// `deadline` has passed, which must answer.
struct Deferred {
  std::function<std::optional<Response>(bool last)> poll;
  std::chrono::steady_clock::time_point deadline;
  std::chrono::milliseconds interval{100};
};

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::vector<std::pair<std::string, std::string>> headers;  // extra headers
  std::string body;
  // When set, the rest is ignored: the answer comes from polling this.
  std::shared_ptr<Deferred> deferred;
  // The pattern of the route that answered ("/v1/submaps/{}"), empty when
  // none matched; static storage. For metrics and logs.
  std::string_view route;
  // The request carried a valid token whose role the route takes (its
  // caller is known, whatever the handler answered). The transport trusts
  // such a connection with more than an anonymous one
  // (server/connection_slots.hpp).
  bool authenticated = false;
};

// Blocks (sleeping between polls) until a deferred response is ready; any
// other response is returned as it is. For callers without an event loop.
Response settle(Response response);

// An RFC 9457 application/problem+json response. `field` (when not empty)
// names the offending input, e.g. "bbox" or "pose.q".
Response problem(int status, std::string_view title, std::string_view detail,
                 std::string_view field = {});

// The HTTP status for an error code (one table for the whole api).
int httpStatusFor(ErrorCode code);

// problem() for an Error, with its status from httpStatusFor.
Response problemFor(const Error& error);

}  // namespace ta::api
