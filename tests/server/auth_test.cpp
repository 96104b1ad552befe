// Integration tests: tokens over real HTTP, and that atlasd's log never
// holds one.
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/http_client.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"

namespace {

using ta::test::addToken;
using ta::test::kAtlasd;

std::string readAll(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

TEST_CASE(
    "atlasd answers reads for a bearer token, 401 with a challenge without one, and never logs a "
    "token") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  const std::string ops = addToken(db, "ops", ta::storage::Role::kOperator);
  const std::string rover = addToken(db, "rover-1", ta::storage::Role::kRover);
  const auto log = dir.path() / "atlasd.log";
  {
    ta::test::AtlasdProcess server(kAtlasd, db, {}, {.level = "info", .stderr_path = log.string()});
    REQUIRE(server.port() != 0);
    ta::test::HttpClient client(server.port());
    CHECK(client.request("GET", "/v1/atlas", {}, {{"Authorization", "Bearer " + ops}}).status ==
          200);
    const auto none = client.request("GET", "/v1/atlas");
    CHECK(none.status == 401);
    CHECK(none.header("WWW-Authenticate") == "Bearer realm=\"terrain-atlas\"");
    CHECK(client.request("GET", "/v1/atlas", {}, {{"Authorization", "Bearer " + rover}}).status ==
          403);
    // A token in the URL, in the query and in the path: refused, and kept
    // out of the log all the same.
    CHECK(client.request("GET", "/v1/atlas?access_token=" + ops).status == 400);
    CHECK(client.request("GET", "/v1/scans/" + ops).status == 400);
    CHECK(client.request("GET", "/healthz").status == 200);
    REQUIRE(server.stop(SIGTERM) != -1);
  }
  const std::string text = readAll(log);
  INFO(text);
  CHECK_THAT(text, Catch::Contains("path=/v1/atlas status=200"));  // the log is there
  CHECK_THAT(text, Catch::Contains("status=401"));
  CHECK_THAT(text, Catch::Contains("path=/v1/scans/ta_<redacted> status=400"));
  for (const auto& token : {ops, rover}) {
    CHECK(text.find(token.substr(3)) == std::string::npos);
    CHECK(text.find(token.substr(3, 16)) == std::string::npos);
  }
}

TEST_CASE(
    "over HTTP a rover token reads its own scan's record, long poll included, and another "
    "rover's scan is 404 as a missing one") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  const std::string rover = addToken(db, "rover-1", ta::storage::Role::kRover);
  const ta::Scan own = ta::test::tinyScan(1, ta::Pose::identity(), "rover-1");
  const ta::Scan other = ta::test::tinyScan(2, ta::Pose::identity(), "rover-2");
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    REQUIRE((*atlas)->enqueueScan(own, 1).ok());
    REQUIRE((*atlas)->enqueueScan(other, 1).ok());
  }
  ta::test::AtlasdProcess server(kAtlasd, db, {"--mesh-workers", "1"});
  REQUIRE(server.port() != 0);
  ta::test::HttpClient client(server.port());
  const std::vector<std::pair<std::string, std::string>> bearer = {
      {"Authorization", "Bearer " + rover}};
  const std::string own_path = "/v1/scans/" + own.meta.scan_id.str();
  const auto mine = client.request("GET", own_path, {}, bearer);
  CHECK(mine.status == 200);
  CHECK_THAT(mine.body, Catch::Contains(own.meta.scan_id.str()));
  const auto polled = client.request("GET", own_path + "?wait_ms=200", {}, bearer);
  CHECK(polled.status == 200);
  CHECK_THAT(polled.body, Catch::Contains(own.meta.scan_id.str()));
  const auto theirs =
      client.request("GET", "/v1/scans/" + other.meta.scan_id.str() + "?wait_ms=200", {}, bearer);
  CHECK(theirs.status == 404);
  const auto missing = client.request("GET", "/v1/scans/" + ta::test::idOf(3).str(), {}, bearer);
  CHECK(missing.status == 404);
  CHECK(theirs.header("Content-Type") == missing.header("Content-Type"));
  // The list shows a rover its own scans only.
  const auto list = client.request("GET", "/v1/scans", {}, bearer);
  CHECK(list.status == 200);
  CHECK_THAT(list.body, Catch::Contains(own.meta.scan_id.str()));
  CHECK(list.body.find(other.meta.scan_id.str()) == std::string::npos);
}

TEST_CASE("atlasd --allow-anonymous-reads answers reads without a token") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  ta::test::AtlasdProcess server(kAtlasd, db, {"--allow-anonymous-reads"});
  ta::test::HttpClient client(server.port());
  CHECK(client.request("GET", "/v1/atlas").status == 200);
  CHECK(client.request("GET", "/v1/atlas", {}, {{"Authorization", "Bearer not-a-token"}}).status ==
        401);
}
