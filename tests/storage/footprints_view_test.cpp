// submap_footprints (schema/0014, schema/pg/0014): the submaps as GIS
// clients read them, and on PostgreSQL the site frame's spatial_ref_sys row
// (storage/src/site_srs.hpp) whose SRID the view's geometry carries.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "database.hpp"
#include "site_srs.hpp"
#include "storage/fixtures.hpp"
#include "support/pg_cluster.hpp"
#include "support/temp_dir.hpp"
#include "ta/geo/site.hpp"
#include "ta/meshing/statistics_fields.hpp"

namespace {

using ta::storage::Database;

std::unique_ptr<Database> rawDb(const std::string& where) {
  auto db = Database::open(where, Database::Mode::kReadWrite);
  INFO((db.ok() ? std::string() : db.error().message()));
  REQUIRE(db.ok());
  return std::move(db).value();
}

ta::storage::Query prepared(Database& db, const std::string& sql) {
  auto q = db.prepare(sql);
  INFO(sql << ": " << (q.ok() ? std::string() : q.error().message()));
  REQUIRE(q.ok());
  return std::move(q).value();
}

std::int64_t countOf(Database& db, const std::string& sql) {
  auto q = prepared(db, sql);
  auto row = q->step();
  INFO(sql << ": " << (row.ok() ? std::string() : row.error().message()));
  REQUIRE(row.ok());
  REQUIRE(*row);
  return q->columnInt(0);
}

// The view's columns in order, each with its declared type as the dialect
// names it (SQLite: the column's declared type, empty for an expression;
// PostgreSQL: information_schema's data_type).
std::vector<std::pair<std::string, std::string>> viewColumns(Database& db) {
  const bool pg = db.dialect() == ta::storage::Dialect::kPostgres;
  auto q = prepared(db, pg ? "SELECT column_name::text, data_type::text FROM "
                             "information_schema.columns WHERE table_schema = current_schema() "
                             "AND table_name = 'submap_footprints' ORDER BY ordinal_position"
                           : "SELECT name, type FROM pragma_table_info('submap_footprints') "
                             "ORDER BY cid");
  std::vector<std::pair<std::string, std::string>> out;
  REQUIRE(ta::storage::forEachRow(q, [&](ta::storage::Statement& st) {
            out.emplace_back(st.columnText(0), st.columnText(1));
          }).ok());
  return out;
}

// The numbers of a WKT text, in order.
std::vector<double> wktNumbers(const std::string& wkt) {
  std::vector<double> out;
  const char* p = wkt.c_str();
  while (*p != '\0') {
    if ((*p >= '0' && *p <= '9') || *p == '-' || *p == '.') {
      char* end = nullptr;
      out.push_back(std::strtod(p, &end));
      p = end;
    } else {
      ++p;
    }
  }
  return out;
}

ta::geo::SiteAnchor marsSite(double latitude_deg = -4.59, double longitude_deg = 137.44) {
  ta::geo::SiteAnchor s;
  s.name = "Gale";
  s.body = "Mars";
  s.latitude_deg = latitude_deg;
  s.longitude_deg = longitude_deg;
  s.height_m = -4500;
  s.crs = "IAU_2015:49900";
  return s;
}

}  // namespace

