#pragma once
// The HTTP side of `atlas push`, on libcurl (the one home of curl.h): a
// scan's PUT /v1/scans/{id} as api/openapi.json has it (multipart/form-data,
// "meta" and "points", a bearer token, Expect: 100-continue so that a
// refusal of the token comes before the body is sent) and the long poll of
// GET /v1/scans/{id}?wait_ms=. https, and proxies as libcurl takes them: the
// usual environment variables (https_proxy, http_proxy, no_proxy, ...) unless
// a proxy is given.

#include <memory>
#include <optional>
#include <string>

#include "ta/core/ids.hpp"
#include "ta/core/result.hpp"

namespace ta::tools {

struct PushEndpoint {
  std::string url;    // the atlasd, "https://host:port" (a trailing '/' is dropped)
  std::string token;  // sent as "Authorization: Bearer <token>", never printed
  // The proxy for every request ("http://proxy:3128"); "" for none even
  // when the environment names one; nullopt: libcurl's environment variables.
  std::optional<std::string> proxy;
  std::string ca_file;          // a CA bundle to trust (a private CA); empty: the system's
  long connect_timeout_s = 15;  // per connection attempt
  // A transfer that moves less than a byte a second for this long is a cut
  // link, whatever TCP believes.
  long stall_timeout_s = 60;
};

// One request's outcome: the server's answer, or why there was none.
struct HttpAnswer {
  bool answered = false;      // false: a network error (refused, reset, cut mid-body, ...)
  std::string network_error;  // when !answered, libcurl's words
  long status = 0;
  std::string body;
  std::optional<double> retry_after_s;  // Retry-After, in seconds (either form)
};

class PushHttp {
 public:
  // Errors: kInvalid ("--url") for a URL that is not http:// or https://;
  // kInternal when libcurl cannot start.
  static Result<std::unique_ptr<PushHttp>> make(const PushEndpoint& endpoint);
  ~PushHttp();
  PushHttp(const PushHttp&) = delete;
  PushHttp& operator=(const PushHttp&) = delete;

  // PUT /v1/scans/{id} with the parts "meta" (application/json) and
  // "points" (`points_type`: text/plain for XYZ, else application/octet-stream).
  HttpAnswer putScan(const ScanId& id, const std::string& meta, const std::string& points,
                     const std::string& points_type, const std::string& points_name);

  // GET /v1/scans/{id}?wait_ms= (a long poll up to wait_ms, 0..60000).
  HttpAnswer getScan(const ScanId& id, long wait_ms);

  // Makes the request in progress (and every later one) give up at once:
  // for a signal handler (sets a flag only).
  static void abortTransfers();
  static bool aborted();

 private:
  struct Impl;
  explicit PushHttp(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ta::tools
