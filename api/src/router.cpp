// The dispatcher: one table of routes, problem+json for every error, and the
// error code -> HTTP status table.

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <exception>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "auth.hpp"
#include "handlers.hpp"
#include "json.hpp"
#include "submap_json_cache.hpp"
#include "ta/api/http.hpp"
#include "ta/api/service.hpp"
#include "ta/storage/change_feed.hpp"
#include "tile_cache.hpp"

namespace ta::api {
namespace {

struct MethodHandler {
  std::string_view method;  // HEAD is answered wherever GET is
  Handler handler = nullptr;
  Access access = Access::kRead;
};

// "{}" in a pattern matches one non-empty path segment, passed to the
// handler (percent-decoded) in Call::captures.
struct Route {
  std::string_view pattern;
  std::array<MethodHandler, 3> methods;
};

constexpr std::array kRoutes = {
    Route{"/healthz", {{{"GET", getHealth, Access::kPublic}}}},
    Route{"/v1/atlas", {{{"GET", getAtlas}}}},
    Route{"/v1/submaps", {{{"GET", listSubmaps}}}},
    Route{"/v1/submaps/{}", {{{"GET", getSubmap}, {"DELETE", deleteSubmap, Access::kAdmin}}}},
    Route{"/v1/submaps/{}/mesh", {{{"GET", getSubmapMesh}}}},
    Route{"/v1/submaps/{}/pose", {{{"PATCH", patchSubmapPose, Access::kAdmin}}}},
    Route{"/v1/scans", {{{"GET", listScans, Access::kReadOwn}}}},
    Route{"/v1/scans/{}", {{{"GET", getScan, Access::kReadOwn}, {"PUT", putScan, Access::kRover}}}},
    Route{"/v1/scans/{}/remesh", {{{"POST", postScanRemesh, Access::kAdmin}}}},
    Route{"/v1/elevation", {{{"GET", getElevation}, {"POST", postElevation}}}},
    Route{"/v1/classification", {{{"GET", getClassification}}}},
    Route{"/v1/costmap", {{{"GET", getCostmap}}}},
    Route{"/v1/route", {{{"GET", getRoute}}}},
    Route{"/v1/route/check", {{{"POST", postRouteCheck}}}},
    Route{"/v1/profiles", {{{"GET", listProfiles}}}},
    Route{"/v1/profiles/{}",
          {{{"GET", getProfile},
            {"PUT", putProfile, Access::kAdmin},
            {"DELETE", deleteProfile, Access::kAdmin}}}},
    Route{"/v1/dem", {{{"GET", getDem}, {"PUT", putDem, Access::kAdmin}}}},
    Route{"/v1/site", {{{"GET", getSite}, {"PUT", putSite, Access::kAdmin}}}},
    Route{"/v1/region/mesh", {{{"GET", getRegionMesh}}}},
    Route{"/v1/region/dem", {{{"GET", getRegionDem}}}},
    Route{"/v1/tiles/tileset.json", {{{"GET", getTileset}}}},
    Route{"/v1/tiles/{}/{}/{}/{}", {{{"GET", getTile}}}},
    Route{"/v1/graph", {{{"GET", getGraph}, {"POST", postGraphEdge, Access::kAdmin}}}},
    Route{"/v1/graph/{}", {{{"DELETE", deleteGraphEdge, Access::kAdmin}}}},
    Route{"/metrics", {{{"GET", getMetrics, Access::kPublic}}}},
    Route{"/v1/ogc", {{{"GET", getOgcLanding}}}},
    Route{"/v1/ogc/conformance", {{{"GET", getOgcConformance}}}},
    Route{"/v1/ogc/collections", {{{"GET", getOgcCollections}}}},
    Route{"/v1/ogc/collections/{}", {{{"GET", getOgcCollection}}}},
    Route{"/v1/ogc/collections/{}/items", {{{"GET", getOgcItems}}}},
    Route{"/v1/ogc/collections/{}/items/{}", {{{"GET", getOgcItem}}}},
    Route{"/openapi.json", {{{"GET", getOpenApi, Access::kPublic}}}},
    Route{"/", {{{"GET", getViewerIndex, Access::kPublic}}}},
    Route{"/assets/{}", {{{"GET", getViewerAsset, Access::kPublic}}}},
};

const char* accessName(Access access) {
  switch (access) {
    case Access::kPublic:
      return "public";
    case Access::kRead:
      return "read";
    case Access::kReadOwn:
      return "read-own";
    case Access::kRover:
      return "rover";
    case Access::kAdmin:
      return "admin";
  }
  return "admin";  // not reached; were it, the strictest name is the safe one
}

std::vector<std::string_view> segments(std::string_view path) {
  std::vector<std::string_view> out;
  if (path.empty() || path.front() != '/') return out;
  std::size_t start = 1;
  while (true) {
    const auto slash = path.find('/', start);
    out.push_back(path.substr(
        start, slash == std::string_view::npos ? std::string_view::npos : slash - start));
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  return out;
}

// The raw captured segments, or nullopt when `path` does not match.
std::optional<std::vector<std::string_view>> match(std::string_view pattern,
                                                   const std::vector<std::string_view>& path) {
  const auto want = segments(pattern);
  if (want.size() != path.size()) return std::nullopt;
  std::vector<std::string_view> captures;
  for (std::size_t i = 0; i < want.size(); ++i) {
    if (want[i] == "{}") {
      if (path[i].empty()) return std::nullopt;
      captures.push_back(path[i]);
    } else if (want[i] != path[i]) {
      return std::nullopt;
    }
  }
  return captures;
}

std::string allowOf(const Route& route) {
  std::string allow;
  for (const auto& m : route.methods) {
    if (m.handler == nullptr) continue;
    if (!allow.empty()) allow += ", ";
    allow += m.method;
    if (m.method == "GET") allow += ", HEAD";
  }
  return allow;
}

// A request matched to its route method and its caller, as far as the
// header alone tells: what dispatch and admit share.
struct Resolved {
  const MethodHandler* chosen = nullptr;
  std::vector<std::string_view> captures;  // raw, not yet percent-decoded
  std::optional<Caller> caller;
  std::string_view query;
};

// The route method and caller of a request, or the answer that refuses it
// (400 for a credential in the target, 404, 405, 401, 403): every check that
// reads no body, in the order service.hpp documents.
std::variant<Resolved, Response> resolve(const ServiceOptions& options, storage::Atlas& atlas,
                                         const Request& request, std::string_view& route_pattern) {
  const std::string_view target = request.target;
  // First of all, before a route or a parameter reads the target: a token
  // there must not be looked up, echoed in an error, or accepted.
  if (auto refused = refuseCredentialsInTarget(target); !refused.ok())
    return problemFor(refused.error());
  const auto q = target.find('?');
  const std::string_view path = target.substr(0, q);
  const std::string_view query =
      q == std::string_view::npos ? std::string_view{} : target.substr(q + 1);
  const auto path_segments = segments(path);

  for (const auto& route : kRoutes) {
    auto captures = match(route.pattern, path_segments);
    if (!captures) continue;
    route_pattern = route.pattern;
    const std::string_view method =
        request.method == "HEAD" ? "GET" : std::string_view(request.method);
    const MethodHandler* chosen = nullptr;
    for (const auto& m : route.methods) {
      if (m.handler != nullptr && m.method == method) chosen = &m;
    }
    if (chosen == nullptr) {
      const std::string allow = allowOf(route);
      Response r = problem(
          405, "method_not_allowed",
          std::string(route.pattern) + " answers " + allow + ", not " + quoteInput(request.method));
      r.headers.emplace_back("Allow", allow);
      return r;
    }
    // Who calls comes before what they ask: a caller without the right
    // token learns nothing from a validation error.
    auto caller = authorize(request, chosen->access, atlas, options);
    if (!caller.ok()) return problemFor(caller.error());
    return Resolved{chosen, std::move(*captures), std::move(caller).value(), query};
  }
  return problem(404, "not_found", "no route for " + quoteInput(path));
}

}  // namespace

std::vector<RouteInfo> routeTable() {
  std::vector<RouteInfo> out;
  for (const auto& route : kRoutes) {
    for (const auto& m : route.methods) {
      if (m.handler == nullptr) continue;
      out.push_back({.pattern = std::string(route.pattern),
                     .method = std::string(m.method),
                     .access = accessName(m.access)});
    }
  }
  return out;
}

std::string_view Request::header(std::string_view name) const {
  for (const auto& [k, v] : headers) {
    if (k == name) return v;
  }
  return {};
}

int httpStatusFor(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalid:
      return 400;
    case ErrorCode::kUnauthorized:
      return 401;
    case ErrorCode::kForbidden:
      return 403;
    case ErrorCode::kNotFound:
      return 404;
    case ErrorCode::kConflict:
      return 409;
    case ErrorCode::kPrecondition:
      return 412;
    case ErrorCode::kTooLarge:
      return 413;
    case ErrorCode::kUnsupported:
      return 415;
    case ErrorCode::kUnprocessable:
      return 422;
    // The atlas cannot take it now: locked, its disk full, its I/O failing.
    // Nothing was changed (each write is one transaction), and it may well
    // succeed later, so 503 with Retry-After rather than a 500 that reads
    // as a bug of ours.
    case ErrorCode::kBusy:
    case ErrorCode::kIo:
      return 503;
    case ErrorCode::kCorrupt:
    case ErrorCode::kInternal:
      return 500;
  }
  return 500;
}

Response problem(int status, std::string_view title, std::string_view detail,
                 std::string_view field) {
  Json body = {{"type", "about:blank"}, {"title", title}, {"status", status}, {"detail", detail}};
  if (!field.empty()) body["field"] = field;
  Response r = jsonResponse(status, body);
  r.content_type = "application/problem+json";
  return r;
}

Response problemFor(const Error& error) {
  Response r =
      problem(httpStatusFor(error.code), errorCodeName(error.code), error.detail, error.where);
  // RFC 9110 section 15.5.2: a 401 names the scheme that would succeed. No
  // error="invalid_token" (RFC 6750): a missing and a bad token answer alike.
  if (error.code == ErrorCode::kUnauthorized)
    r.headers.emplace_back("WWW-Authenticate", kWwwAuthenticate);
  if (r.status == 503) r.headers.emplace_back("Retry-After", std::to_string(kStorageRetryAfterS));
  return r;
}

Response settle(Response response) {
  while (response.deferred) {
    const auto deferred = std::move(response.deferred);
    const bool last = std::chrono::steady_clock::now() >= deferred->deadline;
    if (auto ready = deferred->poll(last)) {
      response = std::move(*ready);
    } else if (last) {
      return problem(500, "internal", "a deferred answer did not answer at its deadline");
    } else {
      // No sleep past the deadline: the last poll answers then.
      std::this_thread::sleep_for(std::min<std::chrono::steady_clock::duration>(
          deferred->interval, deferred->deadline - std::chrono::steady_clock::now()));
      response.deferred = deferred;
    }
  }
  if (const auto stream = std::move(response.stream)) {
    for (std::string piece; stream->next(piece);) response.body += piece;
  }
  return response;
}

Service::Service(ServiceInfo info, storage::Atlas& atlas, ServiceOptions options)
    : info_(std::move(info)),
      options_(options),
      atlas_(&atlas),
      submap_json_(std::make_shared<SubmapJsonCache>()),
      tiles_(std::make_shared<TileCache>()) {}

void Service::changed(std::string_view notice) const {
  if (options_.metrics) options_.metrics->countNotice();
  // Memory, not correctness: every entry is keyed by what the database
  // holds, so a changed record's entry would never be asked for again; the
  // notice frees it now rather than when newer ones push it out.
  if (notice == storage::kAnyChange) {
    submap_json_->clear();
    tiles_->clear();
    return;
  }
  if (notice.rfind("submaps:", 0) == 0) {
    std::int64_t id = 0;
    const auto digits = notice.substr(8);
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), id);
    if (ec == std::errc() && end == digits.data() + digits.size()) {
      submap_json_->drop(SubmapId{id});
    }
  }
  // A tile and the tree are made of many submaps and the site: any change
  // to them retires the tree; tiles of other submaps keep their bytes.
  if (notice.rfind("submaps", 0) == 0 || notice == "site" || notice == "submap_levels" ||
      notice == "submap_meshes") {
    tiles_->dropTree();
  }
}

