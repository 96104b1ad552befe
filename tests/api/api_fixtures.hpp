#pragma once
// A Service over a private in-memory atlas, and plain-struct requests. The
// harness holds an operator token and sends it with every request that does
// not carry its own Authorization header, so tests of reads need not think
// about tokens; callAnonymous sends none, makeToken adds more.

#include <catch2/catch.hpp>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "storage/fixtures.hpp"
#include "ta/api/service.hpp"
#include "ta/storage/tokens.hpp"

namespace ta::test {

struct ApiHarness {
  ApiHarness() = default;
  explicit ApiHarness(api::ServiceOptions options)
      : service({"test", ":memory:"}, *atlas, options) {}

  std::unique_ptr<storage::Atlas> atlas = memoryAtlas();
  std::string token = makeToken("harness-operator", storage::Role::kOperator);  // sent by call()
  api::Service service{{"test", ":memory:"}, *atlas};

  // A new token of `role` stored under `name`; returns its text.
  std::string makeToken(const std::string& name, storage::Role role) const {
    auto text = storage::generateToken();
    REQUIRE(text.ok());
    REQUIRE(atlas->addToken(name, role, storage::tokenDigest(*text)).ok());
    return *text;
  }

  // The request as given, adding "Authorization: Bearer <token>" unless it
  // has an Authorization header already.
  api::Response call(const std::string& method, const std::string& target,
                     std::vector<std::pair<std::string, std::string>> headers = {},
                     std::string body = {}) const {
    bool authorized = false;
    for (const auto& h : headers) authorized = authorized || h.first == "authorization";
    if (!authorized) headers.emplace_back("authorization", "Bearer " + token);
    return callAnonymous(method, target, std::move(headers), std::move(body));
  }
  // The request exactly as given: no token unless `headers` has one.
  api::Response callAnonymous(const std::string& method, const std::string& target,
                              std::vector<std::pair<std::string, std::string>> headers = {},
                              std::string body = {}) const {
    api::Request req;
    req.method = method;
    req.target = target;
    req.headers = std::move(headers);
    req.body = std::move(body);
    auto response = service.handle(req);
    // A streamed body (api::BodyStream) read whole, as a client reads it.
    if (response.stream) response = api::settle(std::move(response));
    return response;
  }
  api::Response get(const std::string& target) const { return call("GET", target); }
  // GET with `token` as the bearer.
  api::Response getAs(const std::string& bearer, const std::string& target) const {
    return callAnonymous("GET", target, {{"authorization", "Bearer " + bearer}});
  }

  // GET that must answer 200 with JSON.
  nlohmann::json getJson(const std::string& target) const {
    const auto r = get(target);
    INFO(target << " -> " << r.status << " " << r.body);
    REQUIRE(r.status == 200);
    REQUIRE(r.content_type == "application/json");
    return nlohmann::json::parse(r.body);
  }
};

// A harness whose default token is an admin's, for the write routes.
struct AdminHarness : ApiHarness {
  AdminHarness() { token = makeToken("harness-admin", storage::Role::kAdmin); }
};

// The problem+json body of a response, checked to be one with `status`.
// The value of response header `name`, or "" when it is absent.
inline std::string headerOf(const api::Response& r, const std::string& name) {
  for (const auto& [k, v] : r.headers) {
    if (k == name) return v;
  }
  return {};
}

inline nlohmann::json problemOf(const api::Response& r, int status) {
  INFO(r.status << " " << r.body);
  REQUIRE(r.status == status);
  REQUIRE(r.content_type == "application/problem+json");
  const auto body = nlohmann::json::parse(r.body);
  REQUIRE(body["status"] == status);
  return body;
}

}  // namespace ta::test
