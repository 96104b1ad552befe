// Where a rover can drive (issue 23): the cost map of a box, a route between
// two points and the check of a polyline or corridor, for a rover profile
// (storage's Atlas::costMap, route, checkRoute over ta::traverse), and the
// named profiles themselves (GET /v1/profiles, GET, PUT and DELETE
// /v1/profiles/{name}, schema/0011).
//
// profile=NAME picks a stored profile ("default" when absent); a name not
// stored is 404 with field "profile" (a name is a resource, as a submap id
// is), a malformed one 400. A PUT whose values are well-formed JSON numbers
// but out of a profile's ranges is 422 naming the field.

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "handlers.hpp"
#include "json.hpp"
#include "ta/geo/raster_io.hpp"

namespace ta::api {
namespace {

// Output cells of a cost map, and the 0.1 m cells behind them.
constexpr std::size_t kMaxCostmapCells = 1'000'000;
// 2M cells of 0.1 m (20,000 m^2): about 110 MB of merged grid per request.
constexpr std::size_t kMaxCostmapFineCells = 2'000'000;
constexpr std::size_t kMaxCheckBodyBytes = std::size_t{1} << 20;
constexpr std::size_t kMaxCheckPoints = 10'000;

constexpr std::size_t kMaxProfileBodyBytes = std::size_t{4} << 10;

// The stored profile `name` names, "default" when absent.
Result<storage::NamedProfile> profileNamed(storage::Atlas& atlas, const std::string* name) {
  return atlas.profile(name ? std::string_view(*name) : std::string_view("default"));
}

Json profileJson(const storage::NamedProfile& named) {
  const traverse::RoverProfile& p = named.profile;
  return {{"name", named.name},
          {"max_slope_deg", p.max_slope_deg},
          {"max_step_m", p.max_step_m},
          {"max_roughness_m", p.max_roughness_m},
          {"radius_m", p.radius_m},
          {"height_m", p.height_m},
          {"wheel_m", p.wheel_m},
          {"version", named.version},
          {"updated_at_ms", named.updated_at_ms}};
}

// A PUT body: every limit a finite number; wheel_m optional (default 0.3).
Result<traverse::RoverProfile> profileFromJson(const Json& j) {
  if (!j.is_object()) return Error::invalid("body", "must be an object of the profile's limits");
  TA_RETURN_IF_ERROR(allowOnlyKeys(
      j,
      {"name", "max_slope_deg", "max_step_m", "max_roughness_m", "radius_m", "height_m", "wheel_m"},
      ""));
  traverse::RoverProfile p;
  const std::pair<const char*, double*> fields[] = {{"max_slope_deg", &p.max_slope_deg},
                                                    {"max_step_m", &p.max_step_m},
                                                    {"max_roughness_m", &p.max_roughness_m},
                                                    {"radius_m", &p.radius_m},
                                                    {"height_m", &p.height_m},
                                                    {"wheel_m", &p.wheel_m}};
  for (const auto& [key, out] : fields) {
    const auto it = j.find(key);
    if (it == j.end()) {
      if (std::string_view(key) == "wheel_m") continue;
      return Error::invalid(key, "required: a number");
    }
    if (!it->is_number()) return Error::invalid(key, "must be a number");
    *out = it->get<double>();
  }
  // Well-formed but out of range: 422, naming the body's own field.
  if (auto st = traverse::validateProfile(p, "profile"); !st.ok()) {
    Error e = st.error();
    e.code = ErrorCode::kUnprocessable;
    if (e.where.rfind("profile.", 0) == 0) e.where.erase(0, 8);
    return e;
  }
  return p;
}

// "forbid" or "cost:C", C in [0, 1).
Result<traverse::UnknownGround> unknownOf(const std::string* text) {
  traverse::UnknownGround u;
  if (text == nullptr || *text == "forbid") return u;
  if (text->rfind("cost:", 0) == 0) {
    TA_ASSIGN_OR_RETURN(const double c, parseFiniteNumber(text->substr(5), "unknown"));
    if (!(c >= 0 && c < 1)) return Error::invalid("unknown", "cost:C needs C in [0, 1)");
    u.forbid = false;
    u.cost = c;
    return u;
  }
  return Error::invalid("unknown", "must be forbid or cost:C, got " + quoteInput(*text));
}

Result<Eigen::Vector2d> pointOf(const QueryParams& q, const char* name) {
  const std::string* text = q.find(name);
  if (text == nullptr) return Error::invalid(name, "required: x,y (site frame W, metres)");
  TA_ASSIGN_OR_RETURN(const auto v, parseNumberList(*text, name));
  if (v.size() != 2) return Error::invalid(name, "must be x,y");
  return Eigen::Vector2d(v[0], v[1]);
}

std::string unknownName(const traverse::UnknownGround& u) {
  return u.forbid ? "forbid" : "cost:" + std::to_string(u.cost);
}

Json propertiesJson(const traverse::RouteProperties& p) {
  return {{"length_m", p.length_m},
          {"max_slope_deg", p.max_slope_deg},
          {"max_pitch_deg", p.max_pitch_deg},
          {"max_step_m", p.max_step_m},
          {"unknown_share", p.unknown_share},
          {"dem_share", p.dem_share},
          {"cost", p.cost}};
}

Json lineJson(const std::vector<Eigen::Vector2d>& points) {
  Json coords = Json::array();
  for (const Eigen::Vector2d& p : points) coords.push_back(Json::array({p.x(), p.y()}));
  return coords;
}

}  // namespace

Result<Response> getCostmap(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({"bbox", "cell_m", "profile", "format"}));
  const std::string* bbox_text = call.query.find("bbox");
  if (bbox_text == nullptr)
    return Error::invalid("bbox", "required: minx,miny,maxx,maxy (W, metres)");
  TA_ASSIGN_OR_RETURN(const auto b, parseNumberList(*bbox_text, "bbox"));
  if (b.size() != 4) return Error::invalid("bbox", "must be minx,miny,maxx,maxy");
  if (b[0] >= b[2] || b[1] >= b[3])
    return Error::invalid("bbox", "min must be below max on both axes");
  double cell_m = traverse::kCellM;
  if (const std::string* c = call.query.find("cell_m")) {
    TA_ASSIGN_OR_RETURN(cell_m, parseFiniteNumber(*c, "cell_m"));
  }
  // Whole multiples of the 0.1 m cells, so each answer cell is a block of them.
  const double k_real = cell_m / traverse::kCellM;
  const long k = std::lround(k_real);
  if (!(k >= 1 && k <= 1000 && std::abs(k_real - static_cast<double>(k)) < 1e-6))
    return Error::invalid("cell_m", "must be a whole multiple of 0.1 m, at most 100 m");
  const std::string* format_text = call.query.find("format");
  const std::string format = format_text ? *format_text : "json";
  if (format != "json" && format != "tiff")
    return Error::invalid("format", "must be json or tiff, got " + quoteInput(format));
  TA_ASSIGN_OR_RETURN(const storage::NamedProfile profile,
                      profileNamed(call.atlas, call.query.find("profile")));
  const double coarse = static_cast<double>(k) * traverse::kCellM;
  // The box's far edges are open: a box on cell boundaries gets no extra row.
  const traverse::GridWindow out = traverse::GridWindow::covering(
      b[0], b[1], std::nextafter(b[2], b[0]), std::nextafter(b[3], b[1]), coarse);
  if (out.cellCount() > kMaxCostmapCells)
    return Error::tooLarge("bbox", "the box holds more than " + std::to_string(kMaxCostmapCells) +
                                       " cells of " + std::to_string(coarse) + " m");
  storage::CostMapQuery q;
  q.min_x_m = out.minXM();
  q.min_y_m = out.minYM();
  // Just short of the window's far edges: the 0.1 m cells it holds, no more.
  q.max_x_m = out.maxXM() - traverse::kCellM / 2;
  q.max_y_m = out.maxYM() - traverse::kCellM / 2;
  q.profile = profile.profile;
  q.max_cells = kMaxCostmapFineCells;
  TA_ASSIGN_OR_RETURN(const storage::CostMapAnswer answer, call.atlas.costMap(q));
  const std::vector<float> cost = traverse::worstCosts(answer.grid, out);
  if (format == "tiff") {
    DemGrid grid;
    grid.x0_m = out.minXM();
    grid.y0_m = out.minYM();
    grid.cell_m = coarse;
    grid.ncols = static_cast<std::size_t>(out.cols);
    grid.nrows = static_cast<std::size_t>(out.rows);
    grid.heights_m = cost;
    TA_ASSIGN_OR_RETURN(const auto site, call.atlas.site());
    TA_ASSIGN_OR_RETURN(auto tiff, geo::encodeGeoTiff(grid, site));
    Response r;
    r.content_type = "image/tiff; application=geotiff";
    r.body = std::move(tiff);
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"costmap.tif\"");
    return r;
  }
  Json values = Json::array();
  std::size_t known = 0, lethal = 0;
  for (const float v : cost) {
    if (std::isnan(v)) {
      values.push_back(nullptr);
      continue;
    }
    ++known;
    lethal += v >= 1.0f ? 1 : 0;
    values.push_back(std::round(static_cast<double>(v) * 1e4) / 1e4);
  }
  const double n = static_cast<double>(cost.size());
  return jsonResponse(200, {{"frame", "W"},
                            {"x0_m", out.minXM()},
                            {"y0_m", out.minYM()},
                            {"cell_m", coarse},
                            {"cols", out.cols},
                            {"rows", out.rows},
                            {"profile", profileJson(profile)},
                            {"submaps", answer.submaps},
                            {"dem_cells", answer.dem_cells},
                            {"known_share", n > 0 ? static_cast<double>(known) / n : 0.0},
                            {"lethal_share", n > 0 ? static_cast<double>(lethal) / n : 0.0},
                            {"cost", std::move(values)}});
}

