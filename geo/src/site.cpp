#include "ta/geo/site.hpp"

#include <proj.h>
// The CRS builders (orthographic conversion, projected CRS, 2D CS): PROJ
// calls this header experimental, but they have been stable since PROJ 6.
#include <proj_experimental.h>

#include <Eigen/Geometry>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include "ta/core/number_text.hpp"

namespace ta::geo {
namespace {

struct ContextFree {
  void operator()(PJ_CONTEXT* c) const { proj_context_destroy(c); }
};
struct PjFree {
  void operator()(PJ* p) const { proj_destroy(p); }
};
using ContextPtr = std::unique_ptr<PJ_CONTEXT, ContextFree>;
using PjPtr = std::unique_ptr<PJ, PjFree>;

// A context of our own per use: PROJ contexts are not shared across threads,
// and ours never reach the network or print to stderr.
ContextPtr newContext() {
  ContextPtr ctx(proj_context_create());
  if (ctx) {
    proj_log_level(ctx.get(), PJ_LOG_NONE);
    proj_context_set_enable_network(ctx.get(), 0);
  }
  return ctx;
}

std::string lastProjError(PJ_CONTEXT* ctx) {
  const char* msg = proj_context_errno_string(ctx, proj_context_errno(ctx));
  return msg != nullptr ? msg : "unknown PROJ error";
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

struct Code {
  std::string authority;  // upper-cased
  std::string code;
};

// "AUTH:CODE" with the authorities a site may use; OGC (CRS84) only where
// `allow_ogc` (a transform target, never a site's own CRS).
Result<Code> splitCode(std::string_view text, bool allow_ogc, const std::string& where) {
  const auto colon = text.find(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 == text.size() ||
      text.size() > 64) {
    return Error::invalid(where,
                          "expected AUTHORITY:CODE (e.g. IAU_2015:49900 or EPSG:4326), got '" +
                              std::string(text.substr(0, 64)) + "'");
  }
  Code c;
  for (const char ch : text.substr(0, colon))
    c.authority += static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  c.code = std::string(text.substr(colon + 1));
  for (const char ch : c.code) {
    if (!std::isalnum(static_cast<unsigned char>(ch))) {
      return Error::invalid(where, "the code after ':' must be letters and digits, got '" +
                                       std::string(text.substr(0, 64)) + "'");
    }
  }
  const bool known =
      c.authority == "IAU_2015" || c.authority == "EPSG" || (allow_ogc && c.authority == "OGC");
  if (!known) {
    return Error::invalid(where, "authority '" + c.authority +
                                     "' is not one a site uses: IAU_2015 (Mars, Moon) or EPSG "
                                     "(Earth)");
  }
  return c;
}

struct Looked {
  PjPtr crs;
  CrsInfo info;
};

std::string codeOf(PJ* obj) {
  const char* auth = proj_get_id_auth_name(obj, 0);
  const char* code = proj_get_id_code(obj, 0);
  if (auth == nullptr || code == nullptr) return {};
  return std::string(auth) + ":" + code;
}

Result<Looked> lookUp(PJ_CONTEXT* ctx, std::string_view text, Body body, bool allow_ogc,
                      const std::string& where) {
  TA_ASSIGN_OR_RETURN(const Code c, splitCode(text, allow_ogc, where));
  const std::string code = c.authority + ":" + c.code;
  PjPtr crs(proj_create_from_database(ctx, c.authority.c_str(), c.code.c_str(), PJ_CATEGORY_CRS, 0,
                                      nullptr));
  if (!crs) return Error::invalid(where, "PROJ knows no CRS " + code);
  Looked out;
  out.info.code = code;
  const char* name = proj_get_name(crs.get());
  out.info.name = name != nullptr ? name : code;
  const PJ_TYPE type = proj_get_type(crs.get());
  if (type == PJ_TYPE_PROJECTED_CRS) {
    out.info.projected = true;
    PjPtr base(proj_crs_get_geodetic_crs(ctx, crs.get()));
    if (!base) return Error::invalid(where, code + " has no geographic base CRS");
    out.info.geographic = codeOf(base.get());
    const char* base_name = proj_get_name(base.get());
    out.info.geographic_name = base_name != nullptr ? base_name : out.info.geographic;
    if (out.info.geographic.empty() || proj_get_type(base.get()) != PJ_TYPE_GEOGRAPHIC_2D_CRS) {
      return Error::invalid(where, code + "'s base is not a geographic 2D CRS with a code");
    }
  } else if (type == PJ_TYPE_GEOGRAPHIC_2D_CRS) {
    out.info.geographic = code;
    out.info.geographic_name = out.info.name;
  } else {
    return Error::invalid(
        where, code + " (" + out.info.name + ") is neither a geographic 2D nor a projected CRS");
  }
  PjPtr ellipsoid(proj_get_ellipsoid(ctx, crs.get()));
  const char* celestial = ellipsoid ? proj_get_celestial_body_name(ctx, ellipsoid.get()) : nullptr;
  out.info.celestial_body = celestial != nullptr ? celestial : "unknown";
  if (out.info.celestial_body != bodyName(body)) {
    return Error::invalid(where, code + " (" + out.info.name + ") is a CRS of " +
                                     out.info.celestial_body + ", not of the site's body " +
                                     bodyName(body) + " (use e.g. " + defaultCrsOf(body) + ")");
  }
  if (PjPtr cs(proj_crs_get_coordinate_system(ctx, crs.get())); cs) {
    const int n = proj_cs_get_axis_count(ctx, cs.get());
    for (int i = 0; i < n; ++i) {
      const char* abbrev = nullptr;
      const char* unit = nullptr;
      if (proj_cs_get_axis_info(ctx, cs.get(), i, nullptr, &abbrev, nullptr, nullptr, &unit,
                                nullptr, nullptr)) {
        out.info.axes.emplace_back(abbrev != nullptr ? abbrev : "?");
        out.info.axis_units.emplace_back(unit != nullptr ? unit : "?");
      }
    }
  }
  out.crs = std::move(crs);
  return out;
}

// W's CRS (site.hpp): orthographic about the anchor on the geographic CRS.
Result<PjPtr> siteFrameCrs(PJ_CONTEXT* ctx, const SiteAnchor& site) {
  TA_RETURN_IF_ERROR(validateSite(site));
  TA_ASSIGN_OR_RETURN(const Body body, parseBody(site.body, "site.body"));
  TA_ASSIGN_OR_RETURN(Looked site_crs, lookUp(ctx, site.crs, body, false, "site.crs"));
  TA_ASSIGN_OR_RETURN(Looked geographic,
                      lookUp(ctx, site_crs.info.geographic, body, false, "site.crs"));
  PjPtr conversion(proj_create_conversion_orthographic(ctx, site.latitude_deg, site.longitude_deg,
                                                       0, 0, "degree", 0.0174532925199433, "metre",
                                                       1.0));
  PjPtr cs(proj_create_cartesian_2D_cs(ctx, PJ_CART2D_EASTING_NORTHING, "metre", 1.0));
  if (!conversion || !cs) return Error::internal("site.crs", lastProjError(ctx));
  const std::string name = site.name + " site frame W (orthographic about " +
                           number(site.latitude_deg) + ", " + number(site.longitude_deg) + " on " +
                           geographic.info.name + ")";
  PjPtr projected(proj_create_projected_crs(ctx, name.c_str(), geographic.crs.get(),
                                            conversion.get(), cs.get()));
  if (!projected) return Error::internal("site.crs", lastProjError(ctx));
  return projected;
}

Result<std::string> wktOf(const SiteAnchor& site, PJ_WKT_TYPE type) {
  ContextPtr ctx = newContext();
  if (!ctx) return Error::internal("site.crs", "cannot make a PROJ context");
  TA_ASSIGN_OR_RETURN(PjPtr crs, siteFrameCrs(ctx.get(), site));
  const char* wkt = proj_as_wkt(ctx.get(), crs.get(), type, nullptr);
  if (wkt == nullptr) return Error::internal("site.crs", lastProjError(ctx.get()));
  return std::string(wkt);
}

}  // namespace

Result<Body> parseBody(std::string_view name, const std::string& where) {
  if (name == "Mars") return Body::kMars;
  if (name == "Moon") return Body::kMoon;
  if (name == "Earth") return Body::kEarth;
  return Error::invalid(
      where, "must be Mars, Moon or Earth, got '" + std::string(name.substr(0, 60)) + "'");
}

const char* bodyName(Body body) {
  switch (body) {
    case Body::kMars:
      return "Mars";
    case Body::kMoon:
      return "Moon";
    case Body::kEarth:
      return "Earth";
  }
  return "Mars";
}

const char* defaultCrsOf(Body body) {
  switch (body) {
    case Body::kMars:
      return "IAU_2015:49900";
    case Body::kMoon:
      return "IAU_2015:30100";
    case Body::kEarth:
      return "EPSG:4326";
  }
  return "IAU_2015:49900";
}

Result<CrsInfo> lookUpCrs(std::string_view code, Body body, const std::string& where) {
  // Found codes only: a refusal names `where`, which differs between callers.
  thread_local std::map<std::string, CrsInfo> found;
  const std::string key = std::string(bodyName(body)) + "|" + std::string(code);
  if (const auto it = found.find(key); it != found.end()) return it->second;
  ContextPtr ctx = newContext();
  if (!ctx) return Error::internal(where, "cannot make a PROJ context");
  TA_ASSIGN_OR_RETURN(Looked looked, lookUp(ctx.get(), code, body, false, where));
  if (found.size() >= 64) found.clear();
  found.emplace(key, looked.info);
  return std::move(looked.info);
}

Result<std::shared_ptr<const SiteTransform>> sharedTransform(const SiteAnchor& site,
                                                             std::string_view crs_code,
                                                             const std::string& where) {
  thread_local std::vector<std::pair<std::string, std::shared_ptr<const SiteTransform>>> cache;
  const std::string key = site.name + "|" + site.body + "|" + exactNumber(site.latitude_deg) + "|" +
                          exactNumber(site.longitude_deg) + "|" + exactNumber(site.height_m) + "|" +
                          site.crs + "|" + std::string(crs_code);
  for (const auto& [k, t] : cache) {
    if (k == key) return t;
  }
  TA_ASSIGN_OR_RETURN(SiteTransform made, SiteTransform::create(site, crs_code, where));
  auto shared = std::make_shared<const SiteTransform>(std::move(made));
  if (cache.size() >= 8) cache.erase(cache.begin());
  cache.emplace_back(key, shared);
  return shared;
}

Status validateSite(const SiteAnchor& s) {
  if (s.name.empty() || s.name.size() > 200)
    return Error::invalid("site.name", "must be 1 to 200 characters");
  for (const char c : s.name) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      return Error::invalid("site.name", "must not hold control characters");
  }
  TA_ASSIGN_OR_RETURN(const Body body, parseBody(s.body, "site.body"));
  if (!std::isfinite(s.latitude_deg) || std::abs(s.latitude_deg) > 90)
    return Error::invalid("site.latitude_deg", "must be within [-90, 90]");
  if (!std::isfinite(s.longitude_deg) || s.longitude_deg < -180 || s.longitude_deg > 360)
    return Error::invalid("site.longitude_deg", "must be within [-180, 360] (east-positive)");
  if (!std::isfinite(s.height_m) || std::abs(s.height_m) > 1e5)
    return Error::invalid("site.height_m",
                          "must be finite, within 100 km of the reference surface");
  TA_RETURN_IF_ERROR(lookUpCrs(s.crs, body, "site.crs"));
  return {};
}

Result<std::string> siteFrameWkt(const SiteAnchor& site) {
  return wktOf(site, PJ_WKT2_2019);
}

Result<std::string> siteFrameWkt1(const SiteAnchor& site) {
  return wktOf(site, PJ_WKT1_GDAL);
}

Result<std::string> siteFrameProj4(const SiteAnchor& site) {
  ContextPtr ctx = newContext();
  if (!ctx) return Error::internal("site.crs", "cannot make a PROJ context");
  TA_ASSIGN_OR_RETURN(PjPtr crs, siteFrameCrs(ctx.get(), site));
  const char* text = proj_as_proj_string(ctx.get(), crs.get(), PJ_PROJ_4, nullptr);
  if (text == nullptr) return Error::internal("site.crs", lastProjError(ctx.get()));
  return std::string(text);
}

struct SiteTransform::Impl {
  ContextPtr ctx;
  PjPtr transform;
};

SiteTransform::SiteTransform(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SiteTransform::SiteTransform(SiteTransform&&) noexcept = default;
SiteTransform& SiteTransform::operator=(SiteTransform&&) noexcept = default;
SiteTransform::~SiteTransform() {
  // The transform before its context.
  if (impl_) impl_->transform.reset();
}

Result<SiteTransform> SiteTransform::create(const SiteAnchor& site, std::string_view crs_code,
                                            const std::string& where) {
  auto impl = std::make_unique<Impl>();
  impl->ctx = newContext();
  if (!impl->ctx) return Error::internal(where, "cannot make a PROJ context");
  PJ_CONTEXT* ctx = impl->ctx.get();
  TA_ASSIGN_OR_RETURN(PjPtr w, siteFrameCrs(ctx, site));
  TA_ASSIGN_OR_RETURN(const Body body, parseBody(site.body, "site.body"));
  TA_ASSIGN_OR_RETURN(Looked target, lookUp(ctx, crs_code, body, true, where));
  impl->transform.reset(
      proj_create_crs_to_crs_from_pj(ctx, w.get(), target.crs.get(), nullptr, nullptr));
  if (!impl->transform) {
    return Error::internal(where, "PROJ has no transform from the site frame to " +
                                      target.info.code + ": " + lastProjError(ctx));
  }
  return SiteTransform(std::move(impl));
}

namespace {

Result<Eigen::Vector2d> run(PJ* transform, PJ_DIRECTION direction, const Eigen::Vector2d& in,
                            const std::string& where) {
  proj_errno_reset(transform);
  PJ_COORD c = proj_coord(in.x(), in.y(), 0, 0);
  const PJ_COORD out = proj_trans(transform, direction, c);
  if (proj_errno(transform) != 0 || !std::isfinite(out.xy.x) || !std::isfinite(out.xy.y)) {
    return Error::invalid(where, "(" + number(in.x()) + ", " + number(in.y()) +
                                     ") has no image in the other CRS (past the horizon of the "
                                     "site's orthographic view, or off the body)");
  }
  return Eigen::Vector2d(out.xy.x, out.xy.y);
}

}  // namespace

Result<LinearReadout> linearReadout(const SiteTransform& t) {
  constexpr double kStepM = 50;
  LinearReadout r;
  TA_ASSIGN_OR_RETURN(r.origin, t.fromSite({0, 0}, "readout"));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector2d east, t.fromSite({kStepM, 0}, "readout"));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector2d west, t.fromSite({-kStepM, 0}, "readout"));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector2d north, t.fromSite({0, kStepM}, "readout"));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector2d south, t.fromSite({0, -kStepM}, "readout"));
  r.d_dx = (east - west) / (2 * kStepM);
  r.d_dy = (north - south) / (2 * kStepM);
  return r;
}