Response Service::dispatch(const Request& request, std::string_view& route_pattern,
                           bool& authenticated) const {
  auto resolved = resolve(options_, *atlas_, request, route_pattern);
  if (auto* refusal = std::get_if<Response>(&resolved)) return std::move(*refusal);
  auto& r = std::get<Resolved>(resolved);
  authenticated = r.caller.has_value();
  auto params = QueryParams::parse(r.query);
  if (!params.ok()) return problemFor(params.error());
  Call call{info_,
            *atlas_,
            request,
            *params,
            {},
            std::move(r.caller),
            options_.ingest,
            options_.metrics,
            options_.web_root,
            &options_.crop,
            submap_json_.get(),
            tiles_.get(),
            options_.tile_max_triangles,
            options_.long_poll_interval};
  for (const auto raw : r.captures) {
    auto decoded = percentDecode(raw, "path");
    if (!decoded.ok()) return problemFor(decoded.error());
    call.captures.push_back(std::move(decoded).value());
  }
  auto response = r.chosen->handler(call);
  if (!response.ok()) return problemFor(response.error());
  return std::move(response).value();
}

Response Service::handle(const Request& request) const {
  // Nothing thrown (an allocation failure, a library bug) may cross into the
  // transport: it becomes a 500 like any other internal error.
  std::string_view route;
  bool authenticated = false;
  Response response;
  try {
    response = dispatch(request, route, authenticated);
  } catch (const std::exception& e) {
    response = problem(500, "internal", std::string("unexpected error: ") + e.what());
  }
  response.route = route;
  response.authenticated = authenticated;
  return response;
}

Admission Service::admit(const Request& header) const {
  Admission admission;
  std::string_view route;
  try {
    auto resolved = resolve(options_, *atlas_, header, route);
    if (auto* refusal = std::get_if<Response>(&resolved)) {
      admission.refusal = std::move(*refusal);
    } else {
      admission.authenticated = std::get<Resolved>(resolved).caller.has_value();
    }
  } catch (const std::exception& e) {
    admission.refusal = problem(500, "internal", std::string("unexpected error: ") + e.what());
  }
  if (admission.refusal) admission.refusal->route = route;
  return admission;
}

}  // namespace ta::api