Result<Response> getRoute(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({"from", "to", "profile", "unknown"}));
  storage::RouteQuery q;
  TA_ASSIGN_OR_RETURN(q.request.from_w, pointOf(call.query, "from"));
  TA_ASSIGN_OR_RETURN(q.request.to_w, pointOf(call.query, "to"));
  TA_ASSIGN_OR_RETURN(q.request.unknown, unknownOf(call.query.find("unknown")));
  TA_ASSIGN_OR_RETURN(const storage::NamedProfile profile,
                      profileNamed(call.atlas, call.query.find("profile")));
  q.profile = profile.profile;
  TA_ASSIGN_OR_RETURN(const storage::RouteAnswer answer, call.atlas.route(q));
  Json properties = propertiesJson(answer.route.properties);
  properties["profile"] = profile.name;
  properties["profile_version"] = profile.version;
  properties["unknown"] = unknownName(q.request.unknown);
  properties["expanded_cells"] = answer.route.expanded_cells;
  properties["frame"] = "W";
  return jsonResponse(
      200,
      {{"type", "Feature"},
       {"geometry", {{"type", "LineString"}, {"coordinates", lineJson(answer.route.points_w)}}},
       {"properties", std::move(properties)}});
}

Result<Response> postRouteCheck(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const Json doc, parseJsonBody(call.request, kMaxCheckBodyBytes));
  if (!doc.is_object())
    return Error::invalid("body", "must be an object {\"polyline\": [[x, y], ...]}");
  TA_RETURN_IF_ERROR(allowOnlyKeys(doc, {"polyline", "half_width_m", "profile", "unknown"}, ""));
  const auto line = doc.find("polyline");
  if (line == doc.end() || !line->is_array())
    return Error::invalid("polyline", "required: [[x, y], ...] (site frame W, metres)");
  if (line->size() < 2 || line->size() > kMaxCheckPoints)
    return Error::invalid("polyline", "needs 2 to " + std::to_string(kMaxCheckPoints) + " points");
  std::vector<Eigen::Vector2d> points;
  for (std::size_t i = 0; i < line->size(); ++i) {
    const auto& p = (*line)[i];
    const std::string where = "polyline[" + std::to_string(i) + "]";
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
      return Error::invalid(where, "must be [x, y]");
    const Eigen::Vector2d v(p[0].get<double>(), p[1].get<double>());
    if (!v.allFinite()) return Error::invalid(where, "must be finite numbers");
    points.push_back(v);
  }
  double half_width_m = 0;
  if (const auto hw = doc.find("half_width_m"); hw != doc.end()) {
    if (!hw->is_number()) return Error::invalid("half_width_m", "must be a number of metres");
    half_width_m = hw->get<double>();
  }
  std::optional<std::string> profile_name, unknown_text;
  for (const auto& [key, out] :
       {std::pair{"profile", &profile_name}, std::pair{"unknown", &unknown_text}}) {
    if (const auto f = doc.find(key); f != doc.end()) {
      if (!f->is_string()) return Error::invalid(key, "must be a string");
      *out = f->get<std::string>();
    }
  }
  TA_ASSIGN_OR_RETURN(const storage::NamedProfile profile,
                      profileNamed(call.atlas, profile_name ? &*profile_name : nullptr));
  TA_ASSIGN_OR_RETURN(const traverse::UnknownGround unknown,
                      unknownOf(unknown_text ? &*unknown_text : nullptr));
  TA_ASSIGN_OR_RETURN(const traverse::RouteCheck check,
                      call.atlas.checkRoute(points, half_width_m, profile.profile, unknown));
  Json unsafe = Json::array();
  for (const traverse::UnsafeStretch& s : check.unsafe)
    unsafe.push_back({{"from_m", s.from_m},
                      {"to_m", s.to_m},
                      {"from", Json::array({s.from_w.x(), s.from_w.y()})},
                      {"to", Json::array({s.to_w.x(), s.to_w.y()})},
                      {"reason", s.reason}});
  return jsonResponse(200, {{"safe", check.safe()},
                            {"unsafe", std::move(unsafe)},
                            {"properties", propertiesJson(check.properties)},
                            {"profile", profile.name},
                            {"profile_version", profile.version},
                            {"unknown", unknownName(unknown)}});
}

