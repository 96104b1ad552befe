// Bearer tokens and roles at the api's door: who gets 401, who 403, who
// through, and that a token never travels in a URL.
#include "auth.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "ta/api/service.hpp"
#include "ta/storage/tokens.hpp"

using namespace ta;
using test::ApiHarness;
using test::problemOf;

namespace {

using Headers = std::vector<std::pair<std::string, std::string>>;
const Headers kJson = {{"content-type", "application/json"}};

std::string wwwAuthenticateOf(const api::Response& r) {
  for (const auto& [name, value] : r.headers) {
    if (name == "WWW-Authenticate") return value;
  }
  return {};
}

std::string hexOf(const storage::Sha256Digest& d) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string hex;
  for (const std::uint8_t byte : d) {
    hex.push_back(kDigits[byte >> 4]);
    hex.push_back(kDigits[byte & 0x0f]);
  }
  return hex;
}

}  // namespace

TEST_CASE(
    "a missing, unknown, revoked or malformed token answers the same 401 with a Bearer challenge") {
  const ApiHarness api;
  const std::string revoked = api.makeToken("ops-gone", storage::Role::kOperator);
  REQUIRE(api.atlas->revokeToken("ops-gone").ok());
  auto unknown = storage::generateToken();
  REQUIRE(unknown.ok());

  const std::vector<std::pair<std::string, Headers>> cases = {
      {"missing", {}},
      {"unknown", {{"authorization", "Bearer " + *unknown}}},
      {"revoked", {{"authorization", "Bearer " + revoked}}},
      {"empty", {{"authorization", ""}}},
      {"scheme only", {{"authorization", "Bearer"}}},
      {"scheme and space", {{"authorization", "Bearer "}}},
      {"another scheme", {{"authorization", "Basic " + api.token}}},
      {"no space", {{"authorization", "Bearer" + api.token}}},
      {"two tokens", {{"authorization", "Bearer " + api.token + " " + api.token}}},
      {"comma list", {{"authorization", "Bearer " + api.token + ", Bearer " + api.token}}},
      {"quoted", {{"authorization", "Bearer \"" + api.token + "\""}}},
      {"two headers",
       {{"authorization", "Bearer " + api.token}, {"authorization", "Bearer " + api.token}}},
      {"not our shape", {{"authorization", "Bearer abc.def-ghi"}}},
      {"cut short", {{"authorization", "Bearer " + api.token.substr(0, api.token.size() - 1)}}},
      {"one more character", {{"authorization", "Bearer " + api.token + "A"}}},
      {"the hash instead", {{"authorization", "Bearer " + hexOf(storage::tokenDigest(api.token))}}},
  };
  std::string first_body;
  for (const auto& [what, headers] : cases) {
    INFO(what);
    const auto r = api.callAnonymous("GET", "/v1/atlas", headers);
    const auto body = problemOf(r, 401);
    CHECK(body["title"] == "unauthorized");
    CHECK(body["field"] == "authorization");
    CHECK(wwwAuthenticateOf(r) == "Bearer realm=\"terrain-atlas\"");
    if (first_body.empty()) first_body = r.body;
    CHECK(r.body == first_body);
    CHECK(r.body.find(api.token) == std::string::npos);
  }
}

TEST_CASE("the scheme is case-insensitive and extra spaces before the token are allowed") {
  const ApiHarness api;
  for (const std::string scheme : {"Bearer ", "bearer ", "BEARER ", "bEaReR   "}) {
    INFO(scheme);
    CHECK(api.callAnonymous("GET", "/v1/atlas", {{"authorization", scheme + api.token}}).status ==
          200);
  }
}

TEST_CASE("an operator token reads every read route") {
  const ApiHarness api;
  for (const std::string target : {"/v1/atlas", "/v1/submaps", "/v1/elevation?x=0&y=0"}) {
    INFO(target);
    CHECK(api.get(target).status == 200);
  }
  CHECK(api.call("POST", "/v1/elevation", kJson, R"({"points": [[0, 0]]})").status == 200);
  CHECK(api.call("HEAD", "/v1/atlas").status == 200);
}