Result<Eigen::Vector2d> SiteTransform::fromSite(const Eigen::Vector2d& xy_w,
                                                const std::string& where) const {
  return run(impl_->transform.get(), PJ_FWD, xy_w, where);
}

Result<Eigen::Vector2d> SiteTransform::toSite(const Eigen::Vector2d& crs_xy,
                                              const std::string& where) const {
  return run(impl_->transform.get(), PJ_INV, crs_xy, where);
}

namespace {

// W as a 3D CRS (heights ellipsoidal) to the body-fixed geocentric CRS B
// (site.hpp), on `ctx`.
Result<PjPtr> siteToBodyFixedTransform(PJ_CONTEXT* ctx, const SiteAnchor& site) {
  TA_ASSIGN_OR_RETURN(PjPtr w, siteFrameCrs(ctx, site));
  TA_ASSIGN_OR_RETURN(const Body body, parseBody(site.body, "site.body"));
  PjPtr w3(proj_crs_promote_to_3D(ctx, nullptr, w.get()));
  if (!w3) return Error::internal("site", "PROJ cannot make W 3D: " + lastProjError(ctx));
  PjPtr geocentric;
  if (body == Body::kEarth) {
    geocentric.reset(proj_create_from_database(ctx, "EPSG", "4978", PJ_CATEGORY_CRS, 0, nullptr));
  } else {
    TA_ASSIGN_OR_RETURN(Looked site_crs, lookUp(ctx, site.crs, body, false, "site.crs"));
    TA_ASSIGN_OR_RETURN(Looked geographic,
                        lookUp(ctx, site_crs.info.geographic, body, false, "site.crs"));
    PjPtr datum(proj_crs_get_datum(ctx, geographic.crs.get()));
    if (!datum) return Error::internal("site", "PROJ gives no datum: " + lastProjError(ctx));
    const std::string name = geographic.info.name + " / body-fixed geocentric";
    geocentric.reset(
        proj_create_geocentric_crs_from_datum(ctx, name.c_str(), datum.get(), "metre", 1.0));
  }
  if (!geocentric) {
    return Error::internal("site", "PROJ cannot make the geocentric CRS: " + lastProjError(ctx));
  }
  PjPtr transform(
      proj_create_crs_to_crs_from_pj(ctx, w3.get(), geocentric.get(), nullptr, nullptr));
  if (!transform) {
    return Error::internal(
        "site", "PROJ has no transform from W to the body-fixed frame: " + lastProjError(ctx));
  }
  return transform;
}

Result<Eigen::Vector3d> runBodyFixed(PJ* transform, const SiteAnchor& site,
                                     const Eigen::Vector3d& p_w) {
  proj_errno_reset(transform);
  const PJ_COORD out =
      proj_trans(transform, PJ_FWD, proj_coord(p_w.x(), p_w.y(), p_w.z() + site.height_m, 0));
  if (proj_errno(transform) != 0 || !std::isfinite(out.xyz.x) || !std::isfinite(out.xyz.y) ||
      !std::isfinite(out.xyz.z)) {
    return Error::invalid("site", "(" + number(p_w.x()) + ", " + number(p_w.y()) +
                                      ") of W has no image on the body (past the horizon of "
                                      "the site's orthographic view)");
  }
  return Eigen::Vector3d(out.xyz.x, out.xyz.y, out.xyz.z);
}

}  // namespace

