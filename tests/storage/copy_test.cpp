// `atlas copy` (ta/storage/copy.hpp): a simulated atlas copied SQLite ->
// PostgreSQL -> SQLite answers as its source does; what it refuses changes
// nothing; its table list is held to the schema.
#include "ta/storage/copy.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <set>

#include "database.hpp"
#include "fixtures.hpp"
#include "site_srs.hpp"
#include "support/pg_cluster.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;

namespace {

std::unique_ptr<storage::Atlas> mustOpen(const std::string& where) {
  auto a = storage::Atlas::open(where);
  INFO((a.ok() ? std::string() : a.error().message()));
  REQUIRE(a.ok());
  return std::move(a).value();
}

std::unique_ptr<storage::Database> rawOpen(const std::string& where) {
  auto db = storage::Database::open(where, storage::Database::Mode::kReadWrite);
  INFO((db.ok() ? std::string() : db.error().message()));
  REQUIRE(db.ok());
  return std::move(db).value();
}

std::vector<std::string> column0(storage::Database& db, const std::string& sql) {
  auto q = db.prepare(sql);
  INFO(sql);
  REQUIRE(q.ok());
  std::vector<std::string> out;
  REQUIRE(storage::forEachRow(*q, [&](storage::Statement& row) {
            out.push_back(row.columnText(0));
          }).ok());
  return out;
}

ta::Result<storage::CopyReport> copyOrSay(const std::string& from, const std::string& to) {
  auto r = storage::copyAtlas(from, to);
  UNSCOPED_INFO((r.ok() ? std::string() : r.error().message()));
  return r;
}

DemGrid siteDem() {
  DemGrid g;
  g.x0_m = -100;
  g.y0_m = -100;
  g.cell_m = 4;
  g.ncols = 80;
  g.nrows = 70;
  g.heights_m.resize(g.ncols * g.nrows);
  for (std::size_t i = 0; i < g.heights_m.size(); ++i) {
    g.heights_m[i] = static_cast<float>(0.001 * static_cast<double>(i % 97) - 0.5);
  }
  g.heights_m[17] = NAN;
  return g;
}

storage::SubmapRecord ingestOne(storage::Atlas& atlas, const Scan& scan) {
  REQUIRE(atlas.enqueueScan(scan, 5).ok());
  auto outcome = storage::processNextScan(atlas, {});
  INFO((outcome.ok() ? std::string() : outcome.error().message()));
  REQUIRE(outcome.ok());
  REQUIRE(outcome->has_value());
  REQUIRE_FALSE((*outcome)->failure);
  REQUIRE((*outcome)->submap);
  return *(*outcome)->submap;
}

// A small simulated atlas: three ingested scans with one coarser level each,
// a site, a DEM, a token, a rover profile, a graph edge, one scan failed and
// one claimed (its lease held) when the copy is made.
void buildAtlas(storage::Atlas& atlas) {
  REQUIRE(atlas.setLevelMaxErrors({0.2}).ok());
  REQUIRE(atlas.setSite({"jezero-a", "Mars", 18.4447, 77.4508, -2569.0, "IAU_2015:49900"}).ok());
  REQUIRE(atlas.importDem(siteDem(), "site.asc").ok());
  storage::Sha256Digest h{};
  h[0] = 7;
  REQUIRE(atlas.addToken("rover-1", storage::Role::kRover, h).ok());
  traverse::RoverProfile heavy;
  heavy.max_slope_deg = 12;
  REQUIRE(atlas.setProfile("heavy", heavy).ok());
  std::vector<SubmapId> ids;
  for (const Scan& scan : test::campaignScans(3, 3000, 40))
    ids.push_back(ingestOne(atlas, scan).id);
  storage::GraphEdge edge;
  edge.from = ids[0];
  edge.to = ids[1];
  edge.T_from_to.translation_m = {1, 2, 0};
  edge.source = "icp";
  REQUIRE(atlas.addGraphEdge(edge).ok());
  Scan failed = test::tinyScan(900, test::poseAt(10, 10));
  REQUIRE(atlas.enqueueScan(failed, 6).ok());
  REQUIRE(atlas.failScan(failed.meta.scan_id, "test: refused").ok());
  REQUIRE(atlas.enqueueScan(test::simScan(901, 12, 3, 30, 3000), 7).ok());
  auto claimed = atlas.claimNextScan({});
  REQUIRE(claimed.ok());
  REQUIRE(claimed->has_value());
}

std::vector<storage::SubmapRecord> everySubmap(storage::Atlas& atlas) {
  storage::RegionQuery q;
  q.limit = storage::kMaxRegionLimit;
  auto page = atlas.querySubmaps(q);
  REQUIRE(page.ok());
  return page->submaps;
}

// `copy` answers every query `source` answers, with the same bytes.
void requireSameAnswers(storage::Atlas& source, storage::Atlas& copy) {
  const auto a = everySubmap(source), b = everySubmap(copy);
  REQUIRE(a.size() == b.size());
  REQUIRE_FALSE(a.empty());
  for (std::size_t i = 0; i < a.size(); ++i) {
    INFO("submap " << a[i].id.value);
    CHECK(a[i].id == b[i].id);
    CHECK(a[i].version == b[i].version);
    CHECK(a[i].created_at_ms == b[i].created_at_ms);
    CHECK(a[i].updated_at_ms == b[i].updated_at_ms);
    CHECK(a[i].statistics == b[i].statistics);
    CHECK(a[i].box_w.min_m == b[i].box_w.min_m);
    CHECK(a[i].box_w.max_m == b[i].box_w.max_m);
    CHECK(a[i].T_WS.translation_m == b[i].T_WS.translation_m);
    CHECK(a[i].T_WS.rotation.coeffs() == b[i].T_WS.rotation.coeffs());
    CHECK(a[i].mesh_bytes == b[i].mesh_bytes);
    CHECK(a[i].surface_error_m == b[i].surface_error_m);
    CHECK(a[i].point_error_m == b[i].point_error_m);
    CHECK(a[i].scan_id == b[i].scan_id);
    CHECK(a[i].software == b[i].software);
    auto da = source.submapDraco(a[i].id), db = copy.submapDraco(b[i].id);
    REQUIRE(da.ok());
    REQUIRE(db.ok());
    CHECK(*da == *db);
    auto la = source.submapLevels(a[i].id), lb = copy.submapLevels(b[i].id);
    REQUIRE(la.ok());
    REQUIRE(lb.ok());
    REQUIRE(la->size() == lb->size());
    CHECK_FALSE(la->empty());
    for (const auto& level : *la) {
      auto xa = source.submapLevelDraco(a[i].id, level.max_error_m);
      auto xb = copy.submapLevelDraco(b[i].id, level.max_error_m);
      REQUIRE(xa.ok());
      REQUIRE(xb.ok());
      CHECK(xa->draco == xb->draco);
    }
    // A region around the submap, and the ground at its centre and beside it.
    storage::RegionQuery around;
    around.box = a[i].box_w;
    auto ra = source.querySubmapKeys(around), rb = copy.querySubmapKeys(around);
    REQUIRE(ra.ok());
    REQUIRE(rb.ok());
    CHECK(ra->submaps == rb->submaps);
    const Eigen::Vector3d c = 0.5 * (a[i].box_w.min_m + a[i].box_w.max_m);
    for (const Eigen::Vector2d& p :
         {Eigen::Vector2d(c.x(), c.y()), Eigen::Vector2d(c.x() + 1.3, c.y() - 0.7),
          Eigen::Vector2d(-90.0, -90.0)}) {
      auto ea = source.elevationAt(p.x(), p.y()), eb = copy.elevationAt(p.x(), p.y());
      REQUIRE(ea.ok());
      REQUIRE(eb.ok());
      CHECK(ea->source == eb->source);
      CHECK(ea->z_m == eb->z_m);
      CHECK(ea->submap == eb->submap);
    }
  }
  const auto site_a = *source.site(), site_b = *copy.site();
  REQUIRE(site_b.has_value());
  CHECK(site_a->name == site_b->name);
  CHECK(site_a->crs == site_b->crs);
  CHECK(site_a->latitude_deg == site_b->latitude_deg);
  auto dem_a = source.dem(), dem_b = copy.dem();
  REQUIRE(dem_a.ok());
  REQUIRE(dem_b.ok());
  REQUIRE(dem_b->has_value());
  CHECK((*dem_a)->ncols == (*dem_b)->ncols);
  CHECK(std::equal((*dem_a)->heights_m.begin(), (*dem_a)->heights_m.end(),
                   (*dem_b)->heights_m.begin(), (*dem_b)->heights_m.end(),
                   [](float x, float y) { return x == y || (std::isnan(x) && std::isnan(y)); }));
  CHECK((*source.demInfo())->imported_at_ms == (*copy.demInfo())->imported_at_ms);
  const auto ta = *source.listTokens(), tb = *copy.listTokens();
  REQUIRE(ta.size() == tb.size());
  for (std::size_t i = 0; i < ta.size(); ++i) {
    CHECK(ta[i].id == tb[i].id);
    CHECK(ta[i].name == tb[i].name);
    CHECK(ta[i].token_sha256 == tb[i].token_sha256);
    CHECK(ta[i].created_at_ms == tb[i].created_at_ms);
  }
  const auto pa = *source.profiles(), pb = *copy.profiles();
  REQUIRE(pa.size() == pb.size());
  for (std::size_t i = 0; i < pa.size(); ++i) {
    CHECK(pa[i].name == pb[i].name);
    CHECK(pa[i].version == pb[i].version);
    CHECK(pa[i].profile.max_slope_deg == pb[i].profile.max_slope_deg);
  }
  const auto ma = *source.listModels(), mb = *copy.listModels();
  REQUIRE(ma.size() == mb.size());
  for (std::size_t i = 0; i < ma.size(); ++i) {
    CHECK(ma[i].version == mb[i].version);
    CHECK(ma[i].params == mb[i].params);
    CHECK(ma[i].active == mb[i].active);
  }
  const auto sa = *source.listScans(std::nullopt, 100), sb = *copy.listScans(std::nullopt, 100);
  REQUIRE(sa.size() == sb.size());
  for (std::size_t i = 0; i < sa.size(); ++i) {
    CHECK(sa[i].scan_id == sb[i].scan_id);
    CHECK(sa[i].status == sb[i].status);
    CHECK(sa[i].attempts == sb[i].attempts);
    CHECK(sa[i].error == sb[i].error);
    CHECK(sa[i].updated_at_ms == sb[i].updated_at_ms);
    CHECK(sa[i].payload_sha256 == sb[i].payload_sha256);
    CHECK(sa[i].submap == sb[i].submap);
  }
  const auto ga = *source.graphEdges(), gb = *copy.graphEdges();
  REQUIRE(ga.size() == gb.size());
  for (std::size_t i = 0; i < ga.size(); ++i) {
    CHECK(ga[i].id == gb[i].id);
    CHECK(ga[i].T_from_to.translation_m == gb[i].T_from_to.translation_m);
  }
  CHECK(*source.levelMaxErrors() == *copy.levelMaxErrors());
  auto check = copy.check();
  REQUIRE(check.ok());
  for (const auto& issue : check->issues) INFO(issue.where << ": " << issue.detail);
  CHECK(check->ok());
}

}  // namespace

