// The admin writes: re-localizing and deleting submaps, loading the coarse
// DEM, adding and removing graph edges. Every input is validated before the
// one storage call, and that call commits in one transaction or not at all,
// so any error leaves the atlas as it was.

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "handlers.hpp"
#include "json.hpp"
#include "ta/formats/esri_grid.hpp"

namespace ta::api {
namespace {

// An edge or a pose is a few hundred bytes; a covariance written with every
// digit about 1 KB.
constexpr std::size_t kMaxAdminJsonBytes = std::size_t{64} << 10;
constexpr std::size_t kMaxDemSourceChars = 200;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// If-Match as RFC 9110 13.1.1 reads it for this submap: "*" (any current
// version), or the versions named by the strong tags "<id>-<version>" of this
// id in a list. Weak tags (W/"...") never match under If-Match's strong
// comparison, nor do other ids' tags or opaque tags: they are skipped.
struct IfMatch {
  bool any = false;
  std::vector<std::int64_t> versions;
};

Result<IfMatch> parseIfMatch(std::string_view header, SubmapId id) {
  IfMatch out;
  if (trim(header) == "*") {
    out.any = true;
    return out;
  }
  const std::string prefix = std::to_string(id.value) + "-";
  std::size_t start = 0;
  while (start <= header.size()) {
    auto comma = header.find(',', start);
    if (comma == std::string_view::npos) comma = header.size();
    std::string_view tag = trim(header.substr(start, comma - start));
    start = comma + 1;
    if (tag.empty()) continue;
    const bool weak = tag.substr(0, 2) == "W/";
    if (weak) tag.remove_prefix(2);
    if (tag.size() < 2 || tag.front() != '"' || tag.back() != '"' ||
        tag.substr(1, tag.size() - 2).find('"') != std::string_view::npos) {
      return Error::invalid("if-match",
                            "not a list of entity tags (\"" + std::to_string(id.value) +
                                "-<version>\", as the submap's ETag): " + quoteInput(header));
    }
    const std::string_view opaque = tag.substr(1, tag.size() - 2);
    if (weak || opaque.substr(0, prefix.size()) != prefix) continue;
    auto version = parseInteger(opaque.substr(prefix.size()), "if-match", 1,
                                std::numeric_limits<std::int64_t>::max());
    if (version.ok()) out.versions.push_back(*version);
  }
  return out;
}

// The version storage's conditional write must see, from If-Match (absent:
// unconditional). With several candidate tags the current version picks
// one; storage checks it again inside its transaction, so a write between
// the two is still refused.
Result<std::optional<std::int64_t>> ifVersionOf(const Call& call, SubmapId id) {
  const std::string_view header = call.request.header("if-match");
  if (trim(header).empty()) return std::optional<std::int64_t>();
  TA_ASSIGN_OR_RETURN(const IfMatch match, parseIfMatch(header, id));
  if (match.any) {
    // "*": any current version; a missing submap is storage's 404.
    return std::optional<std::int64_t>();
  }
  if (match.versions.size() == 1) return std::optional<std::int64_t>(match.versions.front());
  TA_ASSIGN_OR_RETURN(const auto current, call.atlas.submap(id));
  for (const auto v : match.versions) {
    if (v == current.version) return std::optional<std::int64_t>(v);
  }
  return Error::precondition("if-match", "submap " + std::to_string(id.value) + " is at " +
                                             etagOf(current) +
                                             ", which the If-Match list does not name");
}

// Storage names a stale version "version"; the client sent it as If-Match.
Error ifMatchNamed(Error e) {
  if (e.code == ErrorCode::kPrecondition) e.where = "if-match";
  return e;
}

Response noContent() {
  Response r;
  r.status = 204;
  return r;
}

Result<SubmapId> submapIdField(const Json& edge, const char* key) {
  const auto it = edge.find(key);
  if (it == edge.end()) return Error::invalid(key, "required: a submap id");
  if (!it->is_number_integer() || it->get<std::int64_t>() < 1) {
    return Error::invalid(key, "must be a positive integer submap id");
  }
  return SubmapId{it->get<std::int64_t>()};
}

Result<storage::GraphEdge> edgeFromJson(const Json& j) {
  if (!j.is_object())
    return Error::invalid("body", "must be an object {from, to, T_from_to, source}");
  TA_RETURN_IF_ERROR(allowOnlyKeys(j, {"from", "to", "T_from_to", "source"}, ""));
  storage::GraphEdge edge;
  TA_ASSIGN_OR_RETURN(edge.from, submapIdField(j, "from"));
  TA_ASSIGN_OR_RETURN(edge.to, submapIdField(j, "to"));
  if (edge.from == edge.to) return Error::invalid("to", "an edge joins two different submaps");
  const auto t = j.find("T_from_to");
  if (t == j.end()) return Error::invalid("T_from_to", "required: {t, q, covariance?}");
  TA_ASSIGN_OR_RETURN(edge.T_from_to, poseFromJson(*t, "T_from_to", PoseKind::kRelative));
  const auto source = j.find("source");
  if (source == j.end())
    return Error::invalid("source", "required: who measured it (icp, operator, ...)");
  if (!source->is_string()) return Error::invalid("source", "must be a string");
  edge.source = source->get<std::string>();
  if (edge.source.empty() || edge.source.size() > 64)
    return Error::invalid("source", "must be 1 to 64 characters");
  return edge;
}

}  // namespace

Result<Response> patchSubmapPose(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const SubmapId id, parseSubmapId(call.captures.at(0), "id"));
  // 428 is an HTTP notion (a request without its condition), not a failure
  // storage or tools can have, so it has no ErrorCode: the one problem a
  // handler builds itself.
  if (trim(call.request.header("if-match")).empty()) {
    return problem(
        428, "precondition_required",
        "a pose edit must say which version it replaces: send If-Match with the submap's ETag (\"" +
            std::to_string(id.value) + "-<version>\")",
        "if-match");
  }
  TA_ASSIGN_OR_RETURN(const Json body, parseJsonBody(call.request, kMaxAdminJsonBytes));
  TA_ASSIGN_OR_RETURN(const Pose pose, poseFromJson(body, ""));
  TA_ASSIGN_OR_RETURN(const auto if_version, ifVersionOf(call, id));
  auto updated = call.atlas.updateSubmapPose(id, pose, if_version);
  if (!updated.ok()) return ifMatchNamed(std::move(updated).takeError());
  TA_ASSIGN_OR_RETURN(Json j, submapWithLevelsJson(call.atlas, *updated));
  Response r = jsonResponse(200, std::move(j));
  r.headers.emplace_back("ETag", etagOf(*updated));
  return r;
}