TEST_CASE("an admin token reads too") {
  const ApiHarness api;
  const std::string admin = api.makeToken("admin-1", storage::Role::kAdmin);
  CHECK(api.getAs(admin, "/v1/atlas").status == 200);
}

TEST_CASE(
    "a rover token reads its own scans' records, long poll included, and another rover's is 404") {
  const ApiHarness api;
  const std::string rover = api.makeToken("rover-1@2027-03", storage::Role::kRover);
  const Scan own = test::tinyScan(1, Pose::identity(), "rover-1");
  const Scan other = test::tinyScan(2, Pose::identity(), "rover-2");
  REQUIRE(api.atlas->enqueueScan(own, 1).ok());
  REQUIRE(api.atlas->enqueueScan(other, 1).ok());
  const std::string own_path = "/v1/scans/" + own.meta.scan_id.str();
  const auto mine = api.getAs(rover, own_path);
  REQUIRE(mine.status == 200);
  CHECK(nlohmann::json::parse(mine.body)["status"] == "queued");
  CHECK(api::settle(api.getAs(rover, own_path + "?wait_ms=20")).status == 200);
  CHECK(api.callAnonymous("HEAD", own_path, {{"authorization", "Bearer " + rover}}).status == 200);
  // Another rover's scan answers word for word as a scan that is not there.
  const auto theirs = api.getAs(rover, "/v1/scans/" + other.meta.scan_id.str());
  const auto missing = api.getAs(rover, "/v1/scans/" + test::idOf(3).str());
  const auto theirs_body = problemOf(theirs, 404);
  const auto missing_body = problemOf(missing, 404);
  CHECK(theirs_body["field"] == "scan_id");
  CHECK(theirs_body["detail"].get<std::string>().find(other.meta.scan_id.str()) !=
        std::string::npos);
  CHECK(theirs_body["title"] == missing_body["title"]);
  problemOf(api::settle(api.getAs(rover, "/v1/scans/" + other.meta.scan_id.str() + "?wait_ms=20")),
            404);
  // Readers read every rover's scans.
  CHECK(api.get("/v1/scans/" + other.meta.scan_id.str()).status == 200);
  CHECK(api.get(own_path).status == 200);
}

TEST_CASE(
    "a rover reads its scans' records and nothing else: not their submaps, and no remesh, which is "
    "an admin's") {
  const ApiHarness api;
  const std::string rover = api.makeToken("rover-1", storage::Role::kRover);
  const std::string admin = api.makeToken("admin-1", storage::Role::kAdmin);
  const std::string& operator_token = api.token;
  const storage::SubmapRecord own =
      test::addSquare(*api.atlas, 1, Pose::identity(), 1.0, "rover-1");
  const std::string scan_path = "/v1/scans/" + own.scan_id.str();
  // Its own scan's record, done, names the submap...
  const auto record = api.getAs(rover, scan_path);
  REQUIRE(record.status == 200);
  CHECK(nlohmann::json::parse(record.body)["submap_id"] == own.id.value);
  // ...which it may not read: a rover reads its scans' records only.
  problemOf(api.getAs(rover, "/v1/submaps/" + std::to_string(own.id.value)), 403);
  problemOf(api.getAs(rover, "/v1/submaps/" + std::to_string(own.id.value) + "/mesh"), 403);
  // POST /v1/scans/{id}/remesh: no token 401, a rover (its own scan) or an
  // operator 403 naming the admin role, an admin through.
  const std::string remesh = scan_path + "/remesh";
  problemOf(api.callAnonymous("POST", remesh), 401);
  for (const std::string* token : {&rover, &operator_token}) {
    const auto body =
        problemOf(api.callAnonymous("POST", remesh, {{"authorization", "Bearer " + *token}}), 403);
    CHECK_THAT(body["detail"].get<std::string>(), Catch::Contains("needs an admin token"));
  }
  CHECK(api.callAnonymous("POST", remesh, {{"authorization", "Bearer " + admin}}).status == 202);
}

