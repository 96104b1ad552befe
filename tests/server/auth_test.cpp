// Integration tests: tokens over real HTTP, and that atlasd's log never
// holds one.
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>
#include <string>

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

TEST_CASE("atlasd --allow-anonymous-reads answers reads without a token") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  ta::test::AtlasdProcess server(kAtlasd, db, {"--allow-anonymous-reads"});
  ta::test::HttpClient client(server.port());
  CHECK(client.request("GET", "/v1/atlas").status == 200);
  CHECK(client.request("GET", "/v1/atlas", {}, {{"Authorization", "Bearer not-a-token"}}).status ==
        401);
}
