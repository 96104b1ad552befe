// Long polls woken by change notices (storage/change_feed.hpp,
// HttpServer::wake): on SQLite the atlas's own commit wakes a long poll of
// the same process at once, long before its interval.
#include <catch2/catch.hpp>
#include <chrono>
#include <future>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "http_server.hpp"
#include "storage/fixtures.hpp"
#include "support/http_client.hpp"
#include "support/temp_dir.hpp"
#include "ta/api/metrics.hpp"
#include "ta/api/service.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/change_feed.hpp"
#include "ta/storage/ingest.hpp"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// Longer than any store here takes: an answer before it can only come from
// a wake.
constexpr auto kInterval = 30s;

}  // namespace

TEST_CASE(
    "on SQLite a scan stored by the serving process wakes its long poll at once, not at the "
    "poll's interval") {
  ta::test::TempDir dir;
  auto atlas = ta::storage::Atlas::open((dir.path() / "atlas.db").string());
  REQUIRE(atlas.ok());
  const auto scan = ta::test::simScan(1, 8, 6, 0, 1500);
  REQUIRE((*atlas)->enqueueScan(scan, 1).ok());

  ta::api::Metrics metrics;
  ta::api::ServiceOptions options;
  options.allow_anonymous_reads = true;
  options.metrics = &metrics;
  options.long_poll_interval = kInterval;
  const ta::api::Service service({"test", "atlas.db"}, **atlas, options);
  ta::server::HttpServerConfig config;
  config.port = 0;
  ta::server::HttpServer server(config, service, {}, &metrics);
  const auto port = server.start();
  REQUIRE(port.ok());
  auto feed = ta::storage::ChangeFeed::start(**atlas, [&](std::string_view n) {
    service.changed(n);
    server.wake(n);
  });
  REQUIRE(feed.ok());
  std::thread loop([&] { server.run(1000); });

  auto answer = std::async(std::launch::async, [&] {
    ta::test::HttpClient client(*port);
    return client.request("GET", "/v1/scans/" + scan.meta.scan_id.str() + "?wait_ms=60000");
  });
  // The poll is waiting (its first read found the scan queued) before the
  // store, so what answers it is the wake.
  const auto listed_by = Clock::now() + 60s;
  while (server.waitingPolls() == 0 && Clock::now() < listed_by) std::this_thread::sleep_for(5ms);
  REQUIRE(server.waitingPolls() == 1);

  auto stored = ta::storage::processNextScan(**atlas, {});
  REQUIRE(stored.ok());
  REQUIRE(stored->has_value());
  const auto stored_at = Clock::now();
  REQUIRE(answer.wait_for(60s) == std::future_status::ready);
  const auto answered_at = Clock::now();
  const auto reply = answer.get();
  INFO(reply.body);
  REQUIRE(reply.status == 200);
  CHECK(nlohmann::json::parse(reply.body)["status"] == "done");
  // Well within the interval: the first poll after the first read would
  // have come kInterval after it.
  CHECK(answered_at - stored_at < kInterval / 2);
  const std::string scrape = metrics.render();
  CHECK(scrape.find("ta_long_poll_wakeups_total 0\n") == std::string::npos);
  CHECK(scrape.find("ta_change_notices_total 0\n") == std::string::npos);
  CHECK(server.waitingPolls() == 0);

  server.stop();
  loop.join();
}