TEST_CASE("copy knows every table of the schema, each after the tables it refers to") {
  const auto& known = storage::copiedTables();
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  mustOpen(path);
  auto db = rawOpen(path);
  std::set<std::string> tables;
  for (const auto& t : column0(*db,
                               "SELECT name FROM sqlite_schema WHERE type = 'table' AND name NOT "
                               "LIKE 'sqlite\\_%' ESCAPE '\\' AND name NOT LIKE 'submap\\_rtree%' "
                               "ESCAPE '\\' AND name <> 'submap_changes'")) {
    tables.insert(t);
  }
  CHECK(tables == std::set<std::string>(known.begin(), known.end()));
  for (std::size_t i = 0; i < known.size(); ++i) {
    for (const auto& parent :
         column0(*db, "SELECT \"table\" FROM pragma_foreign_key_list('" + known[i] + "')")) {
      INFO(known[i] << " refers to " << parent);
      const auto at = std::find(known.begin(), known.end(), parent);
      REQUIRE(at != known.end());
      CHECK(static_cast<std::size_t>(at - known.begin()) < i);
    }
  }
  // PostgreSQL's tables are the same (pg_schema_test.cpp) but PostGIS's own;
  // the R*Tree and the count of submap changes are SQLite's alone (derived,
  // never copied).
  const std::string url = test::sharedPgCluster().createDatabase("copy_tables");
  mustOpen(url);
  auto pg = rawOpen(url);
  std::set<std::string> pg_tables;
  for (const auto& t : column0(*pg,
                               "SELECT tablename FROM pg_catalog.pg_tables WHERE schemaname = "
                               "current_schema() AND tablename <> 'spatial_ref_sys'")) {
    pg_tables.insert(t);
  }
  CHECK(pg_tables == tables);
}

