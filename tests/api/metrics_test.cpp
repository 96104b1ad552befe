#include "ta/api/metrics.hpp"

#include <catch2/catch.hpp>
#include <cstdlib>
#include <sstream>

#include "api/api_fixtures.hpp"
#include "ta/api/service.hpp"

using namespace ta;

namespace {

bool nameChar(char c, bool first) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == ':' ||
         (!first && c >= '0' && c <= '9');
}

// `name{label="value",...} number`, the sample line of text format 0.0.4.
bool isSample(const std::string& line) {
  std::size_t i = 0;
  if (i == line.size() || !nameChar(line[i], true)) return false;
  while (i < line.size() && nameChar(line[i], false)) ++i;
  if (i < line.size() && line[i] == '{') {
    ++i;
    while (i < line.size() && line[i] != '}') {
      if (!nameChar(line[i], true)) return false;
      while (i < line.size() && nameChar(line[i], false)) ++i;
      if (line.compare(i, 2, "=\"") != 0) return false;
      i += 2;
      while (i < line.size() && line[i] != '"') i += line[i] == '\\' ? 2 : 1;
      if (i >= line.size()) return false;
      ++i;
      if (i < line.size() && line[i] == ',') ++i;
    }
    if (i == line.size()) return false;
    ++i;
  }
  if (i == line.size() || line[i] != ' ') return false;
  const std::string value = line.substr(i + 1);
  if (value == "+Inf" || value == "-Inf" || value == "NaN") return true;
  char* end = nullptr;
  std::strtod(value.c_str(), &end);
  return !value.empty() && *end == '\0';
}

// Every line is a comment or a sample.
void requireExpositionFormat(const std::string& text) {
  std::istringstream lines(text);
  std::string line;
  int samples = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("# HELP ", 0) == 0 || line.rfind("# TYPE ", 0) == 0) continue;
    INFO(line);
    REQUIRE(isSample(line));
    ++samples;
  }
  CHECK(samples > 0);
}

}  // namespace

TEST_CASE("the exposition check refuses lines that are not samples") {
  CHECK(isSample("a_b{x=\"1\",y=\"q\\\"\"} 2.5"));
  CHECK(isSample("ta_x 3"));
  CHECK_FALSE(isSample("ta x 3"));
  CHECK_FALSE(isSample("ta_x{x=1} 3"));
  CHECK_FALSE(isSample("ta_x{x=\"1\" 3"));
  CHECK_FALSE(isSample("ta_x three"));
  CHECK_FALSE(isSample("9ta 3"));
}

TEST_CASE("request metrics count by route pattern and status, with cumulative latency buckets") {
  api::Metrics m;
  m.observeRequest("/v1/submaps/{}", "GET", 200, 0.003);
  m.observeRequest("/v1/submaps/{}", "GET", 200, 0.2);
  m.observeRequest("/v1/submaps/{}", "GET", 404, 0.001);
  m.observeRequest("", "BREW\"", 400, 0.0001);
  m.observeStage("decimate", 0.04);
  m.countScan("stored");
  m.countConnection("evicted");
  m.countConnection("evicted");
  const std::string text = m.render();
  requireExpositionFormat(text);
  CHECK_THAT(
      text,
      Catch::Contains(
          "ta_http_requests_total{route=\"/v1/submaps/{}\",method=\"GET\",status=\"200\"} 2"));
  CHECK_THAT(
      text,
      Catch::Contains(
          "ta_http_requests_total{route=\"/v1/submaps/{}\",method=\"GET\",status=\"404\"} 1"));
  // A method nobody knows is folded, never a label of its own.
  CHECK_THAT(text, Catch::Contains(
                       "ta_http_requests_total{route=\"none\",method=\"other\",status=\"400\"} 1"));
  CHECK_THAT(text, Catch::Contains("ta_http_request_duration_seconds_bucket{route=\"/v1/submaps/"
                                   "{}\",method=\"GET\",le=\"0.005\"} 2"));
  CHECK_THAT(text, Catch::Contains("ta_http_request_duration_seconds_bucket{route=\"/v1/submaps/"
                                   "{}\",method=\"GET\",le=\"+Inf\"} 3"));
  CHECK_THAT(text,
             Catch::Contains("ta_meshing_stage_seconds_bucket{stage=\"decimate\",le=\"0.05\"} 1"));
  CHECK_THAT(text, Catch::Contains("ta_ingest_scans_total{outcome=\"stored\"} 1"));
  CHECK_THAT(text, Catch::Contains("ta_http_connections_total{outcome=\"evicted\"} 2"));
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
  // An in-memory atlas answers region queries from the database alone.
  CHECK_THAT(r.body, Catch::Contains("ta_region_queries_total{from=\"memory\"} 0"));
  CHECK_THAT(r.body, Catch::Contains("ta_region_index_reads_total 0"));
  CHECK(api.service.handle({"GET", "/metrics?x=1", {}, {}}).status == 400);
}

TEST_CASE(
    "metrics count change notices heard and the long polls they woke, and the polls waiting") {
  api::Metrics m;
  m.countNotice();
  m.countNotice();
  m.countWakeups(3);
  m.setWaitingPolls(4);
  const std::string text = m.render();
  requireExpositionFormat(text);
  CHECK_THAT(text, Catch::Contains("\nta_change_notices_total 2\n"));
  CHECK_THAT(text, Catch::Contains("\nta_long_poll_wakeups_total 3\n"));
  CHECK_THAT(text, Catch::Contains("\nta_long_polls_waiting 4\n"));
}

TEST_CASE("change notices are counted and free cached answers without changing one") {
  api::Metrics metrics;
  api::ServiceOptions options;
  options.metrics = &metrics;
  test::ApiHarness api(options);
  test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  const auto before = api.get("/v1/submaps?bbox=-10,-10,10,10");
  REQUIRE(before.status == 200);
  // Named, malformed, whole-table and "anything" notices alike.
  for (const char* n : {"submaps:1", "submaps:x", "site", "*", "scans:4"}) api.service.changed(n);
  const auto after = api.get("/v1/submaps?bbox=-10,-10,10,10");
  CHECK(after.status == 200);
  CHECK(after.body == before.body);
  CHECK_THAT(metrics.render(), Catch::Contains("\nta_change_notices_total 5\n"));
}
