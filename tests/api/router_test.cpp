#include "ta/api/service.hpp"

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

namespace {

ta::api::Response call(const std::string& method, const std::string& target) {
  const ta::api::Service service({"test", ":memory:"});
  ta::api::Request req;
  req.method = method;
  req.target = target;
  return service.handle(req);
}

}  // namespace

TEST_CASE("the health endpoint answers ok with the program version") {
  const auto r = call("GET", "/healthz");
  CHECK(r.status == 200);
  CHECK(r.content_type == "application/json");
  const auto body = nlohmann::json::parse(r.body);
  CHECK(body["status"] == "ok");
  CHECK(body["version"] == "test");
}

TEST_CASE("unknown routes and wrong methods answer problem+json") {
  const auto missing = call("GET", "/nowhere?x=1");
  CHECK(missing.status == 404);
  CHECK(missing.content_type == "application/problem+json");
  CHECK(nlohmann::json::parse(missing.body)["status"] == 404);

  const auto wrong = call("POST", "/healthz");
  CHECK(wrong.status == 405);
  REQUIRE(wrong.headers.size() == 1);
  CHECK(wrong.headers[0].first == "Allow");
}

TEST_CASE("every error code maps to one HTTP status") {
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kInvalid) == 400);
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kConflict) == 409);
  CHECK(ta::api::httpStatusFor(ta::ErrorCode::kBusy) == 503);
  const auto p = ta::api::problemFor(ta::Error::invalid("pose.q", "not a unit quaternion"));
  CHECK(p.status == 400);
  const auto body = nlohmann::json::parse(p.body);
  CHECK(body["field"] == "pose.q");
  CHECK(body["detail"] == "not a unit quaternion");
}