TEST_CASE(
    "an atlas copied SQLite to PostgreSQL to PostgreSQL to SQLite answers every query as its "
    "source, and the copies go on from its ids") {
  test::TempDir dir;
  const std::string source_path = (dir.path() / "source.db").string();
  const std::string back_path = (dir.path() / "back.db").string();
  const std::string url = test::sharedPgCluster().createDatabase("copy_round_trip");
  const std::string url2 = test::sharedPgCluster().createDatabase("copy_round_trip_2");
  {
    auto source = mustOpen(source_path);
    buildAtlas(*source);
  }
  auto there = copyOrSay(source_path, url);
  REQUIRE(there.ok());
  CHECK(there->check.ok());
  CHECK(there->check.submaps_checked == 3);
  // The site frame's spatial_ref_sys row came with the site, and the
  // submap_footprints view carries its SRID.
  CHECK(mustOpen(url)->publishSiteCrs().value() >= storage::kSiteSridFirst);
  const auto rows_of = [](const storage::CopyReport& r, const std::string& table) {
    for (const auto& t : r.tables)
      if (t.table == table) return t.rows;
    return std::size_t{0};
  };
  CHECK(rows_of(*there, "submaps") == 3);
  CHECK(rows_of(*there, "submap_levels") == 3);
  CHECK(rows_of(*there, "submap_heights") == 3);
  CHECK(rows_of(*there, "scans") == 5);
  CHECK(rows_of(*there, "rover_profiles") == 2);
  // PostgreSQL to PostgreSQL, then home.
  REQUIRE(copyOrSay(url, url2).ok());
  auto back = copyOrSay(url2, back_path);
  REQUIRE(back.ok());
  CHECK(back->rows == there->rows);

  auto source = mustOpen(source_path);
  for (const std::string& where : {url, url2, back_path}) {
    INFO(where);
    auto copied = mustOpen(where);
    requireSameAnswers(*source, *copied);
  }

  // The claim held in the source is not carried: the copy's first claim
  // takes that scan, as a claim whose lease ended.
  auto pg_copy = mustOpen(url);
  const auto source_submaps = everySubmap(*source);
  auto claimed = pg_copy->claimNextScan({});
  REQUIRE(claimed.ok());
  REQUIRE(claimed->has_value());
  CHECK((*claimed)->scan.meta.scan_id == test::simScan(901, 12, 3, 30, 3000).meta.scan_id);
  CHECK((*claimed)->attempts == 2);
  REQUIRE(storage::processClaimed(*pg_copy, **claimed, {}).ok());
  // A scan ingested into the copy gets a fresh row id and a fresh submap id.
  const auto added = ingestOne(*pg_copy, test::simScan(902, 20, 8, 60, 3000));
  (void)added;
  std::int64_t max_source_id = 0;
  for (const auto& s : source_submaps) max_source_id = std::max(max_source_id, s.id.value);
  const auto after = everySubmap(*pg_copy);
  CHECK(after.size() == source_submaps.size() + 2);  // the claimed scan's too
  CHECK(std::all_of(after.begin() + static_cast<std::ptrdiff_t>(source_submaps.size()), after.end(),
                    [&](const auto& s) { return s.id.value > max_source_id; }));
  storage::Sha256Digest h{};
  h[0] = 8;
  auto token = pg_copy->addToken("rover-2", storage::Role::kRover, h);
  REQUIRE(token.ok());
  CHECK(token->id == 2);
  CHECK(pg_copy->check()->ok());
}

