// Service::admit: what the transport decides from a request's header before
// it reads the body, answered exactly as handle() would answer.
#include <catch2/catch.hpp>
#include <string>

#include "api/api_fixtures.hpp"
#include "ta/api/service.hpp"

namespace {

using ta::test::ApiHarness;
using ta::test::problemOf;

constexpr const char* kScan = "/v1/scans/a7000000-0000-4000-8000-000000000001";

ta::api::Request headerOnly(const std::string& method, const std::string& target,
                            const std::string& bearer = {}) {
  ta::api::Request req;
  req.method = method;
  req.target = target;
  req.headers.emplace_back("content-type", "multipart/form-data; boundary=x");
  req.headers.emplace_back("content-length", "67108864");
  if (!bearer.empty()) req.headers.emplace_back("authorization", "Bearer " + bearer);
  return req;
}

}  // namespace

TEST_CASE("a push without a token is refused from its header with handle's own 401") {
  const ApiHarness api;
  const auto header = headerOnly("PUT", kScan);
  const auto admission = api.service.admit(header);
  REQUIRE(admission.refusal);
  CHECK_FALSE(admission.authenticated);
  const auto problem = problemOf(*admission.refusal, 401);
  CHECK(problem["field"] == "authorization");
  const auto handled = api.service.handle(header);
  CHECK(handled.status == admission.refusal->status);
  CHECK(handled.body == admission.refusal->body);
  CHECK(admission.refusal->route == "/v1/scans/{}");
}

TEST_CASE("an operator's push is refused from its header with 403") {
  const ApiHarness api;
  const auto admission = api.service.admit(headerOnly("PUT", kScan, api.token));
  REQUIRE(admission.refusal);
  CHECK(problemOf(*admission.refusal, 403)["field"] == "authorization");
  // Refused: whatever the token, the connection has earned nothing.
  CHECK_FALSE(admission.authenticated);
}

TEST_CASE("a rover's push is admitted from its header, authenticated") {
  const ApiHarness api;
  const auto rover = api.makeToken("rover-1", ta::storage::Role::kRover);
  const auto admission = api.service.admit(headerOnly("PUT", kScan, rover));
  CHECK_FALSE(admission.refusal);
  CHECK(admission.authenticated);
}

TEST_CASE("a public route is admitted without a token, not authenticated") {
  const ApiHarness api;
  const auto admission = api.service.admit(headerOnly("GET", "/healthz"));
  CHECK_FALSE(admission.refusal);
  CHECK_FALSE(admission.authenticated);
}

TEST_CASE("admit refuses unknown paths, wrong methods and tokens in the target as handle does") {
  const ApiHarness api;
  const auto admin = api.makeToken("ground-admin", ta::storage::Role::kAdmin);
  problemOf(*api.service.admit(headerOnly("PUT", "/nowhere", admin)).refusal, 404);
  problemOf(*api.service.admit(headerOnly("POST", "/healthz")).refusal, 405);
  const auto in_target = api.service.admit(headerOnly("PUT", "/v1/dem?access_token=x", admin));
  REQUIRE(in_target.refusal);
  CHECK(problemOf(*in_target.refusal, 400)["field"] == "access_token");
}

TEST_CASE("a handled response says whether its request carried a valid token") {
  ta::api::ServiceOptions options;
  options.allow_anonymous_reads = true;
  const ApiHarness api(options);
  CHECK(api.get("/v1/atlas").authenticated);
  CHECK_FALSE(api.callAnonymous("GET", "/v1/atlas").authenticated);
  CHECK_FALSE(api.callAnonymous("GET", "/healthz").authenticated);
  // A bad token is never authenticated, even where anyone may read.
  const auto bad =
      api.callAnonymous("GET", "/v1/atlas", {{"authorization", "Bearer ta_not-a-token"}});
  CHECK(bad.status == 401);
  CHECK_FALSE(bad.authenticated);
}
