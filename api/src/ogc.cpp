// OGC API - Features (Part 1: Core, with the GeoJSON encoding) over the
// submaps, so GIS clients (QGIS, GDAL's OAPIF driver) can list and filter
// the atlas: a landing page, the conformance declaration, one collection
// ("submaps") and its items, each submap's footprint as a GeoJSON Feature.
//
// Choices, and where they depart from the standard:
// - CRSs (Part 2, "Coordinate Reference Systems by Reference"): with a site
//   anchor (geo/site.hpp) the collection offers the site's CRSs in `crs`,
//   every transform made by PROJ from W: on Earth CRS84 (the default and
//   storageCrs, as Part 1 wants), the site's EPSG geographic CRS and its
//   projected one if it has one; on Mars and the Moon CRS84 is not offered
//   (it is a CRS of Earth) and the default and storageCrs are the site's
//   IAU_2015 geographic CRS. W itself (kSiteCrs) is always offered. `crs`
//   picks the answer's CRS, `bbox-crs` the bbox's (default: the default
//   CRS); the answer names its CRS in Content-Crs. Coordinates follow each
//   CRS's own axis order (EPSG:4326 and the IAU_2015 geographic CRSs:
//   latitude first; CRS84: longitude first). Without a site the atlas is not
//   georeferenced: W is the only CRS, and `crs` and `bbox-crs` must name it.
// - A footprint or bbox in another CRS is the image of its W rectangle's
//   corners (a bbox given in another CRS becomes the W box around the images
//   of its corners and edge midpoints): exact enough at a site's scale, where
//   the orthographic view is all but linear. Heights (a 6-number bbox's z)
//   stay W's z.
// - The footprint is the submap's W box projected on xy: a rectangle, read
//   from the record alone (a hull would need every mesh decoded per page).
// - A bbox has OGC's order: minx,miny,maxx,maxy or minx,miny,minz,maxx,maxy,maxz
//   (not /v1/submaps' minx,miny,maxx,maxy,minz,maxz). No antimeridian: minx
//   must not exceed maxx.
// - `datetime` (an instant or a closed interval, either end open as ".." or
//   empty) selects on captured_at; the region query's `to` is exclusive, so
//   an inclusive end b becomes b + 1 ms (times are whole milliseconds).
// - Paging: `limit` (1..10000, default 10 as in Part 1) and an opaque
//   `cursor`, carried by the `next` link; numberMatched only when it is known
//   without a count (a first page that is also the last).
// - Conformance: core and geojson. Not oas30: /openapi.json is OpenAPI 3.1.
// - Links are absolute when the request names its Host (GDAL fetches hrefs
//   as they are), else relative to the server root.

#include <algorithm>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "handlers.hpp"
#include "json.hpp"
#include "ta/core/time.hpp"
#include "ta/geo/site.hpp"
#include "ta/meshing/statistics_fields.hpp"

