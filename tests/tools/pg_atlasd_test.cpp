// atlasd, `atlas worker` and `atlas check` on a PostgreSQL atlas: the same
// binaries, the --db value a postgresql:// URL of a throwaway cluster
// (support/pg_cluster.hpp).
#include <stdlib.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <future>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "pg_database.hpp"
#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/child_process.hpp"
#include "support/http_client.hpp"
#include "support/pg_cluster.hpp"
#include "support/scan_http.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/change_feed.hpp"
#include "tools/run_atlas.hpp"

namespace {

using namespace std::chrono_literals;

// How many submaps the atlas at `url` holds, once it holds `n` or the
// deadline passes.
std::size_t waitForSubmaps(const std::string& url, std::size_t n) {
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  std::size_t seen = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    auto atlas = ta::storage::Atlas::open(url, {.create = false, .read_only = true});
    REQUIRE(atlas.ok());
    auto summary = (*atlas)->summary();
    REQUIRE(summary.ok());
    seen = summary->submaps;
    if (seen >= n) return seen;
    std::this_thread::sleep_for(100ms);
  }
  return seen;
}

// The atlas's change feeds listening now (storage/change_feed.hpp), by
// their application_name; with `terminate`, their connections are ended
// first (what a restarted server or a dropped link does to them).
std::int64_t changeFeeds(const std::string& url, bool terminate = false) {
  auto db = ta::storage::pg::Database::open(url, ta::storage::Database::Mode::kReadWrite);
  REQUIRE(db.ok());
  const std::string where = " FROM pg_stat_activity WHERE datname = current_database() AND " +
                            std::string("application_name = '") +
                            std::string(ta::storage::kChangeFeedApplication) +
                            "' AND pid <> pg_backend_pid()";
  auto q = (*db)->prepare(terminate ? "SELECT count(pg_terminate_backend(pid))" + where
                                    : "SELECT count(*)" + where);
  REQUIRE(q.ok());
  REQUIRE((*q)->step().value());
  return (*q)->columnInt(0);
}

// A line of a Prometheus scrape, "NAME VALUE": the value, or -1.
long metric(const std::string& scrape, const std::string& name) {
  const auto at = scrape.find("\n" + name + " ");
  return at == std::string::npos ? -1 : std::stol(scrape.substr(at + name.size() + 2));
}

}  // namespace

TEST_CASE(
    "two atlasd on one postgresql:// atlas share its queue: scans pushed to the one without mesh "
    "workers are stored once by the other, and atlas check passes on it") {
  ta::test::TempDir dir;
  const std::string url = ta::test::sharedPgCluster().createDatabase("atlasd_pg");
  const auto scans = dir.path() / "scans";
  ta::sim::CampaignParams params;
  params.scan_count = 3;
  params.lidar.target_points = 3000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, scans).ok());
  const std::string token = ta::test::addToken(url, "sim-rover-1", ta::storage::Role::kRover);

  // No ATLAS.lock for a URL: a second process on the same atlas is welcome.
  // The scans go to the one that meshes nothing; the other's worker takes
  // them from the queue they share.
  ta::test::AtlasdProcess server(ta::test::kAtlasd, url, {"--mesh-workers", "1"});
  ta::test::AtlasdProcess second(ta::test::kAtlasd, url, {"--mesh-workers", "0"});
  setenv("no_proxy", "127.0.0.1,localhost", 1);
  const auto push = ta::test::runAtlas(
      {"push", scans.string(), "--url", "http://127.0.0.1:" + std::to_string(second.port()),
       "--token", token, "--proxy", ""},
      120s);
  INFO(push.output);
  REQUIRE(push.exit_code == 0);
  CHECK(waitForSubmaps(url, 3) == 3);

  const auto check = ta::test::runAtlas({"check", "--db", url}, 120s);
  INFO(check.output);
  CHECK(check.exit_code == 0);
  CHECK(server.stop() == 0);
  CHECK(second.stop() == 0);
}

