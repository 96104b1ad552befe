#pragma once
// A scan's round trip over HTTP as a rover sees it: the push (PUT
// /v1/scans/{id}) and the long poll until the scan is done or failed.

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support/http_client.hpp"
#include "support/scan_push.hpp"

namespace ta::test {

inline HttpReply pushScan(HttpClient& client, const Scan& scan) {
  return client.request("PUT", "/v1/scans/" + scan.meta.scan_id.str(), scanPushBody(scan),
                        {{"Content-Type", formContentType()}});
}

// Long polls until the scan is done or failed; its record. Fails the test
// after 20 polls of 30 s.
inline nlohmann::json awaitScan(HttpClient& client, const ScanId& id) {
  for (int i = 0; i < 20; ++i) {
    const auto r = client.request("GET", "/v1/scans/" + id.str() + "?wait_ms=30000");
    REQUIRE(r.status == 200);
    auto body = nlohmann::json::parse(r.body);
    if (body["status"] == "done" || body["status"] == "failed") return body;
  }
  FAIL("scan " << id.str() << " was not processed in 10 minutes");
  return {};
}

}  // namespace ta::test