namespace ta::api {
namespace {

constexpr const char* kGeoJson = "application/geo+json";
constexpr const char* kJson = "application/json";
constexpr const char* kCollectionId = "submaps";
constexpr std::int64_t kDefaultLimit = 10;

// Our name for the site frame W; there is no registry entry for a local
// engineering frame, so it is a URN of this service's own.
constexpr const char* kSiteCrs = "urn:terrain-atlas:crs:site-frame-w";

constexpr const char* kCrs84 = "http://www.opengis.net/def/crs/OGC/1.3/CRS84";

const char* const kConformance[] = {
    "http://www.opengis.net/spec/ogcapi-features-1/1.0/conf/core",
    "http://www.opengis.net/spec/ogcapi-features-1/1.0/conf/geojson",
    "http://www.opengis.net/spec/ogcapi-features-2/1.0/conf/crs",
};

// An OGC CRS URI for a PROJ code: "http://www.opengis.net/def/crs/AUTH/0/CODE"
// (the form PROJ and GDAL resolve; CRS84 has its own).
std::string crsUri(const std::string& code) {
  if (code == "OGC:CRS84") return kCrs84;
  const auto colon = code.find(':');
  return "http://www.opengis.net/def/crs/" + code.substr(0, colon) + "/0/" + code.substr(colon + 1);
}

// The CRSs the collection offers (see the top of this file).
struct OgcCrs {
  std::optional<geo::SiteAnchor> site;
  std::vector<std::pair<std::string, std::string>> offered;  // URI, PROJ code ("" for W)
  std::string default_uri;
  std::string storage_uri;
};

Result<OgcCrs> offeredCrs(storage::Atlas& atlas) {
  OgcCrs out;
  TA_ASSIGN_OR_RETURN(out.site, atlas.site());
  if (!out.site) {
    out.offered.push_back({kSiteCrs, ""});
    out.default_uri = out.storage_uri = kSiteCrs;
    return out;
  }
  TA_ASSIGN_OR_RETURN(const geo::Body body, geo::parseBody(out.site->body, "site.body"));
  TA_ASSIGN_OR_RETURN(const auto info, geo::lookUpCrs(out.site->crs, body, "site.crs"));
  if (body == geo::Body::kEarth) out.offered.push_back({kCrs84, "OGC:CRS84"});
  out.offered.push_back({crsUri(info.geographic), info.geographic});
  if (info.projected) out.offered.push_back({crsUri(info.code), info.code});
  out.offered.push_back({kSiteCrs, ""});
  out.default_uri = out.storage_uri = out.offered.front().first;
  return out;
}

// The PROJ code of an offered URI ("" for W). Errors: kInvalid at `where`
// listing what is offered.
Result<std::string> chosenCrs(const OgcCrs& crs, const std::string* uri, const char* where) {
  const std::string& want = uri != nullptr ? *uri : crs.default_uri;
  for (const auto& [offered_uri, code] : crs.offered) {
    if (offered_uri == want) return code;
  }
  std::string list;
  for (const auto& o : crs.offered) list += (list.empty() ? "" : ", ") + o.first;
  return Error::invalid(where, quoteInput(want) + " is not a CRS this collection offers (" + list +
                                   (crs.site ? "" : "; the atlas has no site anchor") + ")");
}

// The answer's CRS also as GeoJSON 2008's "crs" member, which RFC 7946
// dropped but GDAL's GeoJSON driver still reads (Content-Crs is a header it
// does not see), so `ogrinfo URL` names the site's CRS; without a site the
// answer (and one in W) stays plain RFC 7946. Coordinates keep the CRS's own
// axis order.
Json withCrsMember(Json j, const OgcCrs& crs, const std::string* asked) {
  const std::string& uri = asked ? *asked : crs.default_uri;
  // W has no registry entry a GIS tool could look up.
  if (!crs.site || uri == kSiteCrs) return j;
  j["crs"] = {{"type", "name"}, {"properties", {{"name", uri}}}};
  return j;
}

// W -> the answer's CRS, or the identity for W itself.
class CrsMap {
 public:
  static Result<CrsMap> make(const OgcCrs& crs, const std::string& code, const char* where) {
    CrsMap m;
    if (!code.empty()) {
      TA_ASSIGN_OR_RETURN(m.transform_, geo::sharedTransform(*crs.site, code, where));
    }
    return m;
  }
  Result<Eigen::Vector2d> fromSite(double x, double y) const {
    if (!transform_) return Eigen::Vector2d(x, y);
    return transform_->fromSite({x, y}, "geometry");
  }
  Result<Eigen::Vector2d> toSite(double a, double b, const char* where) const {
    if (!transform_) return Eigen::Vector2d(a, b);
    return transform_->toSite({a, b}, where);
  }

