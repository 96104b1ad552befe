// The PostgreSQL twin of the SQLite wrapper (storage/src/pg_database.hpp),
// against a throwaway cluster (support/pg_cluster.hpp).
#include "pg_database.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <string>

#include "support/pg_cluster.hpp"

namespace {

using ta::ErrorCode;
namespace pg = ta::storage::pg;

std::unique_ptr<pg::Database> openFresh(const std::string& name,
                                        pg::Database::Mode mode = pg::Database::Mode::kReadWrite) {
  const std::string url = ta::test::sharedPgCluster().createDatabase(name);
  auto db = pg::Database::open(url, mode);
  INFO((db.ok() ? std::string() : db.error().message()));
  REQUIRE(db.ok());
  return std::move(db).value();
}

std::int64_t countOf(pg::Database& db, const std::string& sql) {
  auto q = db.prepare(sql);
  INFO((q.ok() ? std::string() : q.error().message()));
  REQUIRE(q.ok());
  auto row = (*q)->step();
  REQUIRE(row.ok());
  REQUIRE(*row);
  return (*q)->columnInt(0);
}

}  // namespace

TEST_CASE("SQLite placeholders become PostgreSQL's, outside quotes and comments") {
  int n = 0;
  CHECK(pg::rewritePlaceholders("SELECT a FROM t WHERE b = ? AND c = ?", &n) ==
        "SELECT a FROM t WHERE b = $1 AND c = $2");
  CHECK(n == 2);
  // Numbered ones keep their number and may repeat; a bare one follows the largest.
  CHECK(pg::rewritePlaceholders("WHERE x > ?1 AND y <= ?3 AND z = ?1 OR w = ?", &n) ==
        "WHERE x > $1 AND y <= $3 AND z = $1 OR w = $4");
  CHECK(n == 4);
  CHECK(pg::rewritePlaceholders("SELECT '?', \"a?\", 'it''s ?' -- ?\n, ? /* ? */", &n) ==
        "SELECT '?', \"a?\", 'it''s ?' -- ?\n, $1 /* ? */");
  CHECK(n == 1);
  CHECK(pg::rewritePlaceholders("DO $body$ SELECT '?' $body$; SELECT $$?$$, ?", &n) ==
        "DO $body$ SELECT '?' $body$; SELECT $$?$$, $1");
  CHECK(pg::rewritePlaceholders("SELECT 1::bigint", &n) == "SELECT 1::bigint");
  CHECK(n == 0);
}

TEST_CASE("a PostgreSQL URL's password never reaches a message") {
  CHECK(pg::redactedUrl("postgresql://ops:s3cret@db.site:5432/atlas") ==
        "postgresql://ops:***@db.site:5432/atlas");
  CHECK(pg::redactedUrl("postgresql://ops@db.site/atlas") == "postgresql://ops@db.site/atlas");
  CHECK(pg::redactedUrl("postgresql:///atlas?host=/tmp/x") == "postgresql:///atlas?host=/tmp/x");
  const auto refused =
      pg::Database::open("postgresql://ops:s3cret@/atlas?host=/nonexistent-ta-socket-dir",
                         pg::Database::Mode::kReadWrite);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().message().find("s3cret") == std::string::npos);
}

TEST_CASE("opening a PostgreSQL atlas tells a bad URL from a server that is not there") {
  const auto not_url = pg::Database::open("atlas.db", pg::Database::Mode::kReadWrite);
  REQUIRE_FALSE(not_url.ok());
  CHECK(not_url.error().code == ErrorCode::kInvalid);
  CHECK_THAT(not_url.error().detail, Catch::Contains("not a postgresql:// URL"));

  const auto bad =
      pg::Database::open("postgresql://a@b/c?no_such_option=1", pg::Database::Mode::kReadWrite);
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().code == ErrorCode::kInvalid);
  CHECK_THAT(bad.error().detail, Catch::Contains("no_such_option"));

  // A socket folder with no server: refused, an I/O error naming the URL.
  const auto refused = pg::Database::open("postgresql://postgres@/atlas?host=/nonexistent-ta-dir",
                                          pg::Database::Mode::kReadWrite);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().code == ErrorCode::kIo);
  CHECK_THAT(refused.error().detail,
             Catch::Contains("cannot connect to 'postgresql://postgres@/atlas"));

  // A database that does not exist on a running server.
  const std::string url = ta::test::sharedPgCluster().url();
  const std::string missing =
      url.substr(0, url.find("/atlas")) + "/no_such_db" + url.substr(url.find('?'));
  const auto gone = pg::Database::open(missing, pg::Database::Mode::kReadWrite);
  REQUIRE_FALSE(gone.ok());
  CHECK(gone.error().code == ErrorCode::kIo);
  CHECK_THAT(gone.error().detail, Catch::Contains("no_such_db"));
}

