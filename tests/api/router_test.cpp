#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "api/api_fixtures.hpp"
#include "ta/api/service.hpp"

using ta::test::ApiHarness;
using ta::test::problemOf;

TEST_CASE("the health endpoint answers ok with the program version") {
  const ApiHarness api;
  const auto body = api.getJson("/healthz");
  CHECK(body["status"] == "ok");
  CHECK(body["version"] == "test");
}

TEST_CASE("unknown routes and wrong methods answer problem+json") {
  const ApiHarness api;
  CHECK(problemOf(api.get("/nowhere?x=1"), 404)["title"] == "not_found");
  problemOf(api.get("/v1/submaps/"), 404);
  problemOf(api.get("/v1/submaps/1/mesh/extra"), 404);
  problemOf(api.get("/v1"), 404);

  const auto wrong = api.call("POST", "/healthz");
  problemOf(wrong, 405);
  REQUIRE(wrong.headers.size() == 1);
  CHECK(wrong.headers[0].first == "Allow");
  CHECK(wrong.headers[0].second == "GET, HEAD");
}

TEST_CASE("every known path answers a wrong method with 405 and its Allow list") {
  const ApiHarness api;
  const struct {
    const char* path;
    const char* method;
    const char* allow;
  } cases[] = {
      {"/v1/atlas", "DELETE", "GET, HEAD"},
      {"/v1/submaps", "DELETE", "GET, HEAD"},
      {"/v1/submaps/1", "PUT", "GET, HEAD, DELETE"},
      {"/v1/submaps/1/mesh", "DELETE", "GET, HEAD"},
      {"/v1/submaps/1/pose", "PUT", "PATCH"},
      {"/v1/scans/a7000000-0000-4000-8000-000000000001", "DELETE", "GET, HEAD, PUT"},
      {"/v1/elevation", "DELETE", "GET, HEAD, POST"},
      {"/v1/classification", "DELETE", "GET, HEAD"},
      {"/v1/dem", "DELETE", "GET, HEAD, PUT"},
      {"/v1/graph", "DELETE", "GET, HEAD, POST"},
      {"/v1/graph/1", "GET", "DELETE"},
  };
  for (const auto& [path, method, allow] : cases) {
    INFO(path);
    const auto r = api.call(method, path);
    problemOf(r, 405);
    REQUIRE(r.headers.size() == 1);
    CHECK(r.headers[0] == std::pair<std::string, std::string>("Allow", allow));
  }
}

TEST_CASE("HEAD is answered like GET wherever GET is allowed") {
  const ApiHarness api;
  const auto get = api.get("/v1/atlas");
  const auto head = api.call("HEAD", "/v1/atlas");
  CHECK(head.status == 200);
  CHECK(head.body == get.body);  // the transport drops it, keeping Content-Length
}

TEST_CASE("query strings are percent-decoded and refuse bad escapes, repeats and unknown names") {
  const ApiHarness api;
  // %2C is a comma, "+" is a plus sign.
  CHECK(api.getJson("/v1/submaps?bbox=0%2C0%2C1%2C%2B1")["submaps"].empty());
  CHECK(api.getJson("/v1/submaps?from=2027-01-01T00:00:00+02:00")["submaps"].empty());
  CHECK(api.getJson("/v1/submaps?&&limit=5&")["submaps"].empty());

  CHECK(problemOf(api.get("/v1/submaps?bbox=0,0,1,1%"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/submaps?bbox=0,0,1,1%zz"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/submaps?bbox=0,0,1,1%0a"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/submaps?li%mit=3"), 400)["field"] == "query");
  CHECK(problemOf(api.get("/v1/submaps?=3"), 400)["field"] == "query");
  CHECK(problemOf(api.get("/v1/submaps?limit=3&limit=4"), 400)["field"] == "limit");
  const auto unknown = problemOf(api.get("/v1/submaps?bbox=0,0,1,1&colour=red"), 400);
  CHECK(unknown["field"] == "colour");
  CHECK_THAT(unknown["detail"].get<std::string>(), Catch::Contains("bbox"));
  CHECK(problemOf(api.get("/v1/atlas?verbose=1"), 400)["field"] == "verbose");
  std::string many = "/v1/submaps?";
  for (int i = 0; i < 40; ++i) many += "p" + std::to_string(i) + "=1&";
  CHECK(problemOf(api.get(many), 400)["field"] == "query");
}

TEST_CASE("every error code maps to one HTTP status") {
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kInvalid) == 400);
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kNotFound) == 404);
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kConflict) == 409);
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kUnsupported) == 415);
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kUnprocessable) == 422);
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kCorrupt) == 500);
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kBusy) == 503);
  const auto p = ta::api::problemFor(ta::Error::invalid("pose.q", "not a unit quaternion"));
  CHECK(p.status == 400);
  const auto body = nlohmann::json::parse(p.body);
  CHECK(body["field"] == "pose.q");
  CHECK(body["detail"] == "not a unit quaternion");
}