 private:
  std::shared_ptr<const geo::SiteTransform> transform_;  // null for W
};

// "http://host[:port]" when the Host header looks like one, else "" (links
// are then root-relative). The characters are checked because the value is
// echoed into every link.
std::string baseUrl(const Request& request) {
  const std::string_view host = request.header("host");
  if (host.empty() || host.size() > 255) return {};
  for (const char c : host) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '-' || c == ':' || c == '[' || c == ']' || c == '_';
    if (!ok) return {};
  }
  const std::string_view proto = request.header("x-forwarded-proto");
  return std::string(proto == "https" ? "https://" : "http://") + std::string(host);
}

Json link(const std::string& href, const char* rel, const char* type,
          const std::string& title = {}) {
  Json j = {{"href", href}, {"rel", rel}, {"type", type}};
  if (!title.empty()) j["title"] = title;
  return j;
}

Response typedResponse(const Json& body, const char* content_type) {
  Response r = jsonResponse(200, body);
  r.content_type = content_type;
  return r;
}

Status checkCollection(const std::string& id) {
  if (id != kCollectionId) {
    return Error::notFound("collectionId",
                           "no collection " + quoteInput(id) + " (this service has: submaps)");
  }
  return {};
}

// The corners of a W rectangle in `map`'s CRS, counter-clockwise in W (RFC
// 7946 3.1.6 asks it of an outer ring), closed.
Result<Json> ringOf(const CrsMap& map, const storage::Box3& b) {
  Json ring = Json::array();
  const double xs[] = {b.min_m.x(), b.max_m.x(), b.max_m.x(), b.min_m.x(), b.min_m.x()};
  const double ys[] = {b.min_m.y(), b.min_m.y(), b.max_m.y(), b.max_m.y(), b.min_m.y()};
  for (int i = 0; i < 5; ++i) {
    TA_ASSIGN_OR_RETURN(const Eigen::Vector2d p, map.fromSite(xs[i], ys[i]));
    ring.push_back(Json::array({p.x(), p.y()}));
  }
  return ring;
}

// minx,miny,maxx,maxy (in the CRS's axis order) of a ring.
Json ringBox(const Json& ring) {
  double lo[2] = {ring[0][0].get<double>(), ring[0][1].get<double>()};
  double hi[2] = {lo[0], lo[1]};
  for (const auto& p : ring) {
    for (int k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], p[k].get<double>());
      hi[k] = std::max(hi[k], p[k].get<double>());
    }
  }
  return Json::array({lo[0], lo[1], hi[0], hi[1]});
}

Result<Json> collectionJson(const storage::AtlasSummary& summary, const OgcCrs& crs,
                            const std::string& base) {
  const std::string self = base + "/v1/ogc/collections/submaps";
  Json j;
  j["id"] = kCollectionId;
  j["title"] = "Submaps";
  if (crs.site) {
    j["description"] =
        "One feature per submap (one processed LIDAR scan): its footprint, the xy rectangle of "
        "its bounding box in the site frame W, with provenance, terrain class and statistics. "
        "The site is on " +
        crs.site->body + " (" + crs.site->crs +
        "); coordinates are in the CRS asked with crs (default " + crs.default_uri +
        "), each CRS in its own axis order.";
  } else {
    j["description"] =
        "One feature per submap (one processed LIDAR scan): its footprint, the xy rectangle of "
        "its bounding box, with provenance, terrain class and statistics. Coordinates are metres "
        "in the atlas's local site frame W (x east, y north, z up), NOT WGS 84 "
        "longitude/latitude: the atlas has no site anchor, so it is not georeferenced. bbox and "
        "every geometry use that frame.";
  }
  j["itemType"] = "feature";
  Json list = Json::array();
  for (const auto& o : crs.offered) list.push_back(o.first);
  j["crs"] = std::move(list);
  j["storageCrs"] = crs.storage_uri;
  if (!summary.extent_w.empty()) {
    TA_ASSIGN_OR_RETURN(const std::string code, chosenCrs(crs, nullptr, "crs"));
    TA_ASSIGN_OR_RETURN(const CrsMap map, CrsMap::make(crs, code, "crs"));
    const auto& b = summary.extent_w;
    TA_ASSIGN_OR_RETURN(const Json ring, ringOf(map, b));
    const Json box = ringBox(ring);
    j["extent"] = {
        {"spatial",
         {{"bbox",
           Json::array({Json::array({box[0], box[1], b.min_m.z(), box[2], box[3], b.max_m.z()})})},
          {"crs", crs.default_uri}}}};
  }
  j["links"] = Json::array({link(self, "self", kJson, "this collection"),
                            link(self + "/items", "items", kGeoJson, "the submaps as GeoJSON")});
  return j;
}

