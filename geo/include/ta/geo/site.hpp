#pragma once
// The site on its body: where the site frame W sits (the anchor), which CRS
// the atlas speaks to GIS tools, and every coordinate transform between W
// and a real CRS. PROJ does all of it (its IAU_2015 codes for Mars and the
// Moon, EPSG for Earth); PROJ types stay in src/.
//
// W is the plane tangent to the body at the anchor: x east, y north, metres.
// Its real-world form is an orthographic projection of the body's
// geographic CRS centred on the anchor's latitude and longitude, easting and
// northing in metres (false easting and northing 0): a point of W at (x, y)
// is the ground point whose orthographic coordinates are (x, y). Heights stay
// W's z (metres above the site origin, which is height_m above the body's
// reference surface).
//
// Bodies and their CRSs. A site's `crs` is a PROJ code whose datum lies on
// the site's body: for Mars and the Moon an IAU_2015 code (geographic, e.g.
// IAU_2015:49900 on Mars, IAU_2015:30100 on the Moon, or a projected one of
// theirs), for Earth an EPSG code (EPSG:4326, or a projected code such as a
// UTM zone). Its geographic CRS (the code itself, or a projected code's base)
// is the "site geographic CRS" that OGC answers default to on Mars and the
// Moon.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "ta/core/result.hpp"

