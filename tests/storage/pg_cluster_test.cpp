// The tests' throwaway PostgreSQL cluster (support/pg_cluster.hpp).
#include "support/pg_cluster.hpp"

#include <libpq-fe.h>

#include <catch2/catch.hpp>
#include <memory>
#include <string>

namespace {

using Conn = std::unique_ptr<PGconn, void (*)(PGconn*)>;

Conn connect(const std::string& url) {
  Conn c(PQconnectdb(url.c_str()), PQfinish);
  INFO(url << ": " << PQerrorMessage(c.get()));
  REQUIRE(PQstatus(c.get()) == CONNECTION_OK);
  return c;
}

// The one value of a one-row, one-column query.
std::string scalar(PGconn* c, const char* sql) {
  std::unique_ptr<PGresult, void (*)(PGresult*)> r(PQexec(c, sql), PQclear);
  INFO(sql << ": " << PQerrorMessage(c));
  REQUIRE(PQresultStatus(r.get()) == PGRES_TUPLES_OK);
  REQUIRE(PQntuples(r.get()) == 1);
  return PQgetvalue(r.get(), 0, 0);
}

}  // namespace

TEST_CASE("a throwaway PostgreSQL cluster starts on a Unix socket only, with PostGIS 3 in it") {
  auto& cluster = ta::test::sharedPgCluster();
  CHECK(cluster.url().rfind("postgresql://", 0) == 0);
  CHECK(cluster.url().find(cluster.folder().string()) != std::string::npos);
  Conn c = connect(cluster.url());
  CHECK(scalar(c.get(), "SELECT PostGIS_Version()").rfind("3.", 0) == 0);
  CHECK(scalar(c.get(), "SELECT current_setting('server_version_num')::int / 10000") == "15");
  CHECK(scalar(c.get(), "SHOW listen_addresses").empty());
  CHECK(scalar(c.get(), "SHOW fsync") == "off");
  CHECK(scalar(c.get(), "SHOW unix_socket_directories") == cluster.folder().string());
}

TEST_CASE("a database made for a test has PostGIS and none of another test's tables") {
  auto& cluster = ta::test::sharedPgCluster();
  {
    Conn c = connect(cluster.url());
    REQUIRE(scalar(c.get(), "SELECT count(*) FROM (SELECT 1) x") == "1");
    std::unique_ptr<PGresult, void (*)(PGresult*)> r(
        PQexec(c.get(), "CREATE TABLE left_behind (id bigint)"), PQclear);
    REQUIRE(PQresultStatus(r.get()) == PGRES_COMMAND_OK);
  }
  const std::string url = cluster.createDatabase("fresh_one");
  Conn c = connect(url);
  CHECK(scalar(c.get(), "SELECT ST_AsText(ST_MakeEnvelope(0, 0, 1, 1))") ==
        "POLYGON((0 0,0 1,1 1,1 0,0 0))");
  CHECK(scalar(c.get(), "SELECT count(*) FROM pg_tables WHERE tablename = 'left_behind'") == "0");
  CHECK_THROWS_WITH(cluster.createDatabase("fresh_one"), Catch::Contains("already exists"));
  CHECK_THROWS_WITH(cluster.createDatabase("no; DROP"), Catch::Contains("lower-case letters"));
}

TEST_CASE("a stopped cluster leaves neither its server nor its folder behind") {
  std::filesystem::path folder;
  std::string url;
  {
    ta::test::PgCluster cluster;
    folder = cluster.folder();
    url = cluster.url();
    REQUIRE(PQping(url.c_str()) == PQPING_OK);
    REQUIRE(std::filesystem::exists(folder / "data" / "PG_VERSION"));
  }
  CHECK(PQping(url.c_str()) == PQPING_NO_RESPONSE);
  CHECK_FALSE(std::filesystem::exists(folder));
}
