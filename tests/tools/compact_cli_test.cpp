// `atlas compact` as a user runs it: a dry run that changes nothing, a real
// run that shrinks the atlas and keeps it sound, bad options refused.

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "storage/fixtures.hpp"
#include "support/temp_dir.hpp"
#include "support/xml_check.hpp"
#include "ta/sim/campaign.hpp"
#include "tools/run_atlas.hpp"

using ta::test::exitCode;
using ta::test::runAtlas;

namespace {

constexpr std::chrono::seconds kCompactTimeout{180};

std::string bytesOf(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// A campaign of `scans` scans ingested at target 0.75 (and `extra` flags);
// returns the atlas path.
std::string ingestedAtlas(const ta::test::TempDir& dir, std::size_t scans, std::size_t points,
                          const std::vector<std::string>& extra = {}) {
  const auto campaign = dir.path() / "c";
  ta::sim::CampaignParams params;
  params.scan_count = scans;
  params.lidar.target_points = points;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, campaign).ok());
  const std::string db = (dir.path() / "a.db").string();
  std::vector<std::string> args = {"ingest",         "--no-levels", campaign.string(), "--db", db,
                                   "--target-ratio", "0.75"};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto run = runAtlas(args, kCompactTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  return db;
}

}  // namespace

TEST_CASE(
    "atlas compact --dry-run changes no byte, and the real run re-decimates, drops raw scans and "
    "shrinks the file") {
  ta::test::TempDir dir;
  const std::string db = ingestedAtlas(dir, 4, 5000);
  const std::string original = bytesOf(db);
  const std::vector<std::string> args = {"compact", "--db",           db,     "--older-than",
                                         "0",       "--target-ratio", "0.95", "--raw-retention",
                                         "0s"};

  auto dry_args = args;
  dry_args.push_back("--dry-run");
  const auto dry = runAtlas(dry_args, kCompactTimeout);
  INFO(dry.output);
  CHECK(exitCode(dry) == 0);
  CHECK(ta::test::countOf(dry.output, "would redecimate-raw submap") == 4);
  CHECK(ta::test::countOf(dry.output, "would drop-raw scan") == 4);
  CHECK_THAT(dry.output, Catch::Contains("would save"));
  CHECK(bytesOf(db) == original);

  const auto real = runAtlas(args, kCompactTimeout);
  INFO(real.output);
  CHECK(exitCode(real) == 0);
  CHECK(ta::test::countOf(real.output, "redecimate-raw submap") == 4);
  CHECK_THAT(real.output, Catch::Contains("saved"));
  CHECK(bytesOf(db).size() < original.size());
  const auto check = runAtlas({"check", "--db", db}, kCompactTimeout);
  INFO(check.output);
  CHECK(exitCode(check) == 0);
  CHECK_THAT(check.output, Catch::Contains("ok (4 submaps, 0 raw scans checked"));

  auto atlas = ta::storage::Atlas::open(db, {.create = false});
  REQUIRE(atlas.ok());
  auto page = (*atlas)->querySubmaps({});
  REQUIRE(page.ok());
  REQUIRE(page->submaps.size() == 4);
  for (const auto& s : page->submaps) {
    CHECK(s.target_ratio == 0.95);
    CHECK(s.achieved_ratio > 0.8);
    // Direction (a) is held; direction (b) is proven anew from the raw scan
    // and recorded as it is (decimation does not hold it yet, issue 18).
    CHECK(s.point_error_m <= 0.015);
    REQUIRE(s.surface_error_m.has_value());
    CHECK(s.measured_error_m == std::max(s.point_error_m, *s.surface_error_m));
  }
}

TEST_CASE(
    "atlas compact --prove-one-way proves direction (b) of one-way submaps from their raw scans, "
    "and atlas check then warns of none") {
  ta::test::TempDir dir;
  const std::string db = ingestedAtlas(dir, 2, 3000, {"--no-prove-surface"});  // one-way only
  const auto before = runAtlas({"check", "--db", db}, kCompactTimeout);
  INFO(before.output);
  CHECK(exitCode(before) == 0);
  CHECK_THAT(before.output, Catch::Contains("0 problems, 2 one-way only)"));
  const auto run = runAtlas({"compact", "--db", db, "--prove-one-way"}, kCompactTimeout);
  INFO(run.output);
  CHECK(exitCode(run) == 0);
  CHECK(ta::test::countOf(run.output, "prove-surface submap") == 2);
  CHECK(ta::test::countOf(run.output, "no longer one-way only") == 2);
  const auto after = runAtlas({"check", "--db", db}, kCompactTimeout);
  INFO(after.output);
  CHECK(exitCode(after) == 0);
  CHECK_THAT(after.output, Catch::Contains("0 problems, 0 one-way only)"));
}

TEST_CASE(
    "atlas compact refuses bad options with exit 2 naming the flag, and a missing atlas without "
    "creating it") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  REQUIRE(ta::storage::Atlas::open(db).ok());
  const std::string original = bytesOf(db);
  const auto refused = [&](std::vector<std::string> args, const std::string& flag) {
    args.insert(args.begin(), "compact");
    const auto run = runAtlas(args, kCompactTimeout);
    INFO(run.output);
    CHECK(exitCode(run) == 2);
    CHECK_THAT(run.output, Catch::Contains("atlas: " + flag));
  };
  refused({"--db", db, "--older-than", "3x"}, "--older-than");
  refused({"--db", db, "--older-than", "-1d"}, "--older-than");
  refused({"--db", db, "--raw-retention", "ten days"}, "--raw-retention");
  refused({"--db", db, "--older-than", "0", "--target-ratio", "1.5"}, "--target-ratio");
  refused({"--db", db, "--older-than", "0", "--target-ratio", "x"}, "--target-ratio");
  refused({"--db", db, "--target-ratio", "0.9"}, "--target-ratio");
  refused({"--db", db, "--supersede", "--supersede-iou", "0"}, "--supersede-iou");
  refused({"--older-than", "0"}, "--db");
  refused({"--db", db, "stray"}, "compact");
  CHECK(bytesOf(db) == original);

  const std::string missing = (dir.path() / "missing.db").string();
  const auto run = runAtlas({"compact", "--db", missing}, kCompactTimeout);
  INFO(run.output);
  CHECK(exitCode(run) != 0);
  CHECK_FALSE(std::filesystem::exists(missing));
}