TEST_CASE(
    "on PostgreSQL a long poll on one atlasd answers when a scan pushed to another is stored by a "
    "worker process, woken by the stored scan's notice long before its poll interval, also after "
    "the listening connections were terminated") {
  const std::string url = ta::test::sharedPgCluster().createDatabase("atlasd_pg_notify");
  const std::string rover = ta::test::addToken(url, "sim-rover-1", ta::storage::Role::kRover);
  const std::string reader = ta::test::addToken(url, "ground", ta::storage::Role::kOperator);
  // A's polls read the atlas every 30 s without a notice: an answer within
  // half of that after the store can only be a wake.
  constexpr auto kInterval = 30s;
  ta::test::AtlasdProcess a(ta::test::kAtlasd, url,
                            {"--mesh-workers", "0", "--long-poll-interval-ms", "30000"});
  ta::test::AtlasdProcess b(ta::test::kAtlasd, url, {"--mesh-workers", "0"});
  REQUIRE(changeFeeds(url) == 2);

  // Both listeners lose their connections; each connects again.
  CHECK(changeFeeds(url, /*terminate*/ true) == 2);
  const auto back_by = std::chrono::steady_clock::now() + 60s;
  while (changeFeeds(url) < 2 && std::chrono::steady_clock::now() < back_by)
    std::this_thread::sleep_for(20ms);
  REQUIRE(changeFeeds(url) == 2);

  const auto scan = ta::test::simScan(1, 8, 6, 0, 3000);
  ta::test::HttpClient to_b(b.port(), rover);
  REQUIRE(ta::test::pushScan(to_b, scan).status == 202);
  auto answer = std::async(std::launch::async, [&] {
    ta::test::HttpClient to_a(a.port(), reader);
    return to_a.request("GET", "/v1/scans/" + scan.meta.scan_id.str() + "?wait_ms=60000");
  });
  // A's poll waits (its first read found the scan queued: nothing meshes
  // yet) before a worker starts.
  ta::test::HttpClient scraper(a.port(), reader);
  const auto waiting_by = std::chrono::steady_clock::now() + 60s;
  while (metric(scraper.request("GET", "/metrics").body, "ta_long_polls_waiting") != 1 &&
         std::chrono::steady_clock::now() < waiting_by)
    std::this_thread::sleep_for(20ms);
  REQUIRE(metric(scraper.request("GET", "/metrics").body, "ta_long_polls_waiting") == 1);

  ta::test::ChildProcess worker(TA_ATLAS_PATH,
                                {"worker", "--db", url, "--threads", "1", "--no-levels"}, {});
  std::optional<std::chrono::steady_clock::time_point> stored_at;
  const auto stored_by = std::chrono::steady_clock::now() + 120s;
  while (!stored_at && std::chrono::steady_clock::now() < stored_by) {
    auto atlas = ta::storage::Atlas::open(url, {.create = false, .read_only = true});
    REQUIRE(atlas.ok());
    auto record = (*atlas)->scanRecord(scan.meta.scan_id);
    REQUIRE(record.ok());
    if (record->status == ta::storage::ScanStatus::kDone)
      stored_at = std::chrono::steady_clock::now();
    else
      std::this_thread::sleep_for(20ms);
  }
  REQUIRE(stored_at);
  REQUIRE(answer.wait_for(60s) == std::future_status::ready);
  const auto answered_at = std::chrono::steady_clock::now();
  const auto reply = answer.get();
  INFO(reply.body);
  REQUIRE(reply.status == 200);
  CHECK(nlohmann::json::parse(reply.body)["status"] == "done");
  CHECK(answered_at - *stored_at < kInterval / 2);
  const std::string scrape = scraper.request("GET", "/metrics").body;
  CHECK(metric(scrape, "ta_long_poll_wakeups_total") >= 1);
  // The scan's notices, and the reconnection's "anything may have changed".
  CHECK(metric(scrape, "ta_change_notices_total") >= 2);
  worker.stop(SIGTERM, 60s);
  CHECK(a.stop() == 0);
  CHECK(b.stop() == 0);
}
