#include "ta/sim/campaign.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "support/temp_dir.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/sidecar.hpp"
#include "ta/sim/lidar.hpp"

namespace {

namespace fs = std::filesystem;
using ta::TerrainClass;
using ta::sim::CampaignParams;
using ta::sim::Site;

const Site& siteWithSeed(std::uint64_t seed) {
  static std::map<std::uint64_t, Site> sites;
  auto it = sites.find(seed);
  if (it == sites.end()) {
    ta::sim::SiteParams params;
    params.seed = seed;
    it = sites.emplace(seed, Site::build(params).value()).first;
  }
  return it->second;
}

// A small campaign: three scans (one per intended class) of ~3000 points.
CampaignParams smallCampaign() {
  CampaignParams params;
  params.scan_count = 3;
  params.lidar.target_points = 3000;
  return params;
}

// Every file of a folder, by name, with its bytes.
std::map<std::string, std::string> folderBytes(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    files[entry.path().filename().string()] = ta::formats::readFileBytes(entry.path()).value();
  }
  return files;
}

ta::sim::CampaignReport run(const Site& site, const CampaignParams& params, const fs::path& dir) {
  auto report = ta::sim::runCampaign(site, params, dir);
  REQUIRE(report.ok());
  return std::move(report).value();
}

}  // namespace

TEST_CASE(
    "the same seed and options write byte-identical campaign files, whatever the thread count") {
  ta::test::TempDir dir;
  CampaignParams params = smallCampaign();
  params.lidar.threads = 1;
  run(siteWithSeed(1), params, dir.path() / "a");
  params.lidar.threads = 2;
  run(siteWithSeed(1), params, dir.path() / "b");
  params.lidar.threads = 1;
  run(siteWithSeed(2), params, dir.path() / "c");

  const auto a = folderBytes(dir.path() / "a");
  const auto b = folderBytes(dir.path() / "b");
  const auto c = folderBytes(dir.path() / "c");
  REQUIRE(a.size() == 3 * 2 + 1);  // three PLY + sidecar pairs and the manifest
  CHECK(a.count("manifest.json") == 1);
  CHECK(a.count("scan_002.ply") == 1);
  REQUIRE(b.size() == a.size());
  for (const auto& [name, bytes] : a) {
    INFO(name);
    REQUIRE(b.count(name) == 1);
    CHECK(b.at(name) == bytes);
  }
  // Another seed: other terrain, poses, noise and ids in every file.
  REQUIRE(c.size() == a.size());
  for (const auto& [name, bytes] : a) {
    INFO(name);
    CHECK(c.at(name) != bytes);
  }
}

TEST_CASE("a campaign writes readable scans whose sidecars, files and manifest agree") {
  ta::test::TempDir dir;
  const CampaignParams params = smallCampaign();
  const auto report = run(siteWithSeed(1), params, dir.path());
  REQUIRE(report.scans.size() == 3);
  const std::string manifest =
      ta::formats::readFileBytes(dir.path() / report.manifest_file).value();
  CHECK(manifest.find("\"class_counts\"") != std::string::npos);
  CHECK(manifest.find("\"seed\": 1") != std::string::npos);
  CHECK(manifest.find("threads") ==
        std::string::npos);  // never changes the output, so not recorded
  for (const auto& rec : report.scans) {
    INFO(rec.ply_file);
    CHECK(rec.ply_file == "scan_00" + std::to_string(rec.index) + ".ply");
    const auto cloud = ta::formats::readPointFile(dir.path() / rec.ply_file);
    REQUIRE(cloud.ok());
    CHECK(cloud->size() == rec.point_count);
    CHECK(rec.point_count == Approx(3000).epsilon(0.1));
    const auto meta = ta::formats::parseSidecar(
        ta::formats::readFileBytes(dir.path() / rec.sidecar_file).value());
    REQUIRE(meta.ok());
    CHECK(meta->scan_id == ta::sim::deriveScanId(1, rec.index));
    CHECK(meta->scan_id == rec.meta.scan_id);
    CHECK(meta->rover_id == params.rover_id);
    CHECK(meta->captured_at_ms ==
          params.base_time_ms + static_cast<std::int64_t>(rec.index) * params.time_step_ms);
    REQUIRE(meta->truth);
    CHECK(meta->truth->terrain_class == rec.meta.truth->terrain_class);
    CHECK(manifest.find(rec.meta.scan_id.str()) != std::string::npos);
    CHECK(manifest.find("\"" + rec.sidecar_file + "\"") != std::string::npos);
  }
}