TEST_CASE("a rover token may not read and the 403 names the roles needed") {
  const ApiHarness api;
  const std::string rover = api.makeToken("rover-1", storage::Role::kRover);
  const auto r = api.getAs(rover, "/v1/submaps?limit=5");
  const auto body = problemOf(r, 403);
  CHECK(body["title"] == "forbidden");
  CHECK(body["field"] == "authorization");
  const auto detail = body["detail"].get<std::string>();
  CHECK_THAT(detail, Catch::Contains("needs an operator or admin token"));
  CHECK_THAT(detail, Catch::Contains("'rover-1' is a rover token"));
  CHECK_THAT(detail, !Catch::Contains(rover));
  CHECK(wwwAuthenticateOf(r).empty());
  // The article follows the role's name.
  const std::string op = api.makeToken("ops-1", storage::Role::kOperator);
  const auto admin_only = problemOf(
      api.callAnonymous("DELETE", "/v1/graph/1", {{"authorization", "Bearer " + op}}), 403);
  CHECK_THAT(admin_only["detail"].get<std::string>(),
             Catch::Contains("'ops-1' is an operator token"));
}

TEST_CASE(
    "the token is checked before the query, so an unauthorized caller learns nothing from "
    "validation") {
  const ApiHarness api;
  problemOf(api.callAnonymous("GET", "/v1/submaps?colour=red"), 401);
  problemOf(api.callAnonymous("GET", "/v1/submaps/not-a-number"), 401);
  // Paths and methods are public knowledge (service.hpp): they answer first.
  problemOf(api.callAnonymous("GET", "/v1/nowhere"), 404);
  problemOf(api.callAnonymous("DELETE", "/v1/atlas"), 405);
}

TEST_CASE("the health check needs no token and ignores a bad one") {
  const ApiHarness api;
  CHECK(api.callAnonymous("GET", "/healthz").status == 200);
  CHECK(api.callAnonymous("GET", "/healthz", {{"authorization", "Bearer nonsense"}}).status == 200);
}

TEST_CASE("anonymous reads are refused by default and answered when the service allows them") {
  SECTION("refused by default") {
    const ApiHarness api;
    problemOf(api.callAnonymous("GET", "/v1/atlas"), 401);
    problemOf(api.callAnonymous("POST", "/v1/elevation", kJson, R"({"points": [[0, 0]]})"), 401);
  }
  SECTION("allowed") {
    const ApiHarness api(api::ServiceOptions{.allow_anonymous_reads = true});
    CHECK(api.callAnonymous("GET", "/v1/atlas").status == 200);
    CHECK(api.callAnonymous("GET", "/v1/elevation?x=1&y=2").status == 200);
    CHECK(api.callAnonymous("POST", "/v1/elevation", kJson, R"({"points": [[0, 0]]})").status ==
          200);
    // Anyone may read, so a rover may too; a token sent is still checked.
    const std::string rover = api.makeToken("rover-1", storage::Role::kRover);
    CHECK(api.getAs(rover, "/v1/atlas").status == 200);
    problemOf(api.getAs("ta_" + std::string(43, 'A'), "/v1/atlas"), 401);
    problemOf(api.callAnonymous("GET", "/v1/atlas", {{"authorization", "Basic abc"}}), 401);
  }
}

