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

#include <nlohmann/json.hpp>

#include "ta/api/http.hpp"
#include "ta/storage/records.hpp"

namespace ta::api {

using Json = nlohmann::ordered_json;

// A JSON response (invalid UTF-8 in strings is replaced, never thrown on).
Response jsonResponse(int status, const Json& body);

Json poseJson(const Pose& pose);
// null for an empty box.
Json boxJson(const storage::Box3& box);
Json statisticsJson(const ScanStatistics& statistics);
Json submapJson(const storage::SubmapRecord& submap);
Json scanJson(const storage::ScanRecord& scan);
Json graphEdgeJson(const storage::GraphEdge& edge);
Json demInfoJson(const storage::DemInfo& dem);
Json summaryJson(const storage::AtlasSummary& summary);
// {x, y, z_m | null, source, submap_id | null}
Json elevationJson(double x_m, double y_m, const storage::Elevation& elevation);

}  // namespace ta::api