TEST_CASE("sampled campaign poses are valid rover placements aimed at their intended class") {
  const Site& site = siteWithSeed(1);
  CampaignParams params = smallCampaign();
  params.scan_count = 6;
  ta::test::TempDir dir;
  const auto report = run(site, params, dir.path());
  REQUIRE(report.scans.size() == 6);
  int labelled_as_intended = 0;
  for (const auto& rec : report.scans) {
    INFO("scan " << rec.index);
    CHECK(rec.intended == static_cast<TerrainClass>(rec.index % 3));
    const auto placed = ta::sim::placeRover(site, rec.pose, params.lidar);
    REQUIRE(placed.ok());
    CHECK(ta::sim::checkCampaignPose(site, *placed, params.edge_margin_m).ok());
    labelled_as_intended += rec.meta.truth->terrain_class == rec.intended;
  }
  // The label comes from the full scan, not the intent, but aiming works.
  CHECK(labelled_as_intended >= 5);
}

TEST_CASE("campaign poses are found in the rock field, where most draws are invalid") {
  // Regression: 60 draws in all used to find no valid pose for about half of
  // the obstacle scans, so any campaign of more than a few scans failed.
  const Site& site = siteWithSeed(1);
  const CampaignParams params = smallCampaign();
  for (std::size_t index = 2; index < 2 + 3 * 25; index += 3) {
    INFO("scan " << index);
    const auto pose = ta::sim::chooseCampaignPose(site, params, index, TerrainClass::kObstacles);
    REQUIRE(pose.ok());
    CHECK(pose->x_m >= ta::sim::kRockFieldStartXM);
    const auto again = ta::sim::chooseCampaignPose(site, params, index, TerrainClass::kObstacles);
    CHECK(again->x_m == pose->x_m);
    CHECK(again->yaw_deg == pose->yaw_deg);
  }
}

TEST_CASE("given poses are scanned exactly, in order, and labelled by what they saw") {
  ta::test::TempDir dir;
  CampaignParams params = smallCampaign();
  params.poses = {{22, 15, 0}, {50, 5, 90}};
  params.scan_count = 91;  // ignored when poses are given
  const auto report = run(siteWithSeed(1), params, dir.path());
  REQUIRE(report.scans.size() == 2);
  CHECK(report.scans[0].pose.x_m == 22);
  CHECK(report.scans[1].pose.yaw_deg == 90);
  CHECK(report.scans[0].meta.truth->terrain_class == TerrainClass::kHill);
  CHECK(report.scans[1].meta.truth->terrain_class == TerrainClass::kObstacles);
  CHECK(report.scans[1].intended == TerrainClass::kObstacles);
  CHECK(fs::exists(dir.path() / "scan_000.ply"));
  CHECK(fs::exists(dir.path() / "scan_001.json"));
  CHECK_FALSE(fs::exists(dir.path() / "scan_002.ply"));
  const std::string manifest = ta::formats::readFileBytes(dir.path() / "manifest.json").value();
  CHECK(manifest.find("\"poses\": \"given\"") != std::string::npos);
}

TEST_CASE(
    "a scan at a given pose has an id of its own: not the sampled campaign's, other at another "
    "pose, the same for the same arguments") {
  ta::test::TempDir dir;
  CampaignParams one = smallCampaign();
  one.poses = {{22, 15, 0}};
  CampaignParams other = one;
  other.poses = {{50, 5, 90}};
  const auto a = run(siteWithSeed(1), one, dir.path() / "a");
  const auto again = run(siteWithSeed(1), one, dir.path() / "again");
  const auto b = run(siteWithSeed(1), other, dir.path() / "b");
  const ta::ScanId id_a = a.scans.at(0).meta.scan_id;
  CHECK(id_a == again.scans.at(0).meta.scan_id);
  CHECK_FALSE(id_a == b.scans.at(0).meta.scan_id);
  // The seed-1 campaign's first scan id, which every --at scan had before.
  CHECK_FALSE(id_a == ta::sim::deriveScanId(1, 0));
  CHECK_FALSE(b.scans.at(0).meta.scan_id == ta::sim::deriveScanId(1, 0));
  // Two given poses in one campaign differ too, and the sidecar carries the id.
  CampaignParams both = smallCampaign();
  both.poses = {{22, 15, 0}, {50, 5, 90}};
  const auto two = run(siteWithSeed(1), both, dir.path() / "two");
  CHECK_FALSE(two.scans.at(0).meta.scan_id == two.scans.at(1).meta.scan_id);
  const std::string sidecar =
      ta::formats::readFileBytes(dir.path() / "a" / "scan_000.json").value();
  CHECK(sidecar.find(id_a.str()) != std::string::npos);
  // A sampled campaign keeps its index-keyed ids.
  const auto sampled = run(siteWithSeed(1), smallCampaign(), dir.path() / "sampled");
  CHECK(sampled.scans.at(0).meta.scan_id == ta::sim::deriveScanId(1, 0));
}