TEST_CASE(
    "submap_footprints lists every submap with each statistic as a typed column, its class and "
    "its footprint",
    "[backends]") {
  ta::test::TempDir dir;
  const std::string where = ta::test::atlasWhere((dir.path() / "a.db").string());
  auto atlas = ta::storage::Atlas::open(where);
  REQUIRE(atlas.ok());
  const auto a = ta::test::addSquare(**atlas, 1, ta::test::poseAt(3.25, -4.5), 2.0);
  const auto b = ta::test::addSquare(**atlas, 2, ta::test::poseAt(10.1, 7.3, 0.5, 0.4), 1.5);
  auto db = rawDb(where);
  const bool pg = db->dialect() == ta::storage::Dialect::kPostgres;

  CHECK(countOf(*db, "SELECT count(*) FROM submap_footprints") == 2);
  const auto columns = viewColumns(*db);
  std::map<std::string, std::string> type_of(columns.begin(), columns.end());
  // Every scalar statistic, by the one table of their names: a statistic
  // added to kStatisticFields without its column in both views fails here.
  for (const auto& field : ta::meshing::kStatisticFields) {
    const std::string name(field.name);
    INFO("statistic " << name);
    REQUIRE(type_of.count(name) == 1);
    CHECK(type_of[name] == (pg ? "double precision" : "REAL"));
  }
  for (const char* name : {"input_points", "retained_points", "vertices_full", "triangles_full",
                           "vertices", "triangles", "version", "captured_at_ms"}) {
    INFO(name);
    CHECK(type_of[name] == (pg ? "bigint" : "INTEGER"));
  }
  CHECK(type_of["class"] == (pg ? "text" : "TEXT"));
  CHECK(type_of["captured_at"] == (pg ? "timestamp with time zone" : ""));
  CHECK(type_of["footprint"] == (pg ? "USER-DEFINED" : ""));
  CHECK(columns.front().first == "id");
  CHECK(columns.back().first == "footprint");

  for (const auto& record : {a, b}) {
    INFO("submap " << record.id.value);
    for (const auto& field : ta::meshing::kStatisticFields) {
      auto q = prepared(
          *db, "SELECT " + std::string(field.name) + " FROM submap_footprints WHERE id = ?");
      q->bind(1, record.id.value);
      REQUIRE(*q->step());
      CHECK(q->columnDouble(0) == record.statistics.*field.member);
    }
    auto q = prepared(*db, std::string("SELECT scan_id, rover_id, version, triangles, ") +
                               (pg ? "ST_AsText(footprint), ST_SRID(footprint)" : "footprint, 0") +
                               " FROM submap_footprints WHERE id = ?");
    q->bind(1, record.id.value);
    REQUIRE(*q->step());
    CHECK(q->columnText(0) == record.scan_id.str());
    CHECK(q->columnText(1) == record.rover_id);
    CHECK(q->columnInt(2) == record.version);
    CHECK(q->columnInt(3) == static_cast<std::int64_t>(record.counts.triangles));
    // The W box's rectangle, in ST_MakeEnvelope's ring order; SRID 0 without a site.
    const auto& box = record.box_w;
    const double x0 = box.min_m.x(), y0 = box.min_m.y(), x1 = box.max_m.x(), y1 = box.max_m.y();
    const std::vector<double> ring = {x0, y0, x0, y1, x1, y1, x1, y0, x0, y0};
    const std::string wkt = q->columnText(4);
    CHECK_THAT(wkt, Catch::StartsWith("POLYGON(("));
    const auto numbers = wktNumbers(wkt);
    REQUIRE(numbers.size() == ring.size());
    for (std::size_t i = 0; i < ring.size(); ++i) CHECK(numbers[i] == Approx(ring[i]).margin(1e-9));
    CHECK(q->columnInt(5) == 0);
  }
  // SQLite's WKT gives back every double exactly.
  if (!pg) {
    auto q = prepared(*db, "SELECT footprint FROM submap_footprints WHERE id = ?");
    q->bind(1, b.id.value);
    REQUIRE(*q->step());
    CHECK(wktNumbers(q->columnText(0)).front() == b.box_w.min_m.x());
  }
  // No spatial_ref_sys on SQLite: the view stays in W.
  if (!pg) CHECK((*atlas)->publishSiteCrs().value() == 0);
}

