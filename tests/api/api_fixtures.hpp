#pragma once
// A Service over a private in-memory atlas, and plain-struct requests.

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "storage/fixtures.hpp"
#include "ta/api/service.hpp"

namespace ta::test {

struct ApiHarness {
  std::unique_ptr<storage::Atlas> atlas = memoryAtlas();
  api::Service service{{"test", ":memory:"}, *atlas};

  api::Response call(const std::string& method, const std::string& target,
                     std::vector<std::pair<std::string, std::string>> headers = {}, std::string body = {}) const {
    api::Request req;
    req.method = method;
    req.target = target;
    req.headers = std::move(headers);
    req.body = std::move(body);
    return service.handle(req);
  }
  api::Response get(const std::string& target) const { return call("GET", target); }

  // GET that must answer 200 with JSON.
  nlohmann::json getJson(const std::string& target) const {
    const auto r = get(target);
    INFO(target << " -> " << r.status << " " << r.body);
    REQUIRE(r.status == 200);
    REQUIRE(r.content_type == "application/json");
    return nlohmann::json::parse(r.body);
  }
};

// The problem+json body of a response, checked to be one with `status`.
inline nlohmann::json problemOf(const api::Response& r, int status) {
  INFO(r.status << " " << r.body);
  REQUIRE(r.status == status);
  REQUIRE(r.content_type == "application/problem+json");
  const auto body = nlohmann::json::parse(r.body);
  REQUIRE(body["status"] == status);
  return body;
}

}  // namespace ta::test