// The statistics a feature carries, in the order its properties list them
// (as does api/openapi.json's feature schema): range, areas, coverage,
// perimeter, heights and mean slopes; /v1/submaps/{id} has them all.
constexpr std::size_t kFeatureStatistics[] = {
    meshing::statisticFieldIndex("effective_range_m"),
    meshing::statisticFieldIndex("projected_area_m2"),
    meshing::statisticFieldIndex("total_area_m2"),
    meshing::statisticFieldIndex("coverage_pct"),
    meshing::statisticFieldIndex("perimeter_m"),
    meshing::statisticFieldIndex("relief_m"),
    meshing::statisticFieldIndex("max_elevation_m"),
    meshing::statisticFieldIndex("mean_slope_deg"),
    meshing::statisticFieldIndex("mean_slope_area_deg"),
};
static_assert(std::ranges::none_of(kFeatureStatistics,
                                   [](std::size_t i) { return i == meshing::kNoStatisticField; }),
              "every feature statistic names a row of kStatisticFields");

// The highlights of a submap record as flat properties (GIS tools show
// nested objects poorly; /v1/submaps/{id} has everything).
Result<Json> featureJson(const storage::SubmapRecord& s, const CrsMap& map) {
  const auto& b = s.box_w;
  Json j;
  j["type"] = "Feature";
  j["id"] = s.id.value;
  if (b.empty()) {
    j["geometry"] = nullptr;
  } else {
    TA_ASSIGN_OR_RETURN(Json ring, ringOf(map, b));
    j["bbox"] = ringBox(ring);
    j["geometry"] = {{"type", "Polygon"}, {"coordinates", Json::array({std::move(ring)})}};
  }
  Json p;
  p["scan_id"] = s.scan_id.str();
  p["rover_id"] = s.rover_id;
  p["captured_at"] = formatRfc3339(s.captured_at_ms);
  p["captured_at_ms"] = s.captured_at_ms;
  if (s.classification) {
    const auto k = static_cast<std::size_t>(s.classification->terrain_class);
    p["class"] = terrainClassName(s.classification->terrain_class);
    p["class_probability"] = s.classification->probability[k];
    p["class_model_version"] = s.classification->model_version;
  } else {
    p["class"] = nullptr;
    p["class_probability"] = nullptr;
    p["class_model_version"] = nullptr;
  }
  p["min_z_m"] = b.empty() ? Json(nullptr) : Json(b.min_m.z());
  p["max_z_m"] = b.empty() ? Json(nullptr) : Json(b.max_m.z());
  for (const std::size_t i : kFeatureStatistics) {
    const meshing::StatisticField& f = meshing::kStatisticFields[i];
    p[std::string(f.name)] = s.statistics.*f.member;
  }
  p["vertices"] = s.counts.vertices;
  p["triangles"] = s.counts.triangles;
  p["max_error_m"] = s.max_error_m;
  p["measured_error_m"] = s.measured_error_m;
  p["point_error_m"] = s.point_error_m;
  p["surface_error_m"] = s.surface_error_m ? Json(*s.surface_error_m) : Json(nullptr);
  p["version"] = s.version;
  p["updated_at"] = formatRfc3339(s.updated_at_ms);
  j["properties"] = std::move(p);
  return j;
}

// minx,miny,maxx,maxy (every z) or minx,miny,minz,maxx,maxy,maxz.
Result<storage::Box3> parseOgcBbox(const std::string& text) {
  TA_ASSIGN_OR_RETURN(const auto v, parseNumberList(text, "bbox"));
  storage::Box3 box;
  if (v.size() == 4) {
    box = storage::Box3::of2d(v[0], v[1], v[2], v[3]);
  } else if (v.size() == 6) {
    box.min_m = {v[0], v[1], v[2]};
    box.max_m = {v[3], v[4], v[5]};
  } else {
    return Error::invalid("bbox",
                          "expected 4 numbers (minx,miny,maxx,maxy) or 6 in OGC order "
                          "(minx,miny,minz,maxx,maxy,maxz), got " +
                              std::to_string(v.size()));
  }
  const char* const axes[] = {"x", "y", "z"};
  for (int k = 0; k < (v.size() == 4 ? 2 : 3); ++k) {
    if (box.min_m[k] > box.max_m[k]) {
      return Error::invalid("bbox", std::string("min") + axes[k] + " is greater than max" +
                                        axes[k] +
                                        " (the site frame has no antimeridian to wrap around)");
    }
  }
  return box;
}

