// "A kill at any moment leaves a valid atlas": `atlas compact` is killed with
// SIGKILL at random moments within the time a whole run takes; after each
// kill `atlas check` passes and every submap is either as it was (target
// 0.75) or wholly rewritten (0.95, fewer vertices, within its bound); a run
// after the kills resumes the last killed copy and finishes it.

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <map>
#include <random>

#include "storage/fixtures.hpp"
#include "support/sanitized.hpp"
#include "support/temp_dir.hpp"
#include "ta/sim/campaign.hpp"
#include "tools/run_atlas.hpp"

using ta::test::exitCode;
using ta::test::runAtlas;

TEST_CASE("a compaction killed with SIGKILL at random moments always leaves a sound atlas") {
  ta::test::TempDir dir;
  const auto campaign = dir.path() / "c";
  ta::sim::CampaignParams params;
  // Fewer and smaller scans under the sanitizers, where a run is many times slower.
  const std::size_t kScans = ta::test::kSanitized ? 5 : 10;
  params.scan_count = kScans;
  // Small scans: a rewrite from the raw scan proves direction (b).
  params.lidar.target_points = ta::test::kSanitized ? 1500 : 3000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, campaign).ok());
  const auto base = dir.path() / "base.db";
  {
    const auto run = runAtlas({"ingest", "--no-levels", campaign.string(), "--db", base.string(),
                               "--target-ratio", "0.75"},
                              std::chrono::seconds(300));
    INFO(run.output);
    REQUIRE(exitCode(run) == 0);
  }
  std::map<std::int64_t, std::size_t> vertices_before;
  {
    auto atlas = ta::storage::Atlas::open(base.string(), {.create = false});
    REQUIRE(atlas.ok());
    auto page = (*atlas)->querySubmaps({});
    REQUIRE(page.ok());
    for (const auto& s : page->submaps) vertices_before[s.id.value] = s.counts.vertices;
  }
  REQUIRE(vertices_before.size() == kScans);

  std::mt19937 rng(20261217);
  const int kKills = ta::test::kSanitized ? 6 : 12;
  int kills = 0, rounds = 0, finished = 0, partial = 0;  // partial: killed between two rewrites
  const auto db = dir.path() / "work.db";
  bool resumed = false;  // the current copy has been compacted in part
  const auto compactAndCheck = [&](std::chrono::milliseconds timeout) {
    if (!resumed) {
      ++rounds;
      std::filesystem::copy_file(base, db, std::filesystem::copy_options::overwrite_existing);
      std::filesystem::remove(db.string() + "-wal");
      std::filesystem::remove(db.string() + "-shm");
    }
    const auto run = runAtlas({"compact", "--db", db.string(), "--older-than", "0",
                               "--target-ratio", "0.95", "--raw-retention", "0"},
                              timeout);
    if (run.killed) ++kills;
    INFO("round " << rounds << ", after kill " << kills << "; compact said:\n" << run.output);
    const auto check = runAtlas({"check", "--db", db.string()}, std::chrono::seconds(120));
    INFO("atlas check said: " << check.output);
    REQUIRE_FALSE(check.killed);
    REQUIRE(exitCode(check) == 0);
    auto atlas = ta::storage::Atlas::open(db.string(), {.create = false, .read_only = true});
    REQUIRE(atlas.ok());
    auto page = (*atlas)->querySubmaps({});
    REQUIRE(page.ok());
    const auto submaps = page->submaps;
    REQUIRE(submaps.size() == kScans);
    std::size_t rewritten = 0;
    for (const auto& s : submaps) {
      INFO("submap " << s.id.value);
      if (s.target_ratio == 0.75) {
        CHECK(s.counts.vertices == vertices_before.at(s.id.value));
      } else {
        CHECK(s.target_ratio == 0.95);
        CHECK(s.counts.vertices < vertices_before.at(s.id.value));
        ++rewritten;
      }
      CHECK(s.point_error_m <= s.max_error_m);
    }
    if (run.killed && rewritten > 0 && rewritten < kScans) ++partial;
    resumed = run.killed;
    if (!run.killed) {
      CHECK(exitCode(run) == 0);
      CHECK(rewritten == kScans);
      ++finished;
    }
  };
  // One run to the end first: its time is the range of the kills (early
  // ones land in open and planning, later ones among the rewrites, the raw
  // drops and VACUUM), on this machine in this build.
  const auto start = std::chrono::steady_clock::now();
  compactAndCheck(std::chrono::minutes(10));
  REQUIRE(finished == 1);
  const auto whole_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                            std::chrono::steady_clock::now() - start)
                            .count();
  std::uniform_int_distribution<long> delay_ms(10, std::max<long>(50, whole_ms * 9 / 10));
  const auto until = std::chrono::steady_clock::now() + std::chrono::minutes(10);
  while (kills < kKills && std::chrono::steady_clock::now() < until)
    compactAndCheck(std::chrono::milliseconds(delay_ms(rng)));
  // Resume the last killed copy (or a fresh one) and let it finish.
  compactAndCheck(std::chrono::minutes(10));
  CHECK(kills >= kKills);
  CHECK(partial >= 1);
  CHECK(finished >= 2);
}