Result<Eigen::Vector3d> bodyFixedPoint(const SiteAnchor& site, const Eigen::Vector3d& p_w) {
  ContextPtr ctx = newContext();
  if (!ctx) return Error::internal("site", "cannot make a PROJ context");
  TA_ASSIGN_OR_RETURN(PjPtr transform, siteToBodyFixedTransform(ctx.get(), site));
  return runBodyFixed(transform.get(), site, p_w);
}

Result<Eigen::Matrix4d> siteToBodyFixed(const SiteAnchor& site) {
  ContextPtr ctx = newContext();
  if (!ctx) return Error::internal("site", "cannot make a PROJ context");
  TA_ASSIGN_OR_RETURN(PjPtr transform, siteToBodyFixedTransform(ctx.get(), site));
  auto at = [&](double x, double y, double z) {
    return runBodyFixed(transform.get(), site, Eigen::Vector3d(x, y, z));
  };
  TA_ASSIGN_OR_RETURN(const Eigen::Vector3d origin, at(0, 0, 0));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector3d east, at(1, 0, 0));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector3d west, at(-1, 0, 0));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector3d north, at(0, 1, 0));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector3d south, at(0, -1, 0));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector3d up, at(0, 0, 1));
  TA_ASSIGN_OR_RETURN(const Eigen::Vector3d down, at(0, 0, -1));
  // Up first (the unit normal at the anchor); east and north keep the length
  // PROJ gives a metre of W's x and y at the anchor's height (orthographic on
  // the reference surface, so (R + h) / R of a metre), made orthogonal to up
  // and to each other.
  const Eigen::Vector3d u = (up - down).normalized();
  Eigen::Vector3d e = 0.5 * (east - west);
  e -= e.dot(u) * u;
  Eigen::Vector3d n = 0.5 * (north - south);
  n -= n.dot(u) * u;
  n -= n.dot(e) / e.squaredNorm() * e;
  Eigen::Matrix4d T_BW = Eigen::Matrix4d::Identity();
  T_BW.block<3, 1>(0, 0) = e;
  T_BW.block<3, 1>(0, 1) = n;
  T_BW.block<3, 1>(0, 2) = u;
  T_BW.block<3, 1>(0, 3) = origin;
  return T_BW;
}

}  // namespace ta::geo