struct TimeRange {
  std::optional<std::int64_t> from_ms;  // inclusive
  std::optional<std::int64_t> to_ms;    // exclusive
};

// An RFC 3339 instant, or "a/b" with either end ".." or empty (not both).
Result<TimeRange> parseDatetime(const std::string& text) {
  TimeRange range;
  const auto slash = text.find('/');
  if (slash == std::string::npos) {
    TA_ASSIGN_OR_RETURN(const std::int64_t t, parseRfc3339(text, "datetime"));
    range.from_ms = t;
    range.to_ms = t + 1;
    return range;
  }
  if (text.find('/', slash + 1) != std::string::npos) {
    return Error::invalid("datetime", "an interval has one '/', got " + quoteInput(text));
  }
  const std::string start = text.substr(0, slash);
  const std::string end = text.substr(slash + 1);
  const auto open = [](const std::string& s) { return s.empty() || s == ".."; };
  if (open(start) && open(end)) {
    return Error::invalid("datetime",
                          "an interval needs at least one end (omit datetime for all times)");
  }
  if (!open(start)) {
    TA_ASSIGN_OR_RETURN(range.from_ms, parseRfc3339(start, "datetime"));
  }
  if (!open(end)) {
    TA_ASSIGN_OR_RETURN(const std::int64_t t, parseRfc3339(end, "datetime"));
    range.to_ms = t + 1;
  }
  if (range.from_ms && range.to_ms && *range.from_ms >= *range.to_ms) {
    return Error::invalid("datetime", "the interval starts after it ends: " + quoteInput(text));
  }
  return range;
}

// The items query's parameters, in the order links write them.
constexpr std::string_view kItemParams[] = {"bbox",  "bbox-crs", "crs",   "datetime",
                                            "class", "rover_id", "limit", "cursor"};

// A bbox in another CRS as the W box around the images of its corners and
// edge midpoints.
Result<storage::Box3> boxInSite(const storage::Box3& in, const CrsMap& map) {
  storage::Box3 out = in;
  bool first = true;
  for (const double fa : {0.0, 0.5, 1.0}) {
    for (const double fb : {0.0, 0.5, 1.0}) {
      const double a = in.min_m.x() + fa * (in.max_m.x() - in.min_m.x());
      const double b = in.min_m.y() + fb * (in.max_m.y() - in.min_m.y());
      TA_ASSIGN_OR_RETURN(const Eigen::Vector2d w, map.toSite(a, b, "bbox"));
      if (first) {
        out.min_m.head<2>() = out.max_m.head<2>() = w;
        first = false;
      }
      out.min_m.head<2>() = out.min_m.head<2>().cwiseMin(w);
      out.max_m.head<2>() = out.max_m.head<2>().cwiseMax(w);
    }
  }
  return out;
}

