#include "site_srs.hpp"

#include <cstdint>
#include <string>

#include "hash.hpp"

namespace ta::storage {
namespace {

// pg_advisory_xact_lock's key for spatial_ref_sys writes: "taatlsrs" as a
// big-endian int64, beside pg_schema.cpp's "taatlas1". Several atlasd
// opening one atlas at once would otherwise pick the same free SRID.
constexpr const char* kSrsLock = "8386091133804180083";

// spatial_ref_sys.srtext and proj4text are varchar(2048).
constexpr std::size_t kMaxSrsText = 2048;

constexpr int kSridCount = kSiteSridLast - kSiteSridFirst + 1;

}  // namespace

int preferredSiteSrid(std::string_view wkt) {
  const Sha256Digest d = sha256(wkt);
  std::uint64_t h = 0;
  for (int i = 0; i < 8; ++i) h = (h << 8) | d[static_cast<std::size_t>(i)];
  return kSiteSridFirst + static_cast<int>(h % static_cast<std::uint64_t>(kSridCount));
}

Result<int> publishSiteSrs(Database& db, const std::optional<geo::SiteAnchor>& site) {
  TA_RETURN_IF_ERROR(
      db.exec(std::string("SELECT pg_advisory_xact_lock(") + kSrsLock + ")", "spatial_ref_sys"));
  int srid = 0;
  if (site) {
    TA_ASSIGN_OR_RETURN(const std::string wkt, geo::siteFrameWkt1(*site));
    TA_ASSIGN_OR_RETURN(const std::string proj4, geo::siteFrameProj4(*site));
    if (wkt.size() > kMaxSrsText || proj4.size() > kMaxSrsText) {
      return Error::internal("spatial_ref_sys",
                             "the site frame's WKT (" + std::to_string(wkt.size()) +
                                 " characters) or PROJ string (" + std::to_string(proj4.size()) +
                                 ") is longer than spatial_ref_sys holds (2048)");
    }
    TA_ASSIGN_OR_RETURN(Query find,
                        db.prepare("SELECT srtext FROM spatial_ref_sys WHERE srid = ?"));
    const int first = preferredSiteSrid(wkt);
    for (int k = 0; k < kSridCount && srid == 0; ++k) {
      const int candidate = kSiteSridFirst + (first - kSiteSridFirst + k) % kSridCount;
      find->reset();
      find->bind(1, std::int64_t{candidate});
      TA_ASSIGN_OR_RETURN(const bool taken, find->step());
      if (taken) {
        // Ours from an earlier set (or the same definition from elsewhere).
        if (!find->columnIsNull(0) && find->columnText(0) == wkt) srid = candidate;
        continue;
      }
      // No auth_name: PostGIS and GDAL then read srtext (an authority they do
      // not know would be tried first and fail).
      TA_ASSIGN_OR_RETURN(Query insert, db.prepare("INSERT INTO spatial_ref_sys (srid, srtext, "
                                                   "proj4text) VALUES (?, ?, ?)"));
      insert->bind(1, std::int64_t{candidate}).bind(2, wkt).bind(3, proj4);
      if (auto st = insert->run(); !st.ok()) {
        // PostGIS grants only SELECT on spatial_ref_sys to everyone.
        if (st.error().detail.find("SQLSTATE 42501") == std::string::npos) return st.error();
        return Error::io("spatial_ref_sys",
                         "the atlas's database role may not add the site frame's CRS to "
                         "spatial_ref_sys (GRANT INSERT ON spatial_ref_sys TO it, or set the site "
                         "as a role that may): " +
                             st.error().detail);
      }
      srid = candidate;
    }
    if (srid == 0) {
      return Error::internal("spatial_ref_sys",
                             "every SRID of 900000-998999 holds another definition");
    }
  }
  TA_ASSIGN_OR_RETURN(Query view,
                      db.prepare("SELECT ta_submap_footprints_srid(CAST(? AS integer))"));
  view->bind(1, std::int64_t{srid});
  TA_RETURN_IF_ERROR(view->step());  // one row, of type void
  return srid;
}

}  // namespace ta::storage