TEST_CASE("copy refuses a destination that is not empty and leaves it as it was") {
  test::TempDir dir;
  const std::string source_path = (dir.path() / "source.db").string();
  {
    auto source = mustOpen(source_path);
    test::addSquare(*source, 1, test::poseAt(0, 0));
  }
  storage::Sha256Digest h{};
  h[0] = 3;
  const std::string file = (dir.path() / "held.db").string();
  const std::string url = test::sharedPgCluster().createDatabase("copy_held");
  for (const std::string& where : {file, url}) {
    INFO(where);
    REQUIRE(mustOpen(where)->addToken("ops", storage::Role::kOperator, h).ok());
    auto refused = storage::copyAtlas(source_path, where);
    REQUIRE_FALSE(refused.ok());
    CHECK(refused.error().code == ErrorCode::kConflict);
    CHECK(refused.error().where == "to");
    CHECK(refused.error().detail.find("api_tokens holds 1 row") != std::string::npos);
    auto held = mustOpen(where);
    CHECK(held->listTokens()->size() == 1);
    CHECK(everySubmap(*held).empty());
    CHECK(held->check()->ok());
  }
  // An atlas as a new one is (its shipped rows only) is empty: copied into.
  const std::string fresh = (dir.path() / "fresh.db").string();
  mustOpen(fresh);
  REQUIRE(copyOrSay(source_path, fresh).ok());
  CHECK(everySubmap(*mustOpen(fresh)).size() == 1);
}

