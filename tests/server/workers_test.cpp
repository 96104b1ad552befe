// Several processes on one atlas's queue: atlasd with --mesh-workers 0
// accepting pushes over HTTP, and `atlas worker` processes meshing them,
// one of which is killed mid-scan (leases, schema/0013).
#include <signal.h>
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/atlas_worker_process.hpp"
#include "support/atlasd_process.hpp"
#include "support/child_process.hpp"
#include "support/http_client.hpp"
#include "support/scan_http.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/storage/atlas.hpp"

using nlohmann::json;

namespace {

using namespace std::chrono_literals;
using ta::test::awaitScan;
using ta::test::kAtlasd;
using ta::test::pushScan;
using Worker = ta::test::AtlasWorkerProcess;

}  // namespace

TEST_CASE(
    "atlasd meshing nothing and two atlas workers store every pushed scan once, and the scan of a "
    "worker killed mid-mesh is finished by the other once its lease ends") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  const std::string admin = ta::test::addToken(db, "ground-admin", ta::storage::Role::kAdmin);
  ta::test::AtlasdProcess server(kAtlasd, db, {"--mesh-workers", "0", "--no-levels"});
  ta::test::HttpClient client(server.port(), admin);
  auto a = std::make_unique<Worker>(db);
  auto b = std::make_unique<Worker>(db);
  REQUIRE_FALSE(a->waitFor("info worker atlas=").empty());
  REQUIRE_FALSE(b->waitFor("info worker atlas=").empty());

  // A large scan first, so that whoever claims it is still meshing it when
  // it is killed; then the campaign.
  const ta::Scan big = ta::test::simScan(699, 10, 6, 0, 60000);
  REQUIRE(pushScan(client, big).status == 202);
  const std::string claimed_big = "claimed scan=" + big.meta.scan_id.str() + " attempt=1";
  std::string line_a, line_b;
  for (int i = 0; i < 600 && line_a.empty() && line_b.empty(); ++i) {
    line_a = a->waitFor(claimed_big, 0s);
    line_b = b->waitFor(claimed_big, 0s);
    if (line_a.empty() && line_b.empty()) std::this_thread::sleep_for(10ms);
  }
  REQUIRE((line_a.empty() != line_b.empty()));
  std::unique_ptr<Worker>& victim = line_a.empty() ? b : a;
  std::unique_ptr<Worker>& survivor = line_a.empty() ? a : b;
  const int killed = victim->stop(SIGKILL);
  CHECK(WIFSIGNALED(killed));
  const std::vector<std::string> victim_stored = victim->stored();
  const std::string victim_log = victim->log();
  INFO("killed worker said:\n" << victim_log);
  CHECK(victim_log.find("stored scan=" + big.meta.scan_id.str()) == std::string::npos);

  const auto campaign = ta::test::campaignScans(6, 6000, 700);
  for (const auto& scan : campaign) REQUIRE(pushScan(client, scan).status == 202);
  std::vector<ta::Scan> all = campaign;
  all.push_back(big);
  for (const auto& scan : all) {
    const auto record = awaitScan(client, scan.meta.scan_id);
    INFO(record.dump() << "\nsurvivor said:\n" << survivor->log());
    CHECK(record["status"] == "done");
  }
  // The killed claim's lease ended and the survivor took the scan again.
  const std::string retaken =
      survivor->waitFor("claimed scan=" + big.meta.scan_id.str() + " attempt=2", 0s);
  INFO("survivor said:\n" << survivor->log());
  CHECK_FALSE(retaken.empty());
  CHECK(awaitScan(client, big.meta.scan_id)["attempts"] == 2);

  // Every scan stored once: one stored line each, across both workers, and
  // one submap each.
  std::map<std::string, int> stored;
  for (const auto& id : victim_stored) ++stored[id];
  for (const auto& id : survivor->stored()) ++stored[id];
  CHECK(stored.size() == all.size());
  for (const auto& scan : all) CHECK(stored[scan.meta.scan_id.str()] == 1);
  const auto atlas = json::parse(client.request("GET", "/v1/atlas").body);
  CHECK(atlas["submaps"] == all.size());
  CHECK(atlas["scans_done"] == all.size());

  // SIGTERM: the survivor stops claiming and exits 0.
  const int status = survivor->stop(SIGTERM);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK_FALSE(survivor->waitFor("info stopped", 0s).empty());
}

TEST_CASE(
    "atlasd meshing nothing still answers 503 past its queue limit, and takes pushes again once a "
    "worker has drained the queue") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "atlas.db").string();
  const std::string admin = ta::test::addToken(db, "ground-admin", ta::storage::Role::kAdmin);
  ta::test::AtlasdProcess server(
      kAtlasd, db, {"--mesh-workers", "0", "--ingest-queue-limit", "2", "--no-levels"});
  ta::test::HttpClient client(server.port(), admin);
  const auto scans = ta::test::campaignScans(4, 3000, 700);
  REQUIRE(pushScan(client, scans[0]).status == 202);
  REQUIRE(pushScan(client, scans[1]).status == 202);
  const auto refused = pushScan(client, scans[2]);
  CHECK(refused.status == 503);
  CHECK(std::stoi(refused.header("Retry-After")) >= 1);
  // Nothing meshes them in atlasd.
  std::this_thread::sleep_for(1500ms);
  CHECK(json::parse(client.request("GET", "/v1/atlas").body)["scans_queued"] == 2);

  Worker worker(db);
  for (int i = 0; i < 2; ++i) CHECK(awaitScan(client, scans[i].meta.scan_id)["status"] == "done");
  // atlasd counts what is pending from the atlas every second.
  int status = 0;
  for (int i = 0; i < 100 && status != 202; ++i) {
    status = pushScan(client, scans[2]).status;
    if (status != 202) std::this_thread::sleep_for(100ms);
  }
  CHECK(status == 202);
  CHECK(awaitScan(client, scans[2].meta.scan_id)["status"] == "done");
}
