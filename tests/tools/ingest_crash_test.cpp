// "Acknowledged means durable": `atlas ingest` is killed with SIGKILL at
// random moments; after each kill the atlas opens, `atlas check` passes, and
// every scan the child had reported as queued or stored is there.

#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "support/temp_dir.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/storage/atlas.hpp"
#include "tools/run_atlas.hpp"

namespace {

// Scan ids from whole lines starting with `verb ` (a line cut by the kill has
// no newline and does not count: the child had not finished saying it).
std::set<std::string> reported(const std::string& output, const std::string& verb) {
  std::set<std::string> ids;
  std::size_t start = 0;
  while (true) {
    const auto end = output.find('\n', start);
    if (end == std::string::npos) break;
    const std::string line = output.substr(start, end - start);
    if (line.rfind(verb + " ", 0) == 0) ids.insert(line.substr(verb.size() + 1, 36));
    start = end + 1;
  }
  return ids;
}

}  // namespace

TEST_CASE(
    "an ingest killed with SIGKILL at random moments never loses a reported scan nor corrupts the "
    "atlas") {
  ta::test::TempDir dir;
  const auto campaign = dir.path() / "campaign";
  auto site = ta::sim::Site::build({});
  REQUIRE(site.ok());
  ta::sim::CampaignParams params;
  params.scan_count = 48;
  params.lidar.target_points = 8000;
  auto written = ta::sim::runCampaign(*site, params, campaign);
  REQUIRE(written.ok());
  // An ingest of the campaign is killed again and again until it gets to
  // finish; then a fresh atlas starts over, until 20 kills have landed. How
  // many kills one atlas takes depends on the machine's speed, not on us.
  std::mt19937 rng(20261215);
  // Early kills land in open, migration and recovery; later ones mid-ingest.
  std::uniform_int_distribution<int> delay_ms(20, 300);
  int kills = 0, rounds = 0;
  std::string db;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while (kills < 20 && std::chrono::steady_clock::now() < until) {
    db = (dir.path() / ("atlas-" + std::to_string(++rounds) + ".db")).string();
    // Created up front, so `atlas check` (read-only: it never migrates)
    // always finds an atlas; a kill during the very first open leaves none.
    REQUIRE(ta::storage::Atlas::open(db).ok());
    std::set<std::string> queued, stored;
    while (kills < 20) {
      const ta::test::Run run = ta::test::runAtlas(
          {"ingest", "--no-levels", campaign.string(), "--db", db, "--threads", "1",
           // kills here are not the scan's fault: never give up on one
           "--max-attempts", "100"},
          std::chrono::milliseconds(delay_ms(rng)));
      for (const auto& id : reported(run.output, "queued")) queued.insert(id);
      for (const auto& id : reported(run.output, "stored")) stored.insert(id);
      if (run.killed) ++kills;
      INFO("round " << rounds << ", after kill " << kills << "; child said:\n" << run.output);

      const ta::test::Run check =
          ta::test::runAtlas({"check", "--db", db}, std::chrono::seconds(60));
      INFO("atlas check said: " << check.output);
      REQUIRE_FALSE(check.killed);
      REQUIRE(ta::test::exitCode(check) == 0);

      auto atlas = ta::storage::Atlas::open(db, {.create = false});
      REQUIRE(atlas.ok());
      for (const auto& id : queued)
        REQUIRE((*atlas)->scanRecord(ta::ScanId::parse(id).value()).ok());
      for (const auto& id : stored) {
        auto rec = (*atlas)->scanRecord(ta::ScanId::parse(id).value());
        REQUIRE(rec.ok());
        CHECK(rec->status == ta::storage::ScanStatus::kDone);
        CHECK(rec->submap.has_value());
      }
      if (!run.killed) {
        // It finished before the kill: every scan is there, once.
        CHECK(ta::test::exitCode(run) == 0);
        CHECK((*atlas)->summary()->submaps == 48);
        break;
      }
    }
  }
  CHECK(kills >= 20);

  // A last uninterrupted run finishes the campaign, each scan once.
  const ta::test::Run last = ta::test::runAtlas(
      {"ingest", "--no-levels", campaign.string(), "--db", db, "--max-attempts", "100"},
      std::chrono::seconds(300));
  INFO("last run said:\n" << last.output);
  REQUIRE_FALSE(last.killed);
  CHECK(WEXITSTATUS(last.status) == 0);
  auto atlas = ta::storage::Atlas::open(db, {.create = false});
  REQUIRE(atlas.ok());
  auto summary = (*atlas)->summary();
  REQUIRE(summary.ok());
  CHECK(summary->submaps == 48);
  CHECK(summary->scans_done == 48);
  CHECK((*atlas)->check()->ok());
}
