// `atlas copy` as operators run it: a file atlas served by atlasd copied to
// PostgreSQL and back, `atlas check` passing on every end, and its refusals
// with their exit codes (the copy itself is tested in
// tests/storage/copy_test.cpp).
#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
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