#ifdef TA_TESTS_WITH_PG
TEST_CASE(
    "on PostgreSQL setting the site writes one spatial_ref_sys row of 900000-998999 from PROJ's "
    "WKT, and submap_footprints carries its SRID") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("site_srs");
  auto atlas = ta::storage::Atlas::open(url);
  REQUIRE(atlas.ok());
  ta::test::addSquare(**atlas, 1, ta::test::poseAt(1, 2));
  auto db = rawDb(url);
  const auto view_srid = [&] {
    return countOf(*db,
                   "SELECT srid FROM geometry_columns WHERE f_table_schema = current_schema() "
                   "AND f_table_name = 'submap_footprints' AND f_geometry_column = 'footprint'");
  };
  const auto ours = [&] {
    // PostGIS ships rows of its own in the range (900913): ours name W.
    return countOf(*db,
                   "SELECT count(*) FROM spatial_ref_sys WHERE srid BETWEEN 900000 AND 998999 AND "
                   "srtext LIKE '%site frame W%'");
  };
  // No site: SRID 0, no row.
  CHECK(view_srid() == 0);
  CHECK((*atlas)->publishSiteCrs().value() == 0);
  CHECK(ours() == 0);

  const auto site = marsSite();
  REQUIRE((*atlas)->setSite(site).ok());
  const std::int64_t srid = view_srid();
  CHECK(srid >= ta::storage::kSiteSridFirst);
  CHECK(srid <= ta::storage::kSiteSridLast);
  const std::string wkt = ta::geo::siteFrameWkt1(site).value();
  CHECK(srid == ta::storage::preferredSiteSrid(wkt));
  {
    auto q = prepared(*db,
                      "SELECT srtext, proj4text, auth_name IS NULL FROM spatial_ref_sys "
                      "WHERE srid = ?");
    q->bind(1, srid);
    REQUIRE(*q->step());
    CHECK(q->columnText(0) == wkt);
    CHECK_THAT(q->columnText(0), Catch::Contains("Orthographic"));
    CHECK_THAT(q->columnText(1), Catch::Contains("+proj=ortho") &&
                                     Catch::Contains("+lat_0=-4.59") &&
                                     Catch::Contains("+lon_0=137.44"));
    CHECK(q->columnInt(2) == 1);
  }
  CHECK(countOf(*db, "SELECT count(*) FROM submap_footprints WHERE ST_SRID(footprint) = " +
                         std::to_string(srid)) == 1);

  // The same site again, and a reopen: the same row, no other.
  REQUIRE((*atlas)->setSite(site).ok());
  CHECK(view_srid() == srid);
  CHECK(ours() == 1);
  atlas->reset();
  atlas = ta::storage::Atlas::open(url);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->publishSiteCrs().value() == srid);
  CHECK(ours() == 1);

  // An atlas whose row went missing (copied in, restored without it) gets it
  // back at the next open, as does a view left at SRID 0.
  atlas->reset();
  REQUIRE(db->exec("DELETE FROM spatial_ref_sys WHERE srid = " + std::to_string(srid)).ok());
  REQUIRE(db->exec("SELECT ta_submap_footprints_srid(0)").ok());
  CHECK(view_srid() == 0);
  atlas = ta::storage::Atlas::open(url);
  REQUIRE(atlas.ok());
  CHECK(view_srid() == srid);
  CHECK(ours() == 1);

  // A box query on the view (what QGIS sends at every pan) has an index.
  const auto plan = [&](std::int64_t in_srid) {
    auto q = prepared(*db,
                      "EXPLAIN SELECT id FROM submap_footprints WHERE footprint && "
                      "ST_MakeEnvelope(0, 0, 5, 5, " +
                          std::to_string(in_srid) + ")");
    std::string text;
    REQUIRE(ta::storage::forEachRow(q, [&](ta::storage::Statement& st) {
              text += st.columnText(0) + "\n";
            }).ok());
    return text;
  };
  REQUIRE(db->exec("SET enable_seqscan = off").ok());
  CHECK_THAT(plan(srid), Catch::Contains("submaps_footprint_site"));

  // Another site: another row and the view follows, keeping the grants made
  // on it; the first row stays.
  REQUIRE(db->exec("DO $$ BEGIN CREATE ROLE ta_gis_reader; EXCEPTION WHEN duplicate_object THEN "
                   "NULL; END $$")
              .ok());
  REQUIRE(db->exec("GRANT SELECT ON submap_footprints TO ta_gis_reader").ok());
  const auto moved = marsSite(-4.6, 137.5);
  REQUIRE((*atlas)->setSite(moved).ok());
  const std::int64_t moved_srid = view_srid();
  CHECK(moved_srid != srid);
  CHECK(moved_srid == (*atlas)->publishSiteCrs().value());
  CHECK(ours() == 2);
  CHECK(countOf(*db,
                "SELECT CAST(has_table_privilege('ta_gis_reader', 'submap_footprints', "
                "'SELECT') AS integer)") == 1);
  CHECK_THAT(plan(moved_srid), Catch::Contains("submaps_footprint_site"));

  // A row of another definition at the preferred SRID is stepped past, untouched.
  const auto third = marsSite(10, 20);
  const int preferred = ta::storage::preferredSiteSrid(ta::geo::siteFrameWkt1(third).value());
  REQUIRE(db->exec("INSERT INTO spatial_ref_sys (srid, auth_name, srtext) VALUES (" +
                   std::to_string(preferred) +
                   ", 'someone', 'LOCAL_CS[\"other\"]') ON CONFLICT "
                   "DO NOTHING")
              .ok());
  REQUIRE((*atlas)->setSite(third).ok());
  const std::int64_t third_srid = view_srid();
  CHECK(third_srid ==
        (preferred == ta::storage::kSiteSridLast ? ta::storage::kSiteSridFirst : preferred + 1));
  CHECK(countOf(*db, "SELECT count(*) FROM spatial_ref_sys WHERE srid = " +
                         std::to_string(preferred) + " AND auth_name = 'someone'") == 1);
}

