// Terrain height at site-frame points: one from the query string, or a batch
// (a path) from a JSON body.

#include <cctype>
#include <cmath>

#include "handlers.hpp"
#include "json.hpp"

namespace ta::api {
namespace {

// Larger than any honest body of kMaxElevationPoints pairs, even pretty-printed.
constexpr std::size_t kMaxElevationBodyBytes = std::size_t{4} << 20;

Result<double> requiredNumber(const QueryParams& q, const char* name) {
  const std::string* text = q.find(name);
  if (text == nullptr) return Error::invalid(name, "required (site frame W, metres)");
  return parseFiniteNumber(*text, name);
}

struct PointXy {
  double x_m = 0, y_m = 0;
};

Result<std::vector<PointXy>> parsePoints(const Request& request) {
  TA_ASSIGN_OR_RETURN(const Json doc, parseJsonBody(request, kMaxElevationBodyBytes));
  if (!doc.is_object())
    return Error::invalid("body", "must be an object {\"points\": [[x, y], ...]}");
  TA_RETURN_IF_ERROR(allowOnlyKeys(doc, {"points"}, ""));
  const auto points = doc.find("points");
  if (points == doc.end()) return Error::invalid("points", "required: [[x, y], ...]");
  if (!points->is_array()) return Error::invalid("points", "must be an array of [x, y] pairs");
  if (points->size() > kMaxElevationPoints) {
    return Error::invalid("points", "at most " + std::to_string(kMaxElevationPoints) +
                                        " points, got " + std::to_string(points->size()));
  }
  std::vector<PointXy> out;
  out.reserve(points->size());
  for (std::size_t i = 0; i < points->size(); ++i) {
    const auto& p = (*points)[i];
    const std::string where = "points[" + std::to_string(i) + "]";
    if (!p.is_array() || p.size() != 2) return Error::invalid(where, "must be [x, y]");
    for (std::size_t k = 0; k < 2; ++k) {
      if (!p[k].is_number() || !std::isfinite(p[k].get<double>())) {
        return Error::invalid(where + "[" + std::to_string(k) + "]", "must be a finite number");
      }
    }
    out.push_back({p[0].get<double>(), p[1].get<double>()});
  }
  return out;
}

}  // namespace

Result<Response> getElevation(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({"x", "y"}));
  TA_ASSIGN_OR_RETURN(const double x, requiredNumber(call.query, "x"));
  TA_ASSIGN_OR_RETURN(const double y, requiredNumber(call.query, "y"));
  TA_ASSIGN_OR_RETURN(const auto elevation, call.atlas.elevationAt(x, y));
  return jsonResponse(200, elevationJson(x, y, elevation));
}

Result<Response> postElevation(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const auto points, parsePoints(call.request));
  Json results = Json::array();
  for (const auto& p : points) {
    TA_ASSIGN_OR_RETURN(const auto elevation, call.atlas.elevationAt(p.x_m, p.y_m));
    results.push_back(elevationJson(p.x_m, p.y_m, elevation));
  }
  return jsonResponse(200, {{"results", std::move(results)}});
}

}  // namespace ta::api