Result<storage::RegionQuery> itemsQueryOf(const QueryParams& q, const OgcCrs& crs) {
  TA_RETURN_IF_ERROR(
      q.allowOnly({"bbox", "bbox-crs", "crs", "datetime", "class", "rover_id", "limit", "cursor"}));
  storage::RegionQuery rq;
  rq.limit = kDefaultLimit;
  TA_ASSIGN_OR_RETURN(const std::string bbox_code, chosenCrs(crs, q.find("bbox-crs"), "bbox-crs"));
  TA_RETURN_IF_ERROR(chosenCrs(crs, q.find("crs"), "crs"));
  if (const auto* v = q.find("bbox")) {
    TA_ASSIGN_OR_RETURN(rq.box, parseOgcBbox(*v));
    if (!bbox_code.empty()) {
      TA_ASSIGN_OR_RETURN(const CrsMap map, CrsMap::make(crs, bbox_code, "bbox-crs"));
      TA_ASSIGN_OR_RETURN(rq.box, boxInSite(*rq.box, map));
    }
  }
  if (const auto* v = q.find("datetime")) {
    TA_ASSIGN_OR_RETURN(const auto range, parseDatetime(*v));
    rq.captured_from_ms = range.from_ms;
    rq.captured_to_ms = range.to_ms;
  }
  if (const auto* v = q.find("class")) {
    TA_ASSIGN_OR_RETURN(rq.terrain_class, parseTerrainClass(v->substr(0, 60), "class"));
  }
  if (const auto* v = q.find("rover_id")) {
    TA_RETURN_IF_ERROR(checkRoverId(*v, "rover_id"));
    rq.rover_id = *v;
  }
  if (const auto* v = q.find("limit")) {
    TA_ASSIGN_OR_RETURN(
        const auto limit,
        parseInteger(*v, "limit", 1, static_cast<std::int64_t>(storage::kMaxRegionLimit)));
    rq.limit = static_cast<std::size_t>(limit);
  }
  if (const auto* v = q.find("cursor")) {
    auto after = parseSubmapId(*v, "cursor");
    if (!after.ok()) {
      return Error::invalid("cursor",
                            "not a cursor of a next link this service gave: " + quoteInput(*v));
    }
    rq.after = *after;
  }
  return rq;
}

// The items URL with the request's parameters, `cursor` replaced (or
// dropped when empty).
std::string itemsUrl(const std::string& base, const QueryParams& q, const std::string& cursor) {
  std::string url = base + "/v1/ogc/collections/submaps/items";
  char sep = '?';
  for (const auto name : kItemParams) {
    const std::string* value =
        name == "cursor" ? (cursor.empty() ? nullptr : &cursor) : q.find(name);
    if (value == nullptr) continue;
    url += sep;
    url += name;
    url += '=';
    url += percentEncode(*value);
    sep = '&';
  }
  return url;
}

}  // namespace

Result<Response> getOgcLanding(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  const std::string base = baseUrl(call.request);
  Json j;
  j["title"] = "terrain-atlas";
  j["description"] =
      "Submaps of a planetary rover terrain atlas as OGC API - Features (GeoJSON footprints in "
      "the site's CRS when the atlas has a site anchor, else in the local site frame W).";
  j["links"] = Json::array({
      link(base + "/v1/ogc", "self", kJson, "this document"),
      link(base + "/openapi.json", "service-desc", "application/vnd.oai.openapi+json;version=3.1",
           "the API definition (OpenAPI 3.1)"),
      link(base + "/v1/ogc/conformance", "conformance", kJson,
           "the conformance classes implemented"),
      link(base + "/v1/ogc/collections", "data", kJson, "the feature collections"),
  });
  return typedResponse(j, kJson);
}

Result<Response> getOgcConformance(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  Json list = Json::array();
  for (const char* uri : kConformance) list.push_back(uri);
  return typedResponse({{"conformsTo", std::move(list)}}, kJson);
}

Result<Response> getOgcCollections(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  const std::string base = baseUrl(call.request);
  TA_ASSIGN_OR_RETURN(const auto summary, call.atlas.summary());
  TA_ASSIGN_OR_RETURN(const OgcCrs crs, offeredCrs(call.atlas));
  TA_ASSIGN_OR_RETURN(Json collection, collectionJson(summary, crs, base));
  Json j;
  j["links"] = Json::array({link(base + "/v1/ogc/collections", "self", kJson, "this document")});
  j["collections"] = Json::array({std::move(collection)});
  return typedResponse(j, kJson);
}

Result<Response> getOgcCollection(const Call& call) {
  TA_RETURN_IF_ERROR(checkCollection(call.captures.at(0)));
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const auto summary, call.atlas.summary());
  TA_ASSIGN_OR_RETURN(const OgcCrs crs, offeredCrs(call.atlas));
  TA_ASSIGN_OR_RETURN(const Json collection, collectionJson(summary, crs, baseUrl(call.request)));
  return typedResponse(collection, kJson);
}