TEST_CASE("copy names a missing source, a bad URL and a copy onto itself, and creates nothing") {
  test::TempDir dir;
  const std::string source_path = (dir.path() / "source.db").string();
  mustOpen(source_path);
  const std::string missing = (dir.path() / "missing.db").string();
  const std::string dest = (dir.path() / "dest.db").string();

  auto no_source = storage::copyAtlas(missing, dest);
  REQUIRE_FALSE(no_source.ok());
  CHECK(no_source.error().code == ErrorCode::kNotFound);
  CHECK(no_source.error().where == "from");
  CHECK(no_source.error().detail.find(missing) != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dest));

  const std::string bad_url =
      "postgresql://postgres@/no_such_database?host=" + test::sharedPgCluster().folder().string() +
      "&port=5432";
  for (const auto& [from, to] : {std::pair(source_path, bad_url), std::pair(bad_url, dest)}) {
    auto bad = storage::copyAtlas(from, to);
    REQUIRE_FALSE(bad.ok());
    INFO(bad.error().message());
    CHECK(bad.error().where == (from == bad_url ? "from" : "to"));
    CHECK(bad.error().detail.find("no_such_database") != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(dest));
  }
  auto itself = storage::copyAtlas(source_path, (dir.path() / "." / "source.db").string());
  REQUIRE_FALSE(itself.ok());
  CHECK(itself.error().code == ErrorCode::kInvalid);
}

TEST_CASE("a damaged source is not copied: its checksum comes along and the copy's check fails") {
  test::TempDir dir;
  const std::string source_path = (dir.path() / "source.db").string();
  SubmapId id;
  {
    auto source = mustOpen(source_path);
    id = test::addSquare(*source, 1, test::poseAt(0, 0)).id;
    test::addSquare(*source, 2, test::poseAt(5, 0));
  }
  test::flipBlobByte(source_path, "submap_meshes", "mesh_draco", id.value, 20);
  const std::string dest = (dir.path() / "dest.db").string();
  auto refused = storage::copyAtlas(source_path, dest);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().code == ErrorCode::kCorrupt);
  CHECK(refused.error().detail.find("submap " + std::to_string(id.value)) != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(dest));
  // Into PostgreSQL: the database is left an empty atlas.
  const std::string url = test::sharedPgCluster().createDatabase("copy_damaged");
  REQUIRE_FALSE(storage::copyAtlas(source_path, url).ok());
  CHECK(everySubmap(*mustOpen(url)).empty());
}

TEST_CASE(
    "a row whose small blobs fail their checksum is copied with its stored checksum, which the "
    "copy's check refuses") {
  test::TempDir dir;
  const std::string source_path = (dir.path() / "source.db").string();
  SubmapId id;
  {
    auto source = mustOpen(source_path);
    test::addSquare(*source, 1, test::poseAt(0, 0));
    id = test::addSquare(*source, 2, test::poseAt(5, 0)).id;
  }
  // The insert trigger would give the copy a checksum of the damage.
  test::flipBlobByte(source_path, "submaps", "slope_counts", id.value, 0);
  for (const std::string& to : {(dir.path() / "dest.db").string(),
                                test::sharedPgCluster().createDatabase("copy_restamped")}) {
    INFO(to);
    auto refused = storage::copyAtlas(source_path, to);
    REQUIRE_FALSE(refused.ok());
    CHECK(refused.error().code == ErrorCode::kCorrupt);
    CHECK(refused.error().where == "to");
    CHECK(refused.error().detail.find("submap " + std::to_string(id.value)) != std::string::npos);
  }
}

TEST_CASE("a value the destination cannot hold as it is fails the digest, naming its table") {
  // PostgreSQL keeps a NaN in a double column; SQLite stores it as NULL.
  const std::string url = test::sharedPgCluster().createDatabase("copy_nan");
  {
    auto source = mustOpen(url);
    test::addSquare(*source, 1, test::poseAt(0, 0));
  }
  REQUIRE(rawOpen(url)->exec("UPDATE submaps SET p_flat = 'NaN'").ok());
  test::TempDir dir;
  const std::string dest = (dir.path() / "dest.db").string();
  auto refused = storage::copyAtlas(url, dest);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().code == ErrorCode::kCorrupt);
  CHECK(refused.error().where == "submaps");
  CHECK(refused.error().detail == "the copy's rows differ from the source's; nothing was copied");
  CHECK_FALSE(std::filesystem::exists(dest));
}
