// atlasd, `atlas worker` and `atlas check` on a PostgreSQL atlas: the same
// binaries, the --db value a postgresql:// URL of a throwaway cluster
// (support/pg_cluster.hpp).
#include <stdlib.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/pg_cluster.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/storage/atlas.hpp"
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