Result<Response> listProfiles(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const auto all, call.atlas.profiles());
  Json items = Json::array();
  for (const storage::NamedProfile& p : all) items.push_back(profileJson(p));
  return jsonResponse(200, {{"profiles", std::move(items)}});
}

Result<Response> getProfile(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const storage::NamedProfile p, call.atlas.profile(call.captures.at(0)));
  return jsonResponse(200, profileJson(p));
}

Result<Response> putProfile(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  const std::string& name = call.captures.at(0);
  TA_RETURN_IF_ERROR(traverse::validateProfileName(name, "name"));
  TA_ASSIGN_OR_RETURN(const Json body, parseJsonBody(call.request, kMaxProfileBodyBytes));
  TA_ASSIGN_OR_RETURN(const traverse::RoverProfile profile, profileFromJson(body));
  if (const auto it = body.find("name"); it != body.end() && *it != name)
    return Error::invalid("name", "differs from the path's " + quoteInput(name));
  TA_ASSIGN_OR_RETURN(const storage::NamedProfile stored, call.atlas.setProfile(name, profile));
  return jsonResponse(200, profileJson(stored));
}

// 204; 404 (field profile) when not stored, 409 for the shipped default.
Result<Response> deleteProfile(const Call& call) {
  TA_RETURN_IF_ERROR(call.query.allowOnly({}));
  TA_ASSIGN_OR_RETURN(const storage::NamedProfile gone,
                      call.atlas.deleteProfile(call.captures.at(0)));
  Response r;
  r.status = 204;
  return r;
}

}  // namespace ta::api