TEST_CASE("a token in the URL is refused with 400 before any lookup, even a valid one") {
  const ApiHarness api(api::ServiceOptions{.allow_anonymous_reads = true});
  const std::string& t = api.token;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/v1/atlas?access_token=" + t, "access_token"},
      {"/v1/atlas?token=" + t, "token"},
      {"/v1/atlas?Access_Token=x", "Access_Token"},
      {"/v1/atlas?%61ccess_token=x", "access_token"},
      {"/v1/submaps?limit=5&api_key=x", "api_key"},
      {"/v1/atlas?bearer", "bearer"},
      {"/v1/submaps?rover=" + t, "target"},
      {"/v1/submaps?rover=ta%5F" + t.substr(3), "target"},
      {"/v1/submaps?rover=Bearer%20" + t, "target"},
      {"/v1/submaps?rover=" + t + "%zz", "target"},
      {"/v1/scans/" + t, "target"},
      {"/healthz?token=x", "token"},
      {"/nowhere?access_token=x", "access_token"},
  };
  for (const auto& [target, field] : cases) {
    INFO(target);
    // Sent with no Authorization header and with the valid one: neither helps.
    for (const bool with_header : {false, true}) {
      const auto r = with_header ? api.get(target) : api.callAnonymous("GET", target);
      const auto body = problemOf(r, 400);
      CHECK(body["field"] == field);
      CHECK_THAT(body["detail"].get<std::string>(),
                 Catch::Contains("Authorization: Bearer") && Catch::Contains("revoke"));
      CHECK(r.body.find(t.substr(3)) == std::string::npos);
    }
  }
  // Ordinary parameters that merely look a little like one pass.
  CHECK(api.get("/v1/submaps?rover=ta_rover-1").status == 200);
  CHECK(api.get("/v1/submaps?rover=beta_" + t.substr(3)).status == 200);
}

TEST_CASE("digest comparison is exact whichever byte differs") {
  const auto a = storage::tokenDigest("ta_one");
  CHECK(storage::digestsEqual(a, a));
  CHECK(storage::digestsEqual(a, storage::tokenDigest("ta_one")));
  CHECK_FALSE(storage::digestsEqual(a, storage::tokenDigest("ta_two")));
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (const std::uint8_t bit : {0x01, 0x80}) {
      auto b = a;
      b[i] ^= bit;
      INFO("byte " << i << " bit " << int{bit});
      CHECK_FALSE(storage::digestsEqual(a, b));
      CHECK_FALSE(storage::digestsEqual(b, a));
    }
  }
  const storage::Sha256Digest zeros{};
  CHECK(storage::digestsEqual(zeros, storage::Sha256Digest{}));
}

// The routes that need a rover or an admin arrive with their handlers; the
// router's check for them is authorize(), tested here directly.
TEST_CASE("each access level takes exactly the roles DESIGN.md gives it") {
  const ApiHarness api;
  const std::string rover = api.makeToken("rover-1", storage::Role::kRover);
  const std::string admin = api.makeToken("admin-1", storage::Role::kAdmin);
  const std::string& operator_token = api.token;
  struct Case {
    api::Access access;
    const std::string* token;
    int status;  // 0: through
  };
  const Case cases[] = {
      {api::Access::kPublic, nullptr, 0},          {api::Access::kPublic, &rover, 0},
      {api::Access::kRead, nullptr, 401},          {api::Access::kRead, &rover, 403},
      {api::Access::kRead, &operator_token, 0},    {api::Access::kRead, &admin, 0},
      {api::Access::kReadOwn, nullptr, 401},       {api::Access::kReadOwn, &rover, 0},
      {api::Access::kReadOwn, &operator_token, 0}, {api::Access::kReadOwn, &admin, 0},
      {api::Access::kRover, nullptr, 401},         {api::Access::kRover, &rover, 0},
      {api::Access::kRover, &operator_token, 403}, {api::Access::kRover, &admin, 0},
      {api::Access::kAdmin, nullptr, 401},         {api::Access::kAdmin, &rover, 403},
      {api::Access::kAdmin, &operator_token, 403}, {api::Access::kAdmin, &admin, 0},
  };
  const api::ServiceOptions closed;
  for (const auto& c : cases) {
    INFO("access " << static_cast<int>(c.access) << " token " << (c.token ? *c.token : "none"));
    api::Request req;
    req.method = "PUT";
    req.target = "/v1/anything";
    if (c.token) req.headers = {{"authorization", "Bearer " + *c.token}};
    const auto caller = api::authorize(req, c.access, *api.atlas, closed);
    if (c.status == 0) {
      REQUIRE(caller.ok());
      CHECK(caller->has_value() == (c.token != nullptr && c.access != api::Access::kPublic));
    } else {
      REQUIRE_FALSE(caller.ok());
      CHECK(api::httpStatusFor(caller.error().code) == c.status);
    }
  }
  // Anonymous reads open kRead, and nothing else.
  const api::ServiceOptions open{.allow_anonymous_reads = true};
  api::Request anonymous;
  anonymous.method = "GET";
  anonymous.target = "/v1/anything";
  CHECK(api::authorize(anonymous, api::Access::kRead, *api.atlas, open).ok());
  CHECK(api::authorize(anonymous, api::Access::kReadOwn, *api.atlas, open).ok());
  CHECK_FALSE(api::authorize(anonymous, api::Access::kRover, *api.atlas, open).ok());
  CHECK_FALSE(api::authorize(anonymous, api::Access::kAdmin, *api.atlas, open).ok());
}