TEST_CASE(
    "campaign parameter validation rejects bad values with the field named and writes nothing") {
  struct Case {
    CampaignParams params;
    const char* where;
  };
  auto with = [](auto change) {
    CampaignParams p = smallCampaign();
    change(p);
    return p;
  };
  const std::vector<Case> cases = {
      {with([](CampaignParams& p) { p.scan_count = 10001; }), "campaign.scan_count"},
      {with([](CampaignParams& p) {
         p.poses.assign(10001, {10, 10, 0});
       }),
       "campaign.poses"},
      {with([](CampaignParams& p) { p.rover_id = "rover one"; }), "campaign.rover_id"},
      {with([](CampaignParams& p) { p.rover_id = ""; }), "campaign.rover_id"},
      {with([](CampaignParams& p) { p.time_step_ms = -1; }), "campaign.time_step_ms"},
      {with([](CampaignParams& p) { p.edge_margin_m = 0.1; }), "campaign.edge_margin_m"},
      {with([](CampaignParams& p) { p.lidar.noise_sigma_m = 1; }), "lidar.noise_sigma_m"},
  };
  ta::test::TempDir dir;
  for (const Case& c : cases) {
    INFO(c.where);
    const auto status = ta::sim::validateCampaignParams(c.params);
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().where == c.where);
    const auto out = dir.path() / "never";
    const auto report = ta::sim::runCampaign(siteWithSeed(1), c.params, out);
    REQUIRE_FALSE(report.ok());
    CHECK(report.error().code == ta::ErrorCode::kInvalid);
    CHECK(report.error().where == c.where);
    CHECK_FALSE(fs::exists(out));
  }
  CHECK(ta::sim::validateCampaignParams(smallCampaign()).ok());
}

TEST_CASE("a campaign into a folder that cannot be created fails with an I/O error") {
  ta::test::TempDir dir;
  const fs::path file = dir.path() / "a-file";
  std::ofstream(file) << "not a folder";
  const auto report = ta::sim::runCampaign(siteWithSeed(1), smallCampaign(), file / "out");
  REQUIRE_FALSE(report.ok());
  CHECK(report.error().code == ta::ErrorCode::kIo);
}

TEST_CASE("a pose on a rock, in a crater or on the pipe is not a campaign pose") {
  const Site& site = siteWithSeed(1);
  const ta::sim::LidarParams lidar;
  auto check = [&](ta::sim::RoverPose2d pose) {
    return ta::sim::checkCampaignPose(site, ta::sim::placeRover(site, pose, lidar).value(), 2.0);
  };
  CHECK(check({10, 8, 180}).ok());
  const auto crater = check({47, 9, 0});
  REQUIRE_FALSE(crater.ok());
  CHECK(crater.error().where == "pose");
  CHECK_FALSE(check({9, 24, 90}).ok());  // on the pipe
  CHECK_FALSE(check({1, 15, 0}).ok());   // inside the 2 m edge margin
  CHECK_FALSE(check({34, 15, 0}).ok());  // on the cliff
  const auto& rocks = site.rocks();
  const auto big =
      std::find_if(rocks.begin(), rocks.end(), [](const auto& r) { return r.semi_major_m > 0.4; });
  REQUIRE(big != rocks.end());
  CHECK_FALSE(check({big->x_m, big->y_m, 0}).ok());
}
