// `atlas site set|show --db ATLAS`: where the site frame W sits on its body
// and which CRS every output speaks (geo/site.hpp). Setting it replaces the
// anchor in one transaction; PROJ checks the CRS against the body first, so
// a refused anchor changes nothing.

#include "ta/geo/site.hpp"

#include <cstdio>
#include <memory>
#include <string>

#include "command.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

struct SiteSetOptions {
  std::string db;
  std::string name = "site";
  std::string body;
  double latitude_deg = 0;
  double longitude_deg = 0;
  double height_m = 0;
  std::string crs;  // empty: the body's geographic CRS
};

struct SiteShowOptions {
  std::string db;
};

// Field names of the anchor as CLI flags, so errors name what was typed.
Error asFlag(Error e) {
  static const std::pair<const char*, const char*> kFlags[] = {
      {"site.name", "--name"},        {"site.body", "--body"},
      {"site.latitude_deg", "--lat"}, {"site.longitude_deg", "--lon"},
      {"site.height_m", "--height"},  {"site.crs", "--crs"}};
  for (const auto& [field, flag] : kFlags) {
    if (e.where == field) e.where = flag;
  }
  return e;
}

Result<geo::SiteAnchor> anchorOf(const SiteSetOptions& o) {
  TA_ASSIGN_OR_RETURN(const geo::Body body, geo::parseBody(o.body, "--body"));
  geo::SiteAnchor site;
  site.name = o.name;
  site.body = geo::bodyName(body);
  site.latitude_deg = o.latitude_deg;
  site.longitude_deg = o.longitude_deg;
  site.height_m = o.height_m;
  site.crs = o.crs.empty() ? geo::defaultCrsOf(body) : o.crs;
  if (auto st = geo::validateSite(site); !st.ok()) return asFlag(st.error());
  // Stored as PROJ spells the authority (IAU_2015:..., EPSG:...).
  TA_ASSIGN_OR_RETURN(const auto info, geo::lookUpCrs(site.crs, body, "--crs"));
  site.crs = info.code;
  return site;
}

void printSite(const geo::SiteAnchor& s) {
  std::printf(
      "site: %s\nbody: %s\nlatitude_deg: %.9g\nlongitude_deg: %.9g\nheight_m: %.6g\ncrs: %s\n",
      s.name.c_str(), s.body.c_str(), s.latitude_deg, s.longitude_deg, s.height_m, s.crs.c_str());
}

int runSiteSet(const SiteSetOptions& o) {
  auto site = anchorOf(o);
  if (!site.ok()) return reportError(site.error());
  auto atlas = storage::Atlas::open(o.db, {.create = false});
  if (!atlas.ok()) return reportError(atlas.error());
  if (auto st = (*atlas)->setSite(*site); !st.ok()) return reportError(asFlag(st.error()));
  printSite(*site);
  // On PostgreSQL, where GIS clients find W (0 on SQLite: nothing to show).
  auto srid = (*atlas)->publishSiteCrs();
  if (!srid.ok()) return reportError(srid.error());
  if (*srid != 0) std::printf("srid: %d (spatial_ref_sys, the view submap_footprints)\n", *srid);
  return 0;
}

int runSiteShow(const SiteShowOptions& o) {
  auto atlas = storage::Atlas::open(o.db, {.create = false, .read_only = true});
  if (!atlas.ok()) return reportError(atlas.error());
  auto site = (*atlas)->site();
  if (!site.ok()) return reportError(site.error());
  if (!*site) {
    std::printf("site: none\n");
    return 0;
  }
  printSite(**site);
  return 0;
}

}  // namespace

void addSiteCommand(CLI::App& root, CommandRunner& runner) {
  CLI::App* app = root.add_subcommand(
      "site", "Where the site frame W sits on its body, and the CRS every output carries");
  app->require_subcommand(1);

  auto o = std::make_shared<SiteSetOptions>();
  CLI::App* set = app->add_subcommand(
      "set",
      "Anchor W's origin on its body (replaces any anchor). W is the plane tangent there: x "
      "east, y north, metres (an orthographic projection about the anchor)");
  set->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
  set->add_option("--body", o->body, "Mars, Moon or Earth")->type_name("BODY")->required();
  FlagTable flags;
  addNumber(*set, flags, "--lat", "latitude_deg", o->latitude_deg,
            "Latitude of W's origin, degrees (planetocentric; geodetic on Earth)")
      ->required();
  addNumber(*set, flags, "--lon", "longitude_deg", o->longitude_deg,
            "Longitude of W's origin, degrees east")
      ->required();
  addNumber(*set, flags, "--height", "height_m", o->height_m,
            "Height of W's origin above the body's reference surface, metres")
      ->required();
  set->add_option("--crs", o->crs,
                  "The site's CRS, a PROJ code of that body: IAU_2015:49900 (Mars, the "
                  "default there), IAU_2015:30100 (Moon), EPSG:4326 (Earth) or a projected code")
      ->type_name("CODE");
  set->add_option("--name", o->name, "The site's name")->capture_default_str();
  set->callback([o, &runner] { runner = [o] { return runSiteSet(*o); }; });

  auto s = std::make_shared<SiteShowOptions>();
  CLI::App* show = app->add_subcommand("show", "The site anchor, or 'site: none'");
  show->add_option("--db", s->db, "The atlas file")->type_name("ATLAS")->required();
  show->callback([s, &runner] { runner = [s] { return runSiteShow(*s); }; });
}

}  // namespace ta::tools
