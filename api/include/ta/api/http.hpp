#pragma once
// Transport-free HTTP messages: the server turns bytes into a Request, the
// api turns a Request into a Response. Nothing here knows about sockets.

#include <chrono>
#include <cstddef>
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
// `deadline` has passed, which must answer. A change notice that `topic`
// covers (storage/change_feed.hpp: "scans" covers "scans:12") makes it poll
// at once: the notice wakes, the poll's read of the database decides, and
// the interval is the fallback for writers whose notices are not heard.
struct Deferred {
  std::function<std::optional<Response>(bool last)> poll;
  std::chrono::steady_clock::time_point deadline;
  std::chrono::milliseconds interval{100};
  std::string topic;  // empty: no notice wakes it
};

// A body made while it is sent, for answers too big to hold whole (a region
// mesh as PLY or OBJ, a DEM as an ASCII grid): the transport asks for one
// piece at a time, off its I/O threads, and sends each as it comes (HTTP/1.1
// chunked), so what it holds of the body is a piece, not the answer.
struct BodyStream {
  // Replaces `piece` with the next bytes of the body, about kBodyPieceBytes
  // at most; false, with `piece` empty, once the body is complete. Called by
  // one thread at a time, never again after it returned false.
  std::function<bool(std::string& piece)> next;
};

// The size a BodyStream's pieces keep to (a row or line may pass it).
inline constexpr std::size_t kBodyPieceBytes = 64 << 10;

struct Response {
  int status = 200;
  std::string content_type = "application/json";
  std::vector<std::pair<std::string, std::string>> headers;  // extra headers
  std::string body;
  // When set, the body (then empty) is this stream's pieces.
  std::shared_ptr<BodyStream> stream;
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

// Blocks (sleeping between polls) until a deferred response is ready, and
// reads a streamed body whole into `body`; any other response is returned
// as it is. For callers without an event loop.
Response settle(Response response);

// An RFC 9457 application/problem+json response. `field` (when not empty)
// names the offending input, e.g. "bbox" or "pose.q".
Response problem(int status, std::string_view title, std::string_view detail,
                 std::string_view field = {});

// The HTTP status for an error code (one table for the whole api). Busy and
// I/O errors (the database locked, its disk full, its I/O failing) are 503:
// nothing was changed and a retry may succeed; corrupt and internal ones 500.
int httpStatusFor(ErrorCode code);

// Seconds a 503 from problemFor asks the client to wait: long enough for a
// lock to clear or an operator to free space, short enough that a rover's
// retry loop does not stall a push campaign.
inline constexpr int kStorageRetryAfterS = 5;

// problem() for an Error, with its status from httpStatusFor; a 503 carries
// Retry-After (kStorageRetryAfterS), a 401 WWW-Authenticate.
Response problemFor(const Error& error);

}  // namespace ta::api