Result<Response> getOgcItems(const Call& call) {
  TA_RETURN_IF_ERROR(checkCollection(call.captures.at(0)));
  TA_ASSIGN_OR_RETURN(const OgcCrs crs, offeredCrs(call.atlas));
  TA_ASSIGN_OR_RETURN(const auto query, itemsQueryOf(call.query, crs));
  TA_ASSIGN_OR_RETURN(const std::string code, chosenCrs(crs, call.query.find("crs"), "crs"));
  TA_ASSIGN_OR_RETURN(const CrsMap map, CrsMap::make(crs, code, "crs"));
  TA_ASSIGN_OR_RETURN(const auto page, call.atlas.querySubmaps(query));
  const std::string base = baseUrl(call.request);
  Json features = Json::array();
  for (const auto& s : page.submaps) {
    TA_ASSIGN_OR_RETURN(Json f, featureJson(s, map));
    features.push_back(std::move(f));
  }
  const std::string* cursor = call.query.find("cursor");
  Json links = Json::array({link(itemsUrl(base, call.query, cursor ? *cursor : std::string()),
                                 "self", kGeoJson, "this page")});
  if (page.next_after) {
    links.push_back(link(itemsUrl(base, call.query, std::to_string(page.next_after->value)), "next",
                         kGeoJson, "the next page"));
  }
  links.push_back(
      link(base + "/v1/ogc/collections/submaps", "collection", kJson, "the collection"));
  Json j;
  j["type"] = "FeatureCollection";
  j["timeStamp"] = formatRfc3339(nowMs());
  // Counting every match would be a second query; a first page that is
  // also the last is a count for free.
  if (cursor == nullptr && !page.next_after) j["numberMatched"] = page.submaps.size();
  j["numberReturned"] = page.submaps.size();
  j["features"] = std::move(features);
  j["links"] = std::move(links);
  Response r = typedResponse(withCrsMember(std::move(j), crs, call.query.find("crs")), kGeoJson);
  r.headers.emplace_back(
      "Content-Crs",
      "<" + (call.query.find("crs") ? *call.query.find("crs") : crs.default_uri) + ">");
  return r;
}

Result<Response> getOgcItem(const Call& call) {
  TA_RETURN_IF_ERROR(checkCollection(call.captures.at(0)));
  TA_RETURN_IF_ERROR(call.query.allowOnly({"crs"}));
  TA_ASSIGN_OR_RETURN(const OgcCrs crs, offeredCrs(call.atlas));
  TA_ASSIGN_OR_RETURN(const std::string code, chosenCrs(crs, call.query.find("crs"), "crs"));
  TA_ASSIGN_OR_RETURN(const CrsMap map, CrsMap::make(crs, code, "crs"));
  const std::string& text = call.captures.at(1);
  // A feature id that cannot be a submap id names no feature: 404, as Part 1
  // answers for any id it does not know.
  auto id = parseSubmapId(text, "featureId");
  if (!id.ok())
    return Error::notFound("featureId", "no feature " + quoteInput(text) + " in submaps");
  auto record = call.atlas.submap(*id);
  if (!record.ok()) {
    if (record.error().code == ErrorCode::kNotFound) {
      return Error::notFound("featureId", "no feature " + quoteInput(text) + " in submaps");
    }
    return record.error();
  }
  const std::string base = baseUrl(call.request);
  const std::string number = std::to_string(id->value);
  TA_ASSIGN_OR_RETURN(Json j, featureJson(*record, map));
  j["links"] = Json::array({
      link(base + "/v1/ogc/collections/submaps/items/" + number, "self", kGeoJson, "this feature"),
      link(base + "/v1/ogc/collections/submaps", "collection", kJson, "the collection"),
      link(base + "/v1/submaps/" + number, "alternate", kJson, "the full submap record"),
      link(base + "/v1/submaps/" + number + "/mesh?frame=site", "enclosure",
           "application/octet-stream", "the mesh as PLY in the site frame"),
  });
  Response r = typedResponse(withCrsMember(std::move(j), crs, call.query.find("crs")), kGeoJson);
  r.headers.emplace_back(
      "Content-Crs",
      "<" + (call.query.find("crs") ? *call.query.find("crs") : crs.default_uri) + ">");
  return r;
}

}  // namespace ta::api
