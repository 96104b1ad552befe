// The site anchor over HTTP: GET /v1/site (read) and PUT /v1/site (admin),
// the same anchor `atlas site set` writes, checked by PROJ (geo/site.hpp)
// before the one storage call, so a refused body changes nothing.

#include "ta/geo/site.hpp"

#include <cmath>
#include <string>

#include "handlers.hpp"
#include "json.hpp"

namespace ta::api {
namespace {

constexpr std::size_t kMaxSiteJsonBytes = std::size_t{16} << 10;

Result<std::string> stringField(const Json& j, const char* key, bool required,
                                const std::string& fallback) {
  const auto it = j.find(key);
  if (it == j.end()) {
    if (required) return Error::invalid(key, "required");
    return fallback;
  }
  if (!it->is_string()) return Error::invalid(key, "must be a string");
  return it->get<std::string>();
}

Result<double> numberField(const Json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end()) return Error::invalid(key, "required");
  if (!it->is_number() || !std::isfinite(it->get<double>()))
    return Error::invalid(key, "must be a finite number");
  return it->get<double>();
}

// Storage and geo name the anchor's fields "site.<field>"; the body's are "<field>".
Error bodyField(Error e) {
  if (e.where.rfind("site.", 0) == 0) e.where.erase(0, 5);
  return e;
}

Result<geo::SiteAnchor> siteFromJson(const Json& j) {
  if (!j.is_object()) return Error::invalid("body", "must be an object");
  TA_RETURN_IF_ERROR(
      allowOnlyKeys(j, {"name", "body", "latitude_deg", "longitude_deg", "height_m", "crs"}, ""));
  geo::SiteAnchor s;
  TA_ASSIGN_OR_RETURN(s.name, stringField(j, "name", false, "site"));
  TA_ASSIGN_OR_RETURN(const std::string body_text, stringField(j, "body", true, ""));
  TA_ASSIGN_OR_RETURN(const geo::Body body, geo::parseBody(body_text, "body"));
  s.body = geo::bodyName(body);
  TA_ASSIGN_OR_RETURN(s.latitude_deg, numberField(j, "latitude_deg"));
  TA_ASSIGN_OR_RETURN(s.longitude_deg, numberField(j, "longitude_deg"));
  TA_ASSIGN_OR_RETURN(s.height_m, numberField(j, "height_m"));
  TA_ASSIGN_OR_RETURN(s.crs, stringField(j, "crs", false, geo::defaultCrsOf(body)));
  if (auto st = geo::validateSite(s); !st.ok()) return bodyField(st.error());
  // Stored as PROJ spells the authority.
  auto info = geo::lookUpCrs(s.crs, body, "crs");
  if (!info.ok()) return info.error();
  s.crs = info->code;
  return s;
}

}  // namespace

Result<Json> siteJson(const geo::SiteAnchor& s) {
  TA_ASSIGN_OR_RETURN(const geo::Body body, geo::parseBody(s.body, "site.body"));
  TA_ASSIGN_OR_RETURN(const auto info, geo::lookUpCrs(s.crs, body, "site.crs"));
  TA_ASSIGN_OR_RETURN(const auto transform, geo::sharedTransform(s, info.code, "site.crs"));
  TA_ASSIGN_OR_RETURN(const auto linear, geo::linearReadout(*transform));
  auto pair = [](const Eigen::Vector2d& v) { return Json::array({v.x(), v.y()}); };
  const Json readout = {{"crs", info.code},          {"axes", info.axes},
                        {"units", info.axis_units},  {"origin", pair(linear.origin)},
                        {"d_dx", pair(linear.d_dx)}, {"d_dy", pair(linear.d_dy)}};
  return Json{{"name", s.name},
              {"body", s.body},
              {"latitude_deg", s.latitude_deg},
              {"longitude_deg", s.longitude_deg},
              {"height_m", s.height_m},
              {"crs", info.code},
              {"crs_name", info.name},
              {"geographic_crs", info.geographic},
              {"geographic_crs_name", info.geographic_name},
              {"readout", readout}};
}

Result<Response> getSite(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const auto site, call.atlas.site());
  if (!site) {
    return Error::notFound("site",
                           "the atlas has no site anchor; an admin sets one with PUT /v1/site or "
                           "`atlas site set`");
  }
  TA_ASSIGN_OR_RETURN(Json j, siteJson(*site));
  TA_ASSIGN_OR_RETURN(j["site_frame_wkt"], geo::siteFrameWkt(*site));
  Response r = jsonResponse(200, j);
  const std::string etag = contentEtag(r.body);
  r.headers.emplace_back("ETag", etag);
  if (noneMatchHits(call.request.header("if-none-match"), etag)) {
    r.status = 304;
    r.body.clear();
  }
  return r;
}

Result<Response> putSite(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const Json body, parseJsonBody(call.request, kMaxSiteJsonBytes));
  TA_ASSIGN_OR_RETURN(const auto site, siteFromJson(body));
  if (auto st = call.atlas.setSite(site); !st.ok()) return bodyField(st.error());
  TA_ASSIGN_OR_RETURN(Json j, siteJson(site));
  TA_ASSIGN_OR_RETURN(j["site_frame_wkt"], geo::siteFrameWkt(site));
  return jsonResponse(200, j);
}

}  // namespace ta::api
