// OGC API - Features (Part 1: Core, with the GeoJSON encoding) over the
// submaps, so GIS clients (QGIS, GDAL's OAPIF driver) can list and filter
// the atlas: a landing page, the conformance declaration, one collection
// ("submaps") and its items, each submap's footprint as a GeoJSON Feature.
//
// Choices, and where they depart from the standard:
// - Coordinates are in the site frame W (x east, y north, metres), not WGS 84:
//   the atlas is not georeferenced, so there is nothing to transform to
//   CRS84 with. Part 1 says geometries and a 4-number bbox are CRS84 unless
//   the client asks otherwise; we cannot honour that, so the collection
//   advertises kSiteCrs in `crs` and `storageCrs` (Part 2's members) and says
//   so in its description, and `bbox-crs`, if given, must be kSiteCrs.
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
#include <string>

#include "handlers.hpp"
#include "json.hpp"
#include "ta/core/time.hpp"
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

const char* const kConformance[] = {
    "http://www.opengis.net/spec/ogcapi-features-1/1.0/conf/core",
    "http://www.opengis.net/spec/ogcapi-features-1/1.0/conf/geojson",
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

Json collectionJson(const storage::AtlasSummary& summary, const std::string& base) {
  const std::string self = base + "/v1/ogc/collections/submaps";
  Json j;
  j["id"] = kCollectionId;
  j["title"] = "Submaps";
  j["description"] =
      "One feature per submap (one processed LIDAR scan): its footprint, the xy rectangle of its "
      "bounding "
      "box, with provenance, terrain class and statistics. Coordinates are metres in the atlas's "
      "local site "
      "frame W (x east, y north, z up), NOT WGS 84 longitude/latitude: the atlas is not "
      "georeferenced. bbox "
      "and every geometry use that frame.";
  j["itemType"] = "feature";
  j["crs"] = Json::array({kSiteCrs});
  j["storageCrs"] = kSiteCrs;
  if (!summary.extent_w.empty()) {
    const auto& b = summary.extent_w;
    j["extent"] = {{"spatial",
                    {{"bbox", Json::array({Json::array({b.min_m.x(), b.min_m.y(), b.min_m.z(),
                                                        b.max_m.x(), b.max_m.y(), b.max_m.z()})})},
                     {"crs", kSiteCrs}}}};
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
Json featureJson(const storage::SubmapRecord& s) {
  const auto& b = s.box_w;
  Json j;
  j["type"] = "Feature";
  j["id"] = s.id.value;
  if (b.empty()) {
    j["geometry"] = nullptr;
  } else {
    // Counter-clockwise outer ring, as RFC 7946 3.1.6 asks.
    j["geometry"] = {
        {"type", "Polygon"},
        {"coordinates",
         Json::array({Json::array(
             {Json::array({b.min_m.x(), b.min_m.y()}), Json::array({b.max_m.x(), b.min_m.y()}),
              Json::array({b.max_m.x(), b.max_m.y()}), Json::array({b.min_m.x(), b.max_m.y()}),
              Json::array({b.min_m.x(), b.min_m.y()})})})}};
    j["bbox"] = Json::array({b.min_m.x(), b.min_m.y(), b.max_m.x(), b.max_m.y()});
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
constexpr std::string_view kItemParams[] = {"bbox",     "bbox-crs", "datetime", "class",
                                            "rover_id", "limit",    "cursor"};

Result<storage::RegionQuery> itemsQueryOf(const QueryParams& q) {
  TA_RETURN_IF_ERROR(
      q.allowOnly({"bbox", "bbox-crs", "datetime", "class", "rover_id", "limit", "cursor"}));
  storage::RegionQuery rq;
  rq.limit = kDefaultLimit;
  if (const auto* v = q.find("bbox-crs"); v != nullptr && *v != kSiteCrs) {
    return Error::invalid("bbox-crs",
                          std::string("this atlas is in its local site frame only (") + kSiteCrs +
                              "); it is not georeferenced, so CRS84 and others are not available");
  }
  if (const auto* v = q.find("bbox")) {
    TA_ASSIGN_OR_RETURN(rq.box, parseOgcBbox(*v));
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
      "the local site frame, not WGS 84).";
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
  Json j;
  j["links"] = Json::array({link(base + "/v1/ogc/collections", "self", kJson, "this document")});
  j["collections"] = Json::array({collectionJson(summary, base)});
  return typedResponse(j, kJson);
}

Result<Response> getOgcCollection(const Call& call) {
  TA_RETURN_IF_ERROR(checkCollection(call.captures.at(0)));
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const auto summary, call.atlas.summary());
  return typedResponse(collectionJson(summary, baseUrl(call.request)), kJson);
}

Result<Response> getOgcItems(const Call& call) {
  TA_RETURN_IF_ERROR(checkCollection(call.captures.at(0)));
  TA_ASSIGN_OR_RETURN(const auto query, itemsQueryOf(call.query));
  TA_ASSIGN_OR_RETURN(const auto page, call.atlas.querySubmaps(query));
  const std::string base = baseUrl(call.request);
  Json features = Json::array();
  for (const auto& s : page.submaps) features.push_back(featureJson(s));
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
  return typedResponse(j, kGeoJson);
}

Result<Response> getOgcItem(const Call& call) {
  TA_RETURN_IF_ERROR(checkCollection(call.captures.at(0)));
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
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
  Json j = featureJson(*record);
  j["links"] = Json::array({
      link(base + "/v1/ogc/collections/submaps/items/" + number, "self", kGeoJson, "this feature"),
      link(base + "/v1/ogc/collections/submaps", "collection", kJson, "the collection"),
      link(base + "/v1/submaps/" + number, "alternate", kJson, "the full submap record"),
      link(base + "/v1/submaps/" + number + "/mesh?frame=site", "enclosure",
           "application/octet-stream", "the mesh as PLY in the site frame"),
  });
  return typedResponse(j, kGeoJson);
}

}  // namespace ta::api
