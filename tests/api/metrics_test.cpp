#include "ta/api/metrics.hpp"

#include <regex>
#include <sstream>

#include <catch2/catch.hpp>

#include "api/api_fixtures.hpp"
#include "ta/api/service.hpp"

using namespace ta;

namespace {

// Every line is a comment or `name{labels} value` (the text format 0.0.4).
void requireExpositionFormat(const std::string& text) {
  static const std::regex sample(R"(^[a-zA-Z_:][a-zA-Z0-9_:]*(\{([a-zA-Z_][a-zA-Z0-9_]*="([^"\\]|\\.)*",?)*\})? -?[0-9.e+\-]+(Inf)?$)");
  std::istringstream lines(text);
  std::string line;
  int samples = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("# HELP ", 0) == 0 || line.rfind("# TYPE ", 0) == 0) continue;
    INFO(line);
    REQUIRE(std::regex_match(line, sample));
    ++samples;
  }
  CHECK(samples > 0);
}

}  // namespace

TEST_CASE("request metrics count by route pattern and status, with cumulative latency buckets") {
  api::Metrics m;
  m.observeRequest("/v1/submaps/{}", "GET", 200, 0.003);
  m.observeRequest("/v1/submaps/{}", "GET", 200, 0.2);
  m.observeRequest("/v1/submaps/{}", "GET", 404, 0.001);
  m.observeRequest("", "BREW\"", 400, 0.0001);
  m.observeStage("decimate", 0.04);
  m.countScan("stored");
  const std::string text = m.render();
  requireExpositionFormat(text);
  CHECK_THAT(text, Catch::Contains("ta_http_requests_total{route=\"/v1/submaps/{}\",method=\"GET\",status=\"200\"} 2"));
  CHECK_THAT(text, Catch::Contains("ta_http_requests_total{route=\"/v1/submaps/{}\",method=\"GET\",status=\"404\"} 1"));
  // A method nobody knows is folded, never a label of its own.
  CHECK_THAT(text, Catch::Contains("ta_http_requests_total{route=\"none\",method=\"other\",status=\"400\"} 1"));
  CHECK_THAT(text, Catch::Contains(
                       "ta_http_request_duration_seconds_bucket{route=\"/v1/submaps/{}\",method=\"GET\",le=\"0.005\"} 2"));
  CHECK_THAT(text, Catch::Contains(
                       "ta_http_request_duration_seconds_bucket{route=\"/v1/submaps/{}\",method=\"GET\",le=\"+Inf\"} 3"));
  CHECK_THAT(text, Catch::Contains("ta_meshing_stage_seconds_bucket{stage=\"decimate\",le=\"0.05\"} 1"));
  CHECK_THAT(text, Catch::Contains("ta_ingest_scans_total{outcome=\"stored\"} 1"));
}

TEST_CASE("GET /metrics adds the atlas's gauges at scrape time") {
  test::ApiHarness api;
  const auto r = api.get("/metrics");
  REQUIRE(r.status == 200);
  CHECK_THAT(r.content_type, Catch::StartsWith("text/plain; version=0.0.4"));
  requireExpositionFormat(r.body);
  CHECK_THAT(r.body, Catch::Contains("ta_atlas_submaps 0"));
  CHECK_THAT(r.body, Catch::Contains("ta_atlas_scans{status=\"queued\"} 0"));
  CHECK_THAT(r.body, Catch::Contains("ta_ingest_pending_scans 0"));
  CHECK(api.service.handle({"GET", "/metrics?x=1", {}, {}}).status == 400);
}