TEST_CASE("every kind of value a statement binds reads back the same from PostgreSQL") {
  auto db = openFresh("values_round_trip");
  REQUIRE(
      db->exec("CREATE TABLE v (i bigint, r double precision, t text, b bytea, s integer)").ok());
  std::string all_bytes;
  for (int c = 0; c < 256; ++c) all_bytes += static_cast<char>(c);
  const std::int64_t big = std::numeric_limits<std::int64_t>::min();
  const double tiny = 4.9406564584124654e-324;  // the smallest subnormal
  {
    auto ins = db->prepare("INSERT INTO v (i, r, t, b, s) VALUES (?, ?, ?, ?, ?)");
    REQUIRE(ins.ok());
    (*ins)->bind(1, big).bind(2, 0.1).bind(3, std::string_view("Jezero \xc3\xa9 '?'"));
    (*ins)->bindBlob(4, all_bytes).bind(5, std::int64_t{-7});
    REQUIRE((*ins)->run().ok());
    CHECK((*ins)->changes() == 1);
    (*ins)->reset();
    (*ins)->bind(1, std::numeric_limits<std::int64_t>::max()).bind(2, tiny);
    (*ins)->bindOptional(3, std::optional<std::string_view>()).bindBlob(4, std::string_view());
    REQUIRE((*ins)->run().ok());
    (*ins)->reset();
    (*ins)->bind(2, std::numeric_limits<double>::infinity());  // 1, 3, 4, 5 left unbound: NULL
    REQUIRE((*ins)->run().ok());
  }
  auto q = db->prepare("SELECT i, r, t, b, s FROM v ORDER BY i NULLS LAST");
  REQUIRE(q.ok());
  REQUIRE(*(*q)->step());
  CHECK((*q)->columnInt(0) == big);
  CHECK((*q)->columnDouble(1) == 0.1);
  CHECK((*q)->columnText(2) == "Jezero \xc3\xa9 '?'");
  CHECK((*q)->columnBlob(3) == all_bytes);
  CHECK((*q)->columnInt(4) == -7);
  CHECK((*q)->columnText(4) == "-7");
  CHECK((*q)->columnText(0) == std::to_string(big));
  REQUIRE(*(*q)->step());
  CHECK((*q)->columnInt(0) == std::numeric_limits<std::int64_t>::max());
  CHECK((*q)->columnDouble(1) == tiny);
  CHECK((*q)->columnIsNull(2));
  CHECK_FALSE((*q)->columnIsNull(3));  // an empty blob is not NULL
  CHECK((*q)->columnBlob(3).empty());
  REQUIRE(*(*q)->step());
  CHECK((*q)->columnIsNull(0));
  CHECK((*q)->columnInt(0) == 0);  // NULL reads as 0, as in SQLite
  CHECK(std::isinf((*q)->columnDouble(1)));
  CHECK((*q)->columnIsNull(3));
  CHECK_FALSE(*(*q)->step());
}

TEST_CASE("counts, numeric sums and averages read as SQLite's integers and reals") {
  auto db = openFresh("aggregates");
  REQUIRE(db->exec("CREATE TABLE n (i bigint); INSERT INTO n VALUES (1), (2), (4)").ok());
  auto q = db->prepare(
      "SELECT count(*), sum(i), avg(i), sum(i)::numeric(20, 3) / 7, -12345678901234::numeric, "
      "true, 0.5::real FROM n");
  REQUIRE(q.ok());
  REQUIRE(*(*q)->step());
  CHECK((*q)->columnInt(0) == 3);
  CHECK((*q)->columnInt(1) == 7);  // sum(bigint) is numeric
  CHECK((*q)->columnText(1) == "7");
  CHECK((*q)->columnDouble(2) == Approx(7.0 / 3));
  CHECK((*q)->columnText(3).substr(0, 6) == "1.0000");
  CHECK((*q)->columnInt(3) == 1);
  CHECK((*q)->columnInt(4) == -12345678901234);
  CHECK((*q)->columnText(4) == "-12345678901234");
  CHECK((*q)->columnInt(5) == 1);
  CHECK((*q)->columnDouble(6) == 0.5);
}