TEST_CASE(
    "on PostgreSQL several processes opening an atlas whose site lacks its spatial_ref_sys row "
    "write it once") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("site_srs_race");
  {
    auto atlas = ta::storage::Atlas::open(url);
    REQUIRE(atlas.ok());
    REQUIRE((*atlas)->setSite(marsSite()).ok());
  }
  auto db = rawDb(url);
  const std::string wkt = ta::geo::siteFrameWkt1(marsSite()).value();
  const int srid = ta::storage::preferredSiteSrid(wkt);
  // As an `atlas copy` into a new database leaves it: the site row, no SRS row.
  REQUIRE(db->exec("DELETE FROM spatial_ref_sys WHERE srid = " + std::to_string(srid)).ok());
  REQUIRE(db->exec("SELECT ta_submap_footprints_srid(0)").ok());
  std::vector<std::string> outcomes(3);
  {
    std::vector<std::thread> threads;
    for (std::size_t k = 0; k < outcomes.size(); ++k) {
      threads.emplace_back([&, k] {
        auto atlas = ta::storage::Atlas::open(url);
        outcomes[k] = atlas.ok() ? std::to_string((*atlas)->publishSiteCrs().value())
                                 : atlas.error().message();
      });
    }
    for (auto& t : threads) t.join();
  }
  const std::string want = std::to_string(srid);
  CHECK(outcomes == std::vector<std::string>{want, want, want});
  CHECK(countOf(*db, "SELECT count(*) FROM spatial_ref_sys WHERE srtext LIKE '%site frame W%'") ==
        1);
}

TEST_CASE(
    "on PostgreSQL an atlas with a site upgraded to version 14 gets its view with the site's "
    "SRID") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("site_srs_upgrade");
  {
    auto atlas = ta::storage::Atlas::open(url);
    REQUIRE(atlas.ok());
    ta::test::addSquare(**atlas, 1, ta::test::poseAt(1, 2));
    REQUIRE((*atlas)->setSite(marsSite()).ok());
  }
  auto db = rawDb(url);
  // Back to version 13 as it was: no view, no function, no row of W, and
  // none of the later migrations' notice triggers (0015).
  REQUIRE(db->exec("DROP VIEW submap_footprints; DROP INDEX submaps_footprint_site; "
                   "DROP FUNCTION ta_submap_footprints_srid(integer); DROP FUNCTION "
                   "ta_notice_row() CASCADE; DROP FUNCTION ta_notice_table() CASCADE; DELETE FROM "
                   "spatial_ref_sys WHERE srtext LIKE '%site frame W%'; UPDATE atlas_info SET "
                   "value = '13' WHERE key = 'schema_version'")
              .ok());
  auto atlas = ta::storage::Atlas::open(url);
  REQUIRE(atlas.ok());
  CHECK((*atlas)->schemaVersion().value() == ta::storage::Atlas::latestSchemaVersion());
  const int srid = ta::storage::preferredSiteSrid(ta::geo::siteFrameWkt1(marsSite()).value());
  CHECK(countOf(*db, "SELECT count(*) FROM submap_footprints WHERE ST_SRID(footprint) = " +
                         std::to_string(srid)) == 1);
}

