// `atlas report` on a small simulated campaign and on the atlas made from it:
// report.md holds the paper's tables beside ours, and every picture is
// well-formed SVG with one point per scan.

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "storage/fixtures.hpp"
#include "support/temp_dir.hpp"
#include "support/xml_check.hpp"
#include "ta/sim/campaign.hpp"
#include "tools/run_atlas.hpp"

using ta::test::countOf;
using ta::test::exitCode;
using ta::test::runAtlas;

namespace {

constexpr std::chrono::seconds kReportTimeout{300};

std::string textOf(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  REQUIRE(in);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Checks the report folder: tables, and `points` scatter points per Fig. 7
// plot over the model's decision regions; for an atlas, the class map.
void checkReport(const std::filesystem::path& out, std::size_t points, bool atlas) {
  const std::string md = textOf(out / "report.md");
  INFO(md);
  CHECK_THAT(md, Catch::Contains(
                     "| | original | target 75 % | target 80 % | target 90 % | target 95 % |"));
  CHECK_THAT(md, Catch::Contains("| avg points |") && Catch::Contains("| avg triangles |") &&
                     Catch::Contains("| avg effective ratio |") &&
                     Catch::Contains("| std of effective ratio |"));
  CHECK_THAT(md, Catch::Contains("(31233.6)") &&
                     Catch::Contains("(88.86 %)"));  // the paper's, beside ours
  CHECK_THAT(md, Catch::Contains("| | flat | hill | obstacles |") && Catch::Contains("(742.9 m)"));
  std::size_t svgs = 0;
  for (const auto& entry : std::filesystem::directory_iterator(out)) {
    if (entry.path().extension() != ".svg") continue;
    ++svgs;
    const std::string svg = textOf(entry.path());
    INFO(entry.path().filename().string());
    const auto problem = ta::test::xmlProblem(svg);
    CHECK_FALSE(problem.has_value());
    if (problem) FAIL_CHECK(*problem);
    CHECK(md.find(entry.path().filename().string()) != std::string::npos);  // linked from report.md
    const std::string name = entry.path().filename().string();
    if (name.rfind("fig7_", 0) == 0) {
      CHECK(countOf(svg, "<circle class=\"point\"") == points);
      CHECK(countOf(svg, "<rect class=\"region\"") == 64 * 48);  // the default model's regions
    }
    if (name == "class_map.svg") CHECK(countOf(svg, "<rect class=\"region\"") > 0);
    if (name.rfind("fig6_", 0) == 0) CHECK(countOf(svg, "<rect class=\"bar\"") == 2 * 18);
  }
  // For an atlas, the bound both ways as its submaps record it.
  const bool has_bounds = md.find("## The bound both ways, as stored") != std::string::npos;
  CHECK(has_bounds == atlas);
  if (atlas) {
    CHECK_THAT(md, Catch::Contains("| submaps | one-way only | max point_error_m | max "
                                   "surface_error_m | over max_error_m |"));
    CHECK_THAT(md, Catch::Contains("\n| " + std::to_string(points) + " | "));
  }
  CHECK(svgs == 4 + 3 + (atlas ? 1 : 0));
  CHECK(std::filesystem::exists(out / "class_map.svg") == atlas);
}

}  // namespace

TEST_CASE(
    "atlas report writes the paper's tables and well-formed pictures for a campaign and for its "
    "atlas") {
  ta::test::TempDir dir;
  const auto campaign = dir.path() / "c";
  ta::sim::CampaignParams params;
  params.scan_count = 6;
  params.lidar.target_points = 4000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, campaign).ok());

  const auto out = dir.path() / "report";
  const auto run =
      runAtlas({"report", "--campaign", campaign.string(), "--out", out.string()}, kReportTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  CHECK_THAT(run.output, Catch::Contains("(6 scans; Table 1 over 6)"));
  checkReport(out, 6, false);

  const std::string db = (dir.path() / "a.db").string();
  REQUIRE(exitCode(runAtlas({"ingest", "--no-levels", campaign.string(), "--db", db},
                            kReportTimeout)) == 0);
  const auto out_db = dir.path() / "report-db";
  const auto from_db = runAtlas({"report", "--db", db, "--out", out_db.string()}, kReportTimeout);
  INFO(from_db.output);
  REQUIRE(exitCode(from_db) == 0);
  checkReport(out_db, 6, true);
}

TEST_CASE("atlas report refuses bad usage with exit 2 and writes nothing") {
  ta::test::TempDir dir;
  const auto out = dir.path() / "out";
  const auto refused = [&](std::vector<std::string> args) {
    args.insert(args.begin(), "report");
    const auto run = runAtlas(args, kReportTimeout);
    INFO(run.output);
    CHECK(exitCode(run) == 2);
    CHECK_THAT(run.output, Catch::StartsWith("atlas: "));
  };
  refused({"--out", out.string()});
  refused({"--db", "x.db", "--campaign", dir.path().string(), "--out", out.string()});
  refused({"--campaign", dir.path().string()});
  refused({"--campaign", dir.path().string(), "--out", out.string(), "--threads", "-1"});
  CHECK_FALSE(std::filesystem::exists(out));
  const auto missing =
      runAtlas({"report", "--campaign", (dir.path() / "none").string(), "--out", out.string()},
               kReportTimeout);
  CHECK(exitCode(missing) == 3);
  CHECK_FALSE(std::filesystem::exists(out));
}