Result<Response> deleteSubmap(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const SubmapId id, parseSubmapId(call.captures.at(0), "id"));
  TA_ASSIGN_OR_RETURN(const auto if_version, ifVersionOf(call, id));
  auto deleted = call.atlas.deleteSubmap(id, if_version);
  if (!deleted.ok()) return ifMatchNamed(std::move(deleted).takeError());
  return noContent();
}

Result<Response> putDem(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({"source"}));
  std::string source = "PUT /v1/dem";
  if (const auto* s = call.query.find("source")) {
    if (s->empty() || s->size() > kMaxDemSourceChars) {
      return Error::invalid("source",
                            "must be 1 to " + std::to_string(kMaxDemSourceChars) + " characters");
    }
    source = *s;
  }
  const std::string type = mediaTypeOf(call.request.header("content-type"));
  if (type != "text/plain") {
    return Error::unsupported("content-type",
                              "expected text/plain (an ESRI ASCII grid), got " +
                                  (type.empty() ? std::string("none") : quoteInput(type)));
  }
  // Errors name the grid's line ("dem: line 7"); the body size is bounded by
  // the transport, and the parser checks the header's counts against it.
  TA_ASSIGN_OR_RETURN(const auto grid, formats::parseEsriAscii(call.request.body));
  TA_RETURN_IF_ERROR(call.atlas.importDem(grid, source));
  TA_ASSIGN_OR_RETURN(const auto info, call.atlas.demInfo());
  if (!info) return Error::internal("dem", "the imported DEM is not there");
  return jsonResponse(200, demInfoJson(*info));
}

Result<Response> postGraphEdge(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const Json body, parseJsonBody(call.request, kMaxAdminJsonBytes));
  TA_ASSIGN_OR_RETURN(const auto edge, edgeFromJson(body));
  auto added = call.atlas.addGraphEdge(edge);
  if (!added.ok()) {
    // Storage names the edge's fields "edge.from" ...; the body's are "from".
    Error e = std::move(added).takeError();
    if (e.where.substr(0, 5) == "edge.") e.where.erase(0, 5);
    // An unknown submap in the body is a bad body, not a missing route.
    if (e.code == ErrorCode::kNotFound) e.code = ErrorCode::kInvalid;
    return e;
  }
  TA_ASSIGN_OR_RETURN(const auto edges, call.atlas.graphEdges(edge.from));
  for (const auto& e : edges) {
    if (e.id == *added) return jsonResponse(201, graphEdgeJson(e));
  }
  // Only a delete between the two calls gets here; the edge was added.
  Json j = {{"id", *added}};
  return jsonResponse(201, j);
}

Result<Response> deleteGraphEdge(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(
      const std::int64_t id,
      parseInteger(call.captures.at(0), "edge_id", 1, std::numeric_limits<std::int64_t>::max()));
  TA_RETURN_IF_ERROR(call.atlas.deleteGraphEdge(id));
  return noContent();
}

}  // namespace ta::api