TEST_CASE(
    "on PostgreSQL a role that may not write spatial_ref_sys opens its atlas, and setting the site "
    "fails naming the grant, changing nothing") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("site_srs_plain");
  const auto at = url.find("postgres@/");
  REQUIRE(at != std::string::npos);
  const std::string dbname = url.substr(at + 10, url.find('?') - at - 10);
  auto admin = rawDb(url);
  REQUIRE(admin
              ->exec("DO $$ BEGIN CREATE ROLE ta_plain LOGIN; EXCEPTION WHEN duplicate_object "
                     "THEN NULL; END $$; ALTER DATABASE " +
                     dbname + " OWNER TO ta_plain")
              .ok());
  std::string plain_url = url;
  plain_url.replace(at, 8, "ta_plain");
  auto atlas = ta::storage::Atlas::open(plain_url);
  INFO((atlas.ok() ? std::string() : atlas.error().message()));
  REQUIRE(atlas.ok());
  const auto refused = (*atlas)->setSite(marsSite());
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().code == ta::ErrorCode::kIo);
  CHECK(refused.error().where == "spatial_ref_sys");
  CHECK_THAT(refused.error().detail, Catch::Contains("GRANT INSERT ON spatial_ref_sys"));
  CHECK_FALSE((*atlas)->site().value().has_value());
  // Reopening still works, and once granted the site is set.
  atlas->reset();
  atlas = ta::storage::Atlas::open(plain_url);
  REQUIRE(atlas.ok());
  REQUIRE(admin->exec("GRANT INSERT ON spatial_ref_sys TO ta_plain").ok());
  REQUIRE((*atlas)->setSite(marsSite()).ok());
  CHECK((*atlas)->publishSiteCrs().value() >= ta::storage::kSiteSridFirst);
}

TEST_CASE(
    "on PostgreSQL an Earth site's spatial_ref_sys row takes PostGIS's W origin to the anchor") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("site_srs_earth");
  auto atlas = ta::storage::Atlas::open(url);
  REQUIRE(atlas.ok());
  ta::geo::SiteAnchor yard;
  yard.name = "CSA yard";
  yard.body = "Earth";
  yard.latitude_deg = 45.5186;
  yard.longitude_deg = -73.3936;
  yard.height_m = 30;
  yard.crs = "EPSG:4326";
  REQUIRE((*atlas)->setSite(yard).ok());
  const int srid = (*atlas)->publishSiteCrs().value();
  auto db = rawDb(url);
  // 100 m east and 50 m north of the anchor, through ST_Transform (PostGIS
  // reads srtext with PROJ), against geo's own transform.
  auto q =
      prepared(*db,
               "SELECT ST_X(p), ST_Y(p) FROM (SELECT ST_Transform(ST_SetSRID(ST_MakePoint(100, "
               "50), CAST(? AS integer)), 4326) AS p) t");
  q->bind(1, std::int64_t{srid});
  auto row = q->step();
  INFO((row.ok() ? std::string() : row.error().message()));
  REQUIRE(row.ok());
  REQUIRE(*row);
  auto transform = ta::geo::SiteTransform::create(yard, "EPSG:4326", "site");
  REQUIRE(transform.ok());
  const auto lat_lon = transform->fromSite({100, 50}, "site").value();
  CHECK(q->columnDouble(0) == Approx(lat_lon.y()).margin(1e-9));  // longitude
  CHECK(q->columnDouble(1) == Approx(lat_lon.x()).margin(1e-9));  // latitude
}
#endif