TEST_CASE(
    "the caller carries the token's name and role, and a rover may push only for its own rover "
    "id") {
  const ApiHarness api;
  const std::string rover = api.makeToken("rover-7", storage::Role::kRover);
  const std::string admin = api.makeToken("admin-1", storage::Role::kAdmin);
  api::Request req;
  req.method = "PUT";
  req.target = "/v1/scans/x";
  req.headers = {{"authorization", "Bearer " + rover}};
  auto caller = api::authorize(req, api::Access::kRover, *api.atlas, {});
  REQUIRE(caller.ok());
  REQUIRE(caller->has_value());
  CHECK((*caller)->name == "rover-7");
  CHECK((*caller)->role == storage::Role::kRover);

  const auto params = api::QueryParams::parse("");
  REQUIRE(params.ok());
  const api::ServiceInfo info{"test", ":memory:"};
  const api::Call as_rover{info, *api.atlas, req, *params, {}, *caller};
  CHECK(api::mayPushFor(as_rover, "rover-7").ok());
  const auto other = api::mayPushFor(as_rover, "rover-8");
  REQUIRE_FALSE(other.ok());
  CHECK(other.error().code == ErrorCode::kForbidden);
  CHECK(other.error().where == "rover_id");
  // An operator never reaches a push handler (the router stops it); if one
  // did, it could not push either.
  const api::Call as_operator{info,    *api.atlas, req,
                              *params, {},         api::Caller{"ops", storage::Role::kOperator}};
  CHECK_FALSE(api::mayPushFor(as_operator, "ops").ok());

  // A second token of the same rover, told apart by its label.
  const std::string relabelled = api.makeToken("rover-7@2027-03", storage::Role::kRover);
  req.headers = {{"authorization", "Bearer " + relabelled}};
  auto second = api::authorize(req, api::Access::kRover, *api.atlas, {});
  REQUIRE(second.ok());
  const api::Call as_second{info, *api.atlas, req, *params, {}, *second};
  CHECK(api::mayPushFor(as_second, "rover-7").ok());
  CHECK_FALSE(api::mayPushFor(as_second, "rover-7@2027-03").ok());
  CHECK_FALSE(api::mayPushFor(as_second, "rover-8").ok());

  req.headers = {{"authorization", "Bearer " + admin}};
  auto admin_caller = api::authorize(req, api::Access::kRover, *api.atlas, {});
  REQUIRE(admin_caller.ok());
  const api::Call as_admin{info, *api.atlas, req, *params, {}, *admin_caller};
  CHECK(api::mayPushFor(as_admin, "rover-8").ok());
}

TEST_CASE("bearer header values parse to exactly one token or to nothing") {
  CHECK(api::bearerToken("Bearer abc") == std::optional<std::string_view>("abc"));
  CHECK(api::bearerToken("bearer  a-b.c_d~e+f/g==") ==
        std::optional<std::string_view>("a-b.c_d~e+f/g=="));
  CHECK(api::bearerToken("Bearer abc  ") == std::optional<std::string_view>("abc"));
  for (const std::string_view bad :
       {"", "Bearer", "Bearer ", "Bearerabc", "Basic abc", "Bearer a b", "Bearer a,b",
        "Bearer =abc", "Bearer a=b", "Bearer \"abc\"", "Bearer\tabc", "Token abc"}) {
    INFO(bad);
    CHECK_FALSE(api::bearerToken(bad).has_value());
  }
}