TEST_CASE("a cached PostgreSQL statement runs again with new bindings, rows streamed by step") {
  auto db = openFresh("cached_statements");
  REQUIRE(db->exec("CREATE TABLE s (id bigint PRIMARY KEY, name text)").ok());
  for (std::int64_t id = 1; id <= 5; ++id) {
    // One parameter has one type on PostgreSQL: ?1 twice, as bigint and as
    // text, would be "inconsistent types deduced for parameter $1".
    auto ins = db->prepare("INSERT INTO s (id, name) VALUES (?1, 'n' || ?2)");
    REQUIRE(ins.ok());
    (*ins)->bind(1, id).bind(2, std::to_string(id));
    REQUIRE((*ins)->run().ok());
  }
  auto q = db->prepare("SELECT id, name FROM s WHERE id > ? ORDER BY id");
  REQUIRE(q.ok());
  (*q)->bind(1, std::int64_t{2});
  auto rows = pg::collectRows<std::string>(*q, [](auto& st) { return st.columnText(1); });
  REQUIRE(rows.ok());
  CHECK(*rows == std::vector<std::string>{"n3", "n4", "n5"});
  // Another statement may run while a result is being read.
  auto outer = db->prepare("SELECT id FROM s ORDER BY id");
  REQUIRE(outer.ok());
  std::int64_t sum = 0;
  REQUIRE(pg::forEachRow(*outer, [&](auto& st) {
            sum += countOf(*db,
                           "SELECT count(*) FROM s WHERE id <= " + std::to_string(st.columnInt(0)));
          }).ok());
  CHECK(sum == 1 + 2 + 3 + 4 + 5);
  // A bind past the statement's parameters is an error at step, not a crash.
  auto over = db->prepare("SELECT id FROM s WHERE id = ?");
  REQUIRE(over.ok());
  (*over)->bind(2, std::int64_t{1});
  const auto r = (*over)->step();
  REQUIRE_FALSE(r.ok());
  CHECK_THAT(r.error().detail, Catch::Contains("bind index 2 of a statement with 1 parameters"));
  // SQL the server refuses fails at prepare.
  const auto bad = db->prepare("SELEC 1");
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().code == ErrorCode::kInternal);
  CHECK_THAT(bad.error().detail, Catch::Contains("42601"));
}

TEST_CASE("a PostgreSQL transaction rolls back unless committed") {
  auto db = openFresh("transactions");
  REQUIRE(db->exec("CREATE TABLE t (id bigint PRIMARY KEY)").ok());
  {
    pg::Transaction tx(*db, pg::Transaction::kImmediate);
    REQUIRE(tx.begun().ok());
    REQUIRE(db->exec("INSERT INTO t VALUES (1)").ok());
  }
  CHECK(countOf(*db, "SELECT count(*) FROM t") == 0);
  {
    pg::Transaction tx(*db, pg::Transaction::kImmediate);
    REQUIRE(db->exec("INSERT INTO t VALUES (2)").ok());
    REQUIRE(tx.commit().ok());
  }
  CHECK(countOf(*db, "SELECT count(*) FROM t") == 1);
  {
    // A statement that fails aborts the whole transaction: commit says so.
    pg::Transaction tx(*db, pg::Transaction::kImmediate);
    REQUIRE(db->exec("INSERT INTO t VALUES (3)").ok());
    const auto dup = db->exec("INSERT INTO t VALUES (2)");
    REQUIRE_FALSE(dup.ok());
    CHECK(dup.error().code == ErrorCode::kConflict);
    CHECK_THAT(dup.error().detail, Catch::Contains("23505"));
    const auto c = tx.commit();
    REQUIRE_FALSE(c.ok());
    CHECK_THAT(c.error().detail, Catch::Contains("rolled back"));
  }
  CHECK(countOf(*db, "SELECT count(*) FROM t") == 1);
  CHECK(countOf(*db, "SELECT count(*) FROM t WHERE id = 3") == 0);
}