namespace ta::geo {

// Where the site frame W sits on its body, so every output can be
// georeferenced. `body` is "Mars", "Moon" or "Earth"; `crs` a PROJ code on it.
struct SiteAnchor {
  std::string name = "site";
  std::string body = "Mars";
  double latitude_deg = 0;   // of W's origin, planetocentric (geodetic on Earth)
  double longitude_deg = 0;  // east-positive
  double height_m = 0;       // above the body's reference surface
  std::string crs = "IAU_2015:49900";
};

enum class Body { kMars, kMoon, kEarth };

// "Mars", "Moon" or "Earth" (exactly; the names sites are stored with).
// Errors: kInvalid at `where` naming the three.
Result<Body> parseBody(std::string_view name, const std::string& where);
const char* bodyName(Body body);

// The geographic CRS a site on `body` gets when none is given:
// IAU_2015:49900 (Mars), IAU_2015:30100 (Moon), EPSG:4326 (Earth).
const char* defaultCrsOf(Body body);

// What PROJ says about a site's CRS code.
struct CrsInfo {
  std::string code;             // as given, upper-cased authority: "IAU_2015:49900"
  std::string name;             // PROJ's name: "Mars (2015) - Sphere / Ocentric"
  bool projected = false;       // a projected CRS (else geographic 2D)
  std::string geographic;       // the geographic CRS: `code`, or a projected code's base
  std::string geographic_name;  // its name
  std::string celestial_body;   // PROJ's name of the body: "Mars", "Moon", "Earth"
  // The CRS's axes in order, as PROJ abbreviates them ("Lat", "Lon"; "E",
  // "N"), with their units ("degree", "metre").
  std::vector<std::string> axes;
  std::vector<std::string> axis_units;
};

// Looks `code` up in PROJ's database ("AUTHORITY:CODE", authority IAU_2015
// or EPSG) and checks it lies on `body`; answers are remembered per thread
// (PROJ's database does not change under a running process). Errors: kInvalid at `where` for a
// malformed code, one PROJ does not know, one that is neither geographic 2D
// nor projected, and one of another body (naming both bodies and the code
// to use instead).
Result<CrsInfo> lookUpCrs(std::string_view code, Body body, const std::string& where);

// Every field of `site` checked (name 1-200 characters; body one of three;
// latitude within [-90, 90], longitude within [-180, 360], height finite;
// crs through lookUpCrs). Errors: kInvalid at "site.<field>".
Status validateSite(const SiteAnchor& site);

// W as a CRS (above): a PROJ-made projected CRS, orthographic about the
// anchor on the site CRS's geographic CRS, as WKT (WKT2:2019, which GDAL and
// QGIS read). Errors: those of validateSite; kInternal when PROJ fails.
Result<std::string> siteFrameWkt(const SiteAnchor& site);

// The same as WKT1 as GDAL writes it, for formats that hold WKT1 (GeoTIFF
// keys are made from it by GDAL either way).
Result<std::string> siteFrameWkt1(const SiteAnchor& site);

// The same as a PROJ string ("+proj=ortho +lat_0=... +lon_0=... +R=..."), for
// clients that read only that (PostGIS's spatial_ref_sys.proj4text): it
// drops the names and authority codes the WKT keeps. Errors: those of
// siteFrameWkt.
Result<std::string> siteFrameProj4(const SiteAnchor& site);

// Points between W (x, y metres) and one CRS, both ways. The other CRS's
// coordinates come in its own axis order as its authority defines it
// (EPSG:4326 and the IAU_2015 geographic CRSs: latitude, longitude; OGC:CRS84:
// longitude, latitude; projected: as defined, usually easting, northing).
// Not thread-safe: one per thread (each holds its own PROJ context).
// The site CRS near the anchor as an affine map, for a readout that cannot
// run PROJ (the web viewer): crs = origin + x * d_dx + y * d_dy for W's
// (x, y), in the CRS's axis order. PROJ's central differences over +-50 m
// at W's origin; over a site a few hundred metres across the map is off by
// under a millimetre per 100 m (the orthographic view bends that little).
struct LinearReadout {
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  Eigen::Vector2d d_dx = Eigen::Vector2d::Zero();
  Eigen::Vector2d d_dy = Eigen::Vector2d::Zero();
};
class SiteTransform;
Result<LinearReadout> linearReadout(const SiteTransform& transform);

// SiteTransform::create's transform, shared from a small per-thread cache
// keyed by every field of `site` and the code (a request answers from it
// without opening PROJ's database again). The transform is this thread's:
// use it on this thread only. Errors: those of create.
Result<std::shared_ptr<const SiteTransform>> sharedTransform(const SiteAnchor& site,
                                                             std::string_view crs_code,
                                                             const std::string& where);

// The body-fixed geocentric frame B of the site's body (metres from the
// body's centre, +z through the north pole, +x through longitude 0):
// EPSG:4978 on Earth; on Mars and the Moon the geocentric CRS PROJ makes on
// the datum of the site's IAU_2015 geographic CRS (PROJ has no code of its
// own for it), the body-fixed frame of IAU_2015.
//
// bodyFixedPoint: where the point of W at p_w lands in B, through PROJ: W's
// (x, y) on its orthographic CRS at ellipsoidal height z + height_m, to B.
// Errors: those of validateSite; kInvalid at "site" for a point past the
// horizon of the anchor's orthographic view; kInternal when PROJ fails.
Result<Eigen::Vector3d> bodyFixedPoint(const SiteAnchor& site, const Eigen::Vector3d& p_w);

// W's tangent frame in B, as the 4x4 map T_BW (column vectors: p_B = T_BW *
// [p_w; 1]), all from PROJ by central differences of bodyFixedPoint over
// +-1 m at W's origin: its translation is bodyFixedPoint of the origin, its
// third column the unit up at the anchor, its first two east and north as
// long as PROJ makes a metre of W's x and y there. W's x and y are
// orthographic on the body's reference surface, so at the anchor's height h
// they span (R + h) / R of a metre (0.99924 on Mars at -2569 m; R the body's
// radius): the map is a rotation and that scale, not a rotation alone. Over
// a site it matches bodyFixedPoint within about d^2 / 2R of height at ground
// distance d from the anchor (0.3 mm at 47 m on Mars, 15 cm at 1 km).
// Errors: those of bodyFixedPoint.
Result<Eigen::Matrix4d> siteToBodyFixed(const SiteAnchor& site);

class SiteTransform {
 public:
  // `crs_code` is any code PROJ knows on the site's body ("OGC:CRS84" on
  // Earth too). Errors: those of validateSite; kInvalid at `where` for a CRS
  // PROJ does not know or of another body; kInternal when PROJ finds no
  // transform.
  static Result<SiteTransform> create(const SiteAnchor& site, std::string_view crs_code,
                                      const std::string& where);
  SiteTransform(SiteTransform&&) noexcept;
  SiteTransform& operator=(SiteTransform&&) noexcept;
  ~SiteTransform();

  // W -> the CRS. Errors: kInvalid at `where` when the point has no image
  // (past the horizon of the anchor's orthographic view).
  Result<Eigen::Vector2d> fromSite(const Eigen::Vector2d& xy_w, const std::string& where) const;
  // The CRS -> W. Errors: kInvalid at `where` for a point PROJ cannot map
  // (the far side of the body, a latitude past 90).
  Result<Eigen::Vector2d> toSite(const Eigen::Vector2d& crs_xy, const std::string& where) const;

 private:
  struct Impl;
  explicit SiteTransform(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ta::geo
