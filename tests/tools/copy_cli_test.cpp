// `atlas copy` as operators run it: a file atlas served by atlasd copied to
// PostgreSQL and back, `atlas check` passing on every end, and its refusals
// with their exit codes (the copy itself is tested in
// tests/storage/copy_test.cpp).
#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <random>
#include <string>

#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/pg_cluster.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"
#include "tools/run_atlas.hpp"

namespace {

using namespace std::chrono_literals;
using ta::test::runAtlas;

}  // namespace

TEST_CASE(
    "atlas copy moves a file atlas that atlasd serves to PostgreSQL and back, atlas check passing "
    "on each end, and refuses what it cannot copy with its exit code") {
  ta::test::TempDir dir;
  const std::string file = (dir.path() / "a.db").string();
  const std::string back = (dir.path() / "b.db").string();
  const std::string url = ta::test::sharedPgCluster().createDatabase("copy_cli");
  {
    auto atlas = ta::storage::Atlas::open(file);
    REQUIRE(atlas.ok());
    ta::test::addSquare(**atlas, 1, ta::test::poseAt(0, 0));
    ta::test::addSquare(**atlas, 2, ta::test::poseAt(5, 0));
    REQUIRE((*atlas)->setSite({"gale", "Mars", -4.59, 137.44, -4500.0, "IAU_2015:49900"}).ok());
  }
  // The source is read in one snapshot: atlasd goes on holding it.
  ta::test::AtlasdProcess server(ta::test::kAtlasd, file);
  const auto there = runAtlas({"copy", "--from", file, "--to", url}, 120s);
  INFO(there.output);
  REQUIRE(there.exit_code == 0);
  CHECK_THAT(there.output, Catch::Contains("submaps          2 rows"));
  CHECK_THAT(there.output, Catch::Contains("check ok (2 submaps"));
  CHECK(server.stop() == 0);
  const auto home = runAtlas({"copy", "--from", url, "--to", back}, 120s);
  INFO(home.output);
  REQUIRE(home.exit_code == 0);
  for (const std::string& where : {file, url, back}) {
    const auto check = runAtlas({"check", "--db", where}, 120s);
    INFO(check.output);
    CHECK(check.exit_code == 0);
  }

  const auto again = runAtlas({"copy", "--from", file, "--to", back}, 120s);
  CHECK(again.exit_code == 1);
  CHECK_THAT(again.output,
             Catch::Contains("atlas: to: '" + back + "' is not empty (site holds 1 row)"));
  const std::string none = (dir.path() / "none.db").string();
  const std::string made = (dir.path() / "c.db").string();
  const auto missing = runAtlas({"copy", "--from", none, "--to", made}, 120s);
  CHECK(missing.exit_code == 3);
  CHECK_THAT(missing.output, Catch::Contains("atlas: from: no atlas file '" + none + "'"));
  CHECK_FALSE(std::filesystem::exists(made));
  const auto usage = runAtlas({"copy", "--from", file}, 120s);
  CHECK(usage.exit_code == 2);
  CHECK_THAT(usage.output, Catch::Contains("--to"));
}

TEST_CASE(
    "an atlas copy killed with SIGKILL at random moments leaves the destination empty or whole, "
    "and a retried copy completes it") {
  ta::test::TempDir dir;
  const std::string file = (dir.path() / "a.db").string();
  constexpr std::size_t kSubmaps = 20;  // more than a page of blobs (copy.cpp)
  {
    auto atlas = ta::storage::Atlas::open(file);
    REQUIRE(atlas.ok());
    for (std::size_t i = 0; i < kSubmaps; ++i) {
      ta::test::addSquare(**atlas, i + 1, ta::test::poseAt(3.0 * static_cast<double>(i), 0));
    }
  }
  std::mt19937 rng(20261225);
  // Early kills land in the open and the migration of the destination,
  // later ones mid-copy or in the check before the commit.
  std::uniform_int_distribution<int> delay_ms(5, 400);
  for (const bool to_pg : {false, true}) {
    int kills = 0;
    for (int round = 0; round < 6; ++round) {
      const std::string to =
          to_pg ? ta::test::sharedPgCluster().createDatabase("copy_kill_" + std::to_string(round))
                : (dir.path() / ("b" + std::to_string(round) + ".db")).string();
      INFO(to);
      for (int attempt = 0;; ++attempt) {
        REQUIRE(attempt < 5);
        const auto run = runAtlas({"copy", "--from", file, "--to", to},
                                  std::chrono::milliseconds(attempt < 3 ? delay_ms(rng) : 120'000));
        INFO("attempt " << attempt << ": " << run.output);
        if (run.killed) ++kills;
        // Absent, or an atlas that passes its check holding none or all.
        if (!to_pg && !std::filesystem::exists(to)) continue;
        auto atlas = ta::storage::Atlas::open(to, {.create = false, .read_only = true});
        if (!atlas.ok()) {
          // Killed before the new atlas's first commit (its schema): the
          // database is as it was, or the file holds nothing.
          CHECK(run.killed);
          continue;
        }
        REQUIRE(atlas.ok());
        auto check = (*atlas)->check();
        REQUIRE(check.ok());
        CHECK(check->ok());
        const auto summary = (*atlas)->summary();
        REQUIRE(summary.ok());
        // Whole (a kill after the commit, too) ends the round.
        if (summary->submaps == kSubmaps) break;
        CHECK(run.exit_code != 0);
        CHECK(summary->submaps == 0);
      }
    }
    CHECK(kills > 0);
  }
}