TEST_CASE("conflicting PostgreSQL writers: one commits, the other is told to retry") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("serialization");
  auto a = pg::Database::open(url, pg::Database::Mode::kReadWrite);
  auto b = pg::Database::open(url, pg::Database::Mode::kReadWrite);
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  REQUIRE((*a)->exec("CREATE TABLE q (id bigint PRIMARY KEY, owner text)").ok());
  REQUIRE((*a)->exec("INSERT INTO q VALUES (1, NULL)").ok());
  pg::Transaction ta(**a, pg::Transaction::kImmediate);
  pg::Transaction tb(**b, pg::Transaction::kImmediate);
  REQUIRE(countOf(**a, "SELECT count(*) FROM q WHERE owner IS NULL") == 1);
  REQUIRE(countOf(**b, "SELECT count(*) FROM q WHERE owner IS NULL") == 1);
  REQUIRE((*a)->exec("UPDATE q SET owner = 'a' WHERE id = 1").ok());
  REQUIRE(ta.commit().ok());
  const auto second = (*b)->exec("UPDATE q SET owner = 'b' WHERE id = 1");
  REQUIRE_FALSE(second.ok());
  CHECK(second.error().code == ErrorCode::kBusy);
  CHECK_THAT(second.error().detail, Catch::Contains("40001"));
  CHECK_FALSE(tb.commit().ok());
  CHECK(countOf(**a, "SELECT count(*) FROM q WHERE owner = 'a'") == 1);
}

TEST_CASE("a read-only PostgreSQL connection refuses writes with an I/O error") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("read_only");
  {
    auto w = pg::Database::open(url, pg::Database::Mode::kReadWrite);
    REQUIRE(w.ok());
    REQUIRE((*w)->exec("CREATE TABLE r (id bigint)").ok());
  }
  auto db = pg::Database::open(url, pg::Database::Mode::kReadOnly);
  REQUIRE(db.ok());
  CHECK(countOf(**db, "SELECT count(*) FROM r") == 0);
  const auto w = (*db)->exec("INSERT INTO r VALUES (1)");
  REQUIRE_FALSE(w.ok());
  CHECK(w.error().code == ErrorCode::kIo);
  CHECK_THAT(w.error().detail, Catch::Contains("25006"));
}

TEST_CASE("a PostgreSQL connection the server drops fails with an I/O error, not a crash") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("dropped");
  auto victim = pg::Database::open(url, pg::Database::Mode::kReadWrite);
  auto admin = pg::Database::open(url, pg::Database::Mode::kReadWrite);
  REQUIRE(victim.ok());
  REQUIRE(admin.ok());
  auto q = (*victim)->prepare("SELECT 1");
  REQUIRE(q.ok());
  const std::int64_t pid = PQbackendPID((*victim)->handle());
  // Waits up to 5 s for the backend to exit.
  REQUIRE(countOf(**admin, "SELECT pg_terminate_backend(" + std::to_string(pid) + ", 5000)") == 1);
  const auto r = (*q)->step();
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == ErrorCode::kIo);
}

TEST_CASE("a PostgreSQL server with no connection slot left is busy, not broken") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("slots");
  {
    auto admin = pg::Database::open(url, pg::Database::Mode::kReadWrite);
    REQUIRE(admin.ok());
    REQUIRE((*admin)->exec("CREATE ROLE one_slot LOGIN CONNECTION LIMIT 1").ok());
  }
  const std::string as_role = "postgresql://one_slot@" + url.substr(url.find("@/") + 1);
  auto first = pg::Database::open(as_role, pg::Database::Mode::kReadWrite);
  INFO((first.ok() ? std::string() : first.error().message()));
  REQUIRE(first.ok());
  const auto second = pg::Database::open(as_role, pg::Database::Mode::kReadWrite);
  REQUIRE_FALSE(second.ok());
  CHECK(second.error().code == ErrorCode::kBusy);
  CHECK_THAT(second.error().detail, Catch::Contains("too many connections"));
}
