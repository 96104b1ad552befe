#pragma once
// Atlas records as JSON. Keys are the C++ field names of records.hpp and
// statistics.hpp; times come twice, as RFC 3339 text (`captured_at`) and as
// integer milliseconds since the Unix epoch (`captured_at_ms`); scan ids are
// UUID text, submap ids integers; optional values are null when absent.
// Positions and boxes are in the site frame W unless the key says otherwise.
//
//   pose:  {"t": [x, y, z], "q": [w, x, y, z], "covariance": [36 numbers,
//           row-major] | absent}                      (as in the sidecar)
//   box:   {"min": [x, y, z], "max": [x, y, z]}       (W, metres)

#include <cstddef>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "ta/api/http.hpp"
#include "ta/core/bounds.hpp"
#include "ta/core/pose.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/records.hpp"

namespace ta::api {

using Json = nlohmann::ordered_json;

// A JSON response (invalid UTF-8 in strings is replaced, never thrown on).
Response jsonResponse(int status, const Json& body);

Json poseJson(const Pose& pose);
// null for an empty box.
Json boxJson(const storage::Box3& box);
Json statisticsJson(const meshing::ScanStatistics& statistics);
Json submapJson(const storage::SubmapRecord& submap);
// One level of detail (storage::SubmapLevel): max_error_m, point_error_m,
// surface_error_m (null while unknown), measured_error_m (the guaranteed
// two-sided error), vertices, triangles, mesh_bytes, position_bits,
// quantization_error_m, coarse.
Json levelJson(const storage::SubmapLevel& level);
// submapJson with "levels": its levels of detail, finest first (what
// GET /v1/submaps/{id} answers, and a pose edit).
Result<Json> submapWithLevelsJson(storage::Atlas& atlas, const storage::SubmapRecord& submap);
// The headers that say which level of detail a mesh answer served:
// X-Level-Max-Error-M (its promise) and X-Level-Error-M (its guaranteed
// two-sided error), metres; for a region, the largest over its submaps.
void addLevelHeaders(Response& r, double level_max_error_m, double level_error_m);
Json scanJson(const storage::ScanRecord& scan);
Json graphEdgeJson(const storage::GraphEdge& edge);
Json demInfoJson(const storage::DemInfo& dem);
Json summaryJson(const storage::AtlasSummary& summary);
// {x, y, z_m | null, source, submap_id | null}
Json elevationJson(double x_m, double y_m, const storage::Elevation& elevation);

// A submap's entity tag, "\"<id>-<version>\"" (quotes included).
std::string etagOf(const storage::SubmapRecord& submap);

// ---- JSON bodies from outside ----------------------------------------------

// The media type of a Content-Type value, lower-case, without parameters.
std::string mediaTypeOf(std::string_view content_type);

// "a.b" from "a" and "b"; just "b" when `parent` is empty.
std::string fieldPath(const std::string& parent, std::string_view key);

// The body of `request` as JSON. Errors: kUnsupported ("content-type") unless
// the media type is application/json; kTooLarge ("body") past max_bytes;
// kInvalid ("body") past kMaxJsonDepth levels (json_limits.hpp: nlohmann-json
// has no limit of its own) or when it is not JSON — naming the field being
// read when the parser failed inside one ("t[2]" for a number past double's
// range such as 1e400).
Result<Json> parseJsonBody(const Request& request, std::size_t max_bytes);

// kInvalid naming the first key of `object` not in `keys` (under `parent`).
// Precondition: object.is_object().
Status allowOnlyKeys(const Json& object, std::initializer_list<std::string_view> keys,
                     const std::string& parent);

// A pose in the shape poseJson writes: {"t": [x, y, z], "q": [w, x, y, z],
// "covariance": [36 numbers, row-major] | null | absent}; no other keys.
// `where` is the pose's own field path ("" for a whole body, "T_from_to" for
// an edge's); errors name the field under it ("q", "T_from_to.t[1]"):
// not an object, a missing or unknown key, a wrong type or array size, a
// non-finite number, then the bounds of ta/core/bounds.hpp for `kind`
// (checkPose: t within the site, |q| within 1e-3 of 1, a finite symmetric
// covariance). q is renormalised, so storage's 1e-6 check holds.
Result<Pose> poseFromJson(const Json& j, const std::string& where, PoseKind kind = PoseKind::kSite);

}  // namespace ta::api
