// `atlas train`, `atlas classify` and `atlas eval` as a user runs them: a
// model trained twice with one seed is the same file, it goes into an atlas
// and re-labels its submaps, eval prints the scores, and bad usage exits 2
// naming the flag.

#include <catch2/catch.hpp>
#include <fstream>
#include <sstream>

#include "storage/fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/dem.hpp"
#include "ta/terrain/classify.hpp"
#include "tools/run_atlas.hpp"

using ta::test::exitCode;
using ta::test::runAtlas;

namespace {

constexpr std::chrono::seconds kClassifyTimeout{300};

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A small labelled campaign with its class grid: 12 scans of 6000 points.
void campaign(const std::filesystem::path& dir, std::size_t scans) {
  ta::sim::CampaignParams params;
  params.scan_count = scans;
  params.lidar.target_points = 6000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, dir).ok());
  REQUIRE(ta::sim::writeDem(ta::test::site(), 1.0, dir).ok());
}

}  // namespace

TEST_CASE(
    "atlas train is deterministic for a seed, stores the model in the atlas and re-labels, eval "
    "scores it") {
  ta::test::TempDir dir;
  const auto c = dir.path() / "c";
  campaign(c, 12);
  const std::string db = (dir.path() / "a.db").string();
  const auto ingest = runAtlas({"ingest", "--no-levels", c.string(), "--db", db}, kClassifyTimeout);
  REQUIRE(exitCode(ingest) == 0);

  const auto m1 = (dir.path() / "m1.json").string(), m2 = (dir.path() / "m2.json").string();
  const auto first =
      runAtlas({"train", "--campaign", c.string(), "--out", m1, "--seed", "5", "--threads", "2"},
               kClassifyTimeout);
  INFO(first.output);
  REQUIRE(exitCode(first) == 0);
  CHECK_THAT(first.output, Catch::Contains("scan classifier:"));
  CHECK_THAT(first.output, Catch::Contains("cross-validated accuracy"));
  const auto second =
      runAtlas({"train", "--campaign", c.string(), "--out", m2, "--seed", "5", "--db", db},
               kClassifyTimeout);
  INFO(second.output);
  REQUIRE(exitCode(second) == 0);
  CHECK(slurp(m1) == slurp(m2));
  REQUIRE(ta::terrain::parseTerrainModel(slurp(m1)).ok());
  CHECK_THAT(second.output, Catch::Contains("stored model version 2"));
  CHECK_THAT(second.output, Catch::Contains("re-labelled 12 submaps"));
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    auto active = (*atlas)->activeModel();
    REQUIRE(active.ok());
    REQUIRE(active->has_value());
    CHECK((*active)->version == 2);
    CHECK((*active)->params == slurp(m1));
    auto page = (*atlas)->querySubmaps({});
    REQUIRE(page.ok());
    REQUIRE(page->submaps.size() == 12);
    for (const auto& s : page->submaps) {
      REQUIRE(s.classification);
      CHECK(s.classification->model_version == 2);
    }
  }
  // Nothing left to change: classify reports 0 changed.
  const auto classify = runAtlas({"classify", "--db", db}, kClassifyTimeout);
  INFO(classify.output);
  CHECK(exitCode(classify) == 0);
  CHECK_THAT(classify.output,
             Catch::Contains("re-labelled 12 submaps with model version 2: 0 changed"));

  for (const std::vector<std::string>& source :
       {std::vector<std::string>{"--model", m1}, std::vector<std::string>{"--db", db}}) {
    std::vector<std::string> args = {"eval", "--campaign", c.string()};
    args.insert(args.end(), source.begin(), source.end());
    const auto eval = runAtlas(args, kClassifyTimeout);
    INFO(eval.output);
    CHECK(exitCode(eval) == 0);
    CHECK_THAT(eval.output, Catch::Contains("per scan: accuracy"));
    CHECK_THAT(eval.output, Catch::Contains("per cell: accuracy"));
    CHECK_THAT(eval.output, Catch::Contains("precision"));
  }
}

TEST_CASE(
    "atlas train, classify and eval refuse bad usage and bad input with their exit codes, naming "
    "it") {
  ta::test::TempDir dir;
  const auto out = (dir.path() / "m.json").string();
  auto run = [&](const std::vector<std::string>& args) { return runAtlas(args, kClassifyTimeout); };
  const auto no_campaign = run({"train", "--out", out});
  CHECK(exitCode(no_campaign) == 2);
  CHECK_THAT(no_campaign.output, Catch::Contains("--campaign"));
  const auto no_output = run({"train", "--campaign", dir.path().string()});
  CHECK(exitCode(no_output) == 2);
  CHECK_THAT(no_output.output, Catch::Contains("--out"));
  const auto bad_seed =
      run({"train", "--campaign", dir.path().string(), "--out", out, "--seed", "x"});
  CHECK(exitCode(bad_seed) == 2);
  CHECK_THAT(bad_seed.output, Catch::Contains("--seed"));
  const auto missing = run({"train", "--campaign", (dir.path() / "nope").string(), "--out", out});
  CHECK(exitCode(missing) == 3);
  CHECK_FALSE(std::filesystem::exists(out));

  // A campaign without classes.asc cannot train the cell classifier.
  const auto c = dir.path() / "c";
  ta::sim::CampaignParams params;
  params.scan_count = 2;
  params.lidar.target_points = 3000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, c).ok());
  const auto no_truth = run({"train", "--campaign", c.string(), "--out", out});
  CHECK(exitCode(no_truth) == 3);
  CHECK_THAT(no_truth.output, Catch::Contains("classes.asc"));
  CHECK_FALSE(std::filesystem::exists(out));

  CHECK(exitCode(run({"classify"})) == 2);
  CHECK(exitCode(run({"classify", "--db", (dir.path() / "none.db").string()})) == 3);
  CHECK_FALSE(std::filesystem::exists(dir.path() / "none.db"));
  const auto both = run({"eval", "--campaign", c.string(), "--model", out, "--db", "x.db"});
  CHECK(exitCode(both) == 2);
  CHECK_THAT(both.output, Catch::Contains("exactly one of --db"));
  {
    std::ofstream bad(out);
    bad << R"({"format": "terrain-atlas class model", "format_version": 1, "scan": {"kind": "tree"}})";
  }
  const auto bad_model = run({"eval", "--campaign", c.string(), "--model", out});
  CHECK(exitCode(bad_model) == 2);
  CHECK_THAT(bad_model.output, Catch::Contains("model.scan.kind"));
}
