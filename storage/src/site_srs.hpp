#pragma once
// The site's projected CRS in PostGIS's spatial_ref_sys (issue 24), so that
// QGIS and GDAL draw submap_footprints (schema/pg/0014) in place: W as PROJ
// writes it (geo::siteFrameWkt1 in srtext, geo::siteFrameProj4 in
// proj4text) under an SRID of PostGIS's user range, and the view's
// footprint column typed with that SRID. PostgreSQL only; SQLite has no
// spatial_ref_sys (its view carries WKT text in W). Private to storage.
//
// The SRID is chosen from the WKT alone: 900000 + (the first 8 bytes of its
// SHA-256, big-endian) mod 99000, stepping up (wrapping within the range)
// past rows that hold another definition. So the same site gets the same
// SRID in every database, setting it again finds its row instead of adding
// one, and a row someone else wrote is never overwritten. Rows of earlier
// sites stay (another atlas in the same database may use one; they cost a
// row each).

#include <optional>
#include <string_view>

#include "database.hpp"
#include "ta/geo/site.hpp"

namespace ta::storage {

inline constexpr int kSiteSridFirst = 900000;
inline constexpr int kSiteSridLast = 998999;

// The SRID the search starts from for `wkt`, in [kSiteSridFirst, kSiteSridLast].
int preferredSiteSrid(std::string_view wkt);

// On the PostgreSQL atlas `db`, inside the caller's transaction (a READ
// COMMITTED one: kRowLocks): takes the transaction-scoped advisory lock that
// every writer of these rows takes, finds or writes the row of `site`'s W
// (none without a site) and gives submap_footprints its SRID. Returns it (0
// without a site). Errors: those of geo::siteFrameWkt1; kIo naming the
// GRANT to make when the role may not insert into spatial_ref_sys (PostGIS
// grants only SELECT); kInternal when the WKT exceeds srtext's 2048
// characters or the range is full; the server's (a dependent object of
// someone else's on the view).
Result<int> publishSiteSrs(Database& db, const std::optional<geo::SiteAnchor>& site);

}  // namespace ta::storage
