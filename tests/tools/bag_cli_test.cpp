// `atlas ingest BAG --topic ...` on ROS 2 bags written by @mcap/core and
// @foxglove/cdr (tests/js/write_bag.mjs), and rosbag2 .db3 bags of their
// CDR: a simulated campaign as one bag ingests into the submaps of its PLY
// campaign bit for bit; clouds without a pose within 0.5 s are refused by
// stamp; damaged bags change nothing.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/bag_writer.hpp"
#include "support/sanitized.hpp"
#include "support/temp_dir.hpp"
#include "ta/core/number_text.hpp"
#include "ta/formats/files.hpp"
#include "ta/meshing/statistics_fields.hpp"
#include "ta/sim/campaign.hpp"
#include "tools/run_atlas.hpp"
#include "tools/stored_submaps.hpp"

using ta::test::exitCode;
using ta::test::runAtlas;

namespace {

constexpr std::chrono::seconds kBagCliTimeout{180};
constexpr std::size_t kBagScanPoints = ta::test::kSanitized ? 1500 : 3000;

using ta::test::Stored;
using ta::test::storedIn;

std::vector<std::string> bagFlags(const ta::SensorInfo& sensor, const std::string& rover) {
  return {"--topic",
          "/points",
          "--pose-topic",
          "/pose",
          "--rover-id",
          rover,
          "--sensor-model",
          sensor.model,
          "--hfov-deg",
          ta::exactNumber(sensor.hfov_deg),
          "--vfov-deg",
          ta::exactNumber(sensor.vfov_deg),
          "--mast-height-m",
          ta::exactNumber(sensor.mast_height_m),
          "--sensor-max-range-m",
          ta::exactNumber(sensor.max_range_m)};
}

ta::test::Run ingestBag(const std::filesystem::path& bag, const std::string& db,
                        std::vector<std::string> flags) {
  std::vector<std::string> args = {"ingest", "--no-levels", bag.string(), "--db", db};
  args.insert(args.end(), flags.begin(), flags.end());
  return runAtlas(args, kBagCliTimeout);
}

std::int64_t stampOf(const ta::ScanMeta& meta) {
  return meta.captured_at_ms * 1000000;
}

}  // namespace

TEST_CASE(
    "a campaign written as one ROS 2 bag, MCAP or db3, ingests into the submaps of its PLY "
    "campaign bit for bit, and again is skipped") {
  ta::test::TempDir dir;
  const auto ply_dir = dir.path() / "ply";
  ta::sim::CampaignParams params;
  params.scan_count = 2;
  params.lidar.target_points = kBagScanPoints;
  const auto campaign = ta::sim::runCampaign(ta::test::site(), params, ply_dir);
  REQUIRE(campaign.ok());

  // One bag of the campaign: each scan's pose on /pose at its stamp (and a
  // farther one 0.3 s before that must not be used), its cloud on /points.
  nlohmann::json messages = nlohmann::json::array();
  ta::test::CloudLayout f64;  // the .db3's clouds in another layout
  f64.xyz_type = 8;
  f64.x_offset = 8;
  f64.y_offset = 16;
  f64.z_offset = 0;
  f64.point_step = 28;
  f64.is_bigendian = true;
  std::vector<nlohmann::json> db3_clouds;
  for (const auto& rec : campaign->scans) {
    const auto cloud = ta::formats::readPointFile(ply_dir / rec.ply_file);
    REQUIRE(cloud.ok());
    const std::int64_t t = stampOf(rec.meta);
    ta::Pose other = rec.meta.T_WS;
    other.translation_m.x() += 1.0;
    messages.push_back(
        ta::test::poseMessage("/pose", "geometry_msgs/msg/PoseStamped", t - 300000000, other));
    messages.push_back(
        ta::test::poseMessage("/pose", "geometry_msgs/msg/PoseStamped", t, rec.meta.T_WS));
    messages.push_back(ta::test::cloudMessage("/points", t, "lidar", cloud->points_s, {},
                                              dir.path() / (rec.ply_file + ".bin")));
  }
  const auto mcap_bag = dir.path() / "campaign_mcap";
  std::filesystem::create_directories(mcap_bag);
  const auto cdr_dir = dir.path() / "cdr";
  std::filesystem::create_directories(cdr_dir);
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, mcap_bag / "campaign_mcap_0.mcap",
                             "zstd", cdr_dir);
  ta::test::writeBytes(mcap_bag / "metadata.yaml",
                       ta::test::bagMetadataYaml("mcap", {"campaign_mcap_0.mcap"}));
  // The .db3 bag: the same messages, the clouds as FLOAT64 big-endian,
  // every message zstd-compressed.
  nlohmann::json db3_messages = messages;
  for (auto& m : db3_messages) {
    if (m.at("topic") != "/points") continue;
    const std::string file = m.at("msg").at("points_file");
    std::vector<Eigen::Vector3f> points;
    const std::string raw = ta::test::readBytes(file);
    for (std::size_t i = 0; i + 12 <= raw.size(); i += 12) {
      Eigen::Vector3f p;
      std::memcpy(p.data(), raw.data() + i, 12);
      points.push_back(p);
    }
    m = ta::test::cloudMessage("/points", std::stoll(m.at("log_time_ns").get<std::string>()),
                               "lidar", points, f64, file);
  }
  const auto db3_cdr = dir.path() / "db3_cdr";
  std::filesystem::create_directories(db3_cdr);
  ta::test::writeBagWithNode(dir.path() / "plan.json", db3_messages, {}, "", db3_cdr);
  const auto db3_bag = dir.path() / "campaign_db3";
  std::filesystem::create_directories(db3_bag);
  ta::test::writeDb3(db3_bag / "campaign_db3_0.db3", db3_messages, db3_cdr, true);
  ta::test::writeBytes(db3_bag / "metadata.yaml",
                       ta::test::bagMetadataYaml("sqlite3", {"campaign_db3_0.db3"}, "message"));

  const auto ply_db = (dir.path() / "ply.db").string();
  const auto ply_run =
      runAtlas({"ingest", "--no-levels", ply_dir.string(), "--db", ply_db}, kBagCliTimeout);
  INFO(ply_run.output);
  REQUIRE(exitCode(ply_run) == 0);
  const Stored ply = storedIn(ply_db);
  REQUIRE(ply.submaps.size() == 2);
  const auto& meta = campaign->scans[0].meta;
  for (const auto& bag : {mcap_bag, db3_bag}) {
    CAPTURE(bag.filename().string());
    const auto db = (dir.path() / (bag.filename().string() + ".db")).string();
    const auto run = ingestBag(bag, db, bagFlags(meta.sensor, meta.rover_id));
    INFO(run.output);
    REQUIRE(exitCode(run) == 0);
    CHECK_THAT(run.output, Catch::Contains("2 stored") && Catch::Contains("0 clouds refused"));
    const Stored got = storedIn(db);
    REQUIRE(got.submaps.size() == 2);
    for (std::size_t i = 0; i < 2; ++i) {
      CAPTURE(i);
      const auto& a = got.submaps[i];
      const auto& b = ply.submaps[i];
      CHECK(a.captured_at_ms == b.captured_at_ms);
      CHECK(a.rover_id == b.rover_id);
      CHECK(a.T_WS.translation_m == b.T_WS.translation_m);
      CHECK(a.T_WS.rotation.coeffs() == b.T_WS.rotation.coeffs());
      CHECK(a.counts.input_points == b.counts.input_points);
      CHECK(got.meshes[i].vertices_s == ply.meshes[i].vertices_s);
      CHECK(got.meshes[i].triangles == ply.meshes[i].triangles);
      for (const auto& f : ta::meshing::kStatisticFields) {
        CAPTURE(f.name);
        CHECK(a.statistics.*f.member == b.statistics.*f.member);
      }
      CHECK(a.scan_id.str()[14] == '5');  // UUIDv5
    }
    const auto again = ingestBag(bag, db, bagFlags(meta.sensor, meta.rover_id));
    INFO(again.output);
    CHECK(exitCode(again) == 0);
    CHECK_THAT(again.output, Catch::Contains("2 skipped"));
  }
  // The two bags' names differ, so do their scan ids.
  CHECK(storedIn((dir.path() / "campaign_mcap.db").string()).submaps[0].scan_id !=
        storedIn((dir.path() / "campaign_db3.db").string()).submaps[0].scan_id);
}

TEST_CASE(
    "bag clouds without a pose within 0.5 s on each side are refused by stamp and gap, the "
    "others stored, and the run exits 1") {
  ta::test::TempDir dir;
  const ta::Scan scan = ta::test::simScan(4, 4.0, 8.0, 20.0, kBagScanPoints);
  constexpr std::int64_t kS = 1000000000;
  // Odometry with a covariance, which the stored pose keeps.
  std::vector<double> covariance(36, 0.0);
  for (std::size_t i = 0; i < 6; ++i) covariance[7 * i] = 0.0004 * static_cast<double>(i + 1);
  auto pose = [&](std::int64_t t) {
    return ta::test::poseMessage("/pose", "nav_msgs/msg/Odometry", t, scan.meta.T_WS, covariance);
  };
  auto cloud = [&](std::int64_t t) {
    return ta::test::cloudMessage("/points", t, "lidar", scan.cloud.points_s, {},
                                  dir.path() / ("c" + std::to_string(t) + ".bin"));
  };
  // 10 s: poses 0.2 s either side. 20 s: 0.8 s after the last before. 30 s: none after.
  const nlohmann::json messages = {
      pose(9 * kS + 800000000),  cloud(10 * kS), pose(10 * kS + 200000000),
      pose(19 * kS + 200000000), cloud(20 * kS), pose(20 * kS + 100000000),
      pose(29 * kS + 900000000), cloud(30 * kS)};
  const auto bag = dir.path() / "gaps.mcap";  // a bare .mcap, no folder
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, bag, "lz4");
  const auto db = (dir.path() / "atlas.db").string();
  const auto run = ingestBag(bag, db, {"--topic", "/points", "--pose-topic", "/pose"});
  INFO(run.output);
  CHECK(exitCode(run) == 1);
  CHECK_THAT(run.output, Catch::Contains("1 stored") && Catch::Contains("2 clouds refused"));
  CHECK_THAT(run.output, Catch::Contains("refused") && Catch::Contains("stamp 20.000000000") &&
                             Catch::Contains("0.800 s before"));
  CHECK_THAT(run.output, Catch::Contains("stamp 30.000000000") && Catch::Contains("no pose after"));
  const Stored stored = storedIn(db);
  REQUIRE(stored.submaps.size() == 1);
  CHECK(stored.submaps[0].captured_at_ms == 10000);
  CHECK(stored.submaps[0].rover_id == "ros2");
  REQUIRE(stored.submaps[0].T_WS.covariance.has_value());
  CHECK((*stored.submaps[0].T_WS.covariance)(0, 0) == 0.0004);
  CHECK((*stored.submaps[0].T_WS.covariance)(5, 5) == Approx(0.0024));
}

TEST_CASE("a bag's clouds are placed by a /tf and /tf_static chain and --map-to-site") {
  ta::test::TempDir dir;
  const ta::Scan scan = ta::test::simScan(5, 4.0, 8.0, 20.0, kBagScanPoints);
  constexpr std::int64_t kS = 1000000000;
  ta::Pose odom;
  odom.translation_m = {1.0, 2.0, 0.0};
  odom.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  ta::Pose base0, base1;
  base0.translation_m = {2.0, 0.0, 0.0};
  base1.translation_m = {4.0, 0.0, 0.0};
  ta::Pose lidar;
  lidar.translation_m = {0.1, 0.0, 0.5};
  const nlohmann::json messages = {
      ta::test::tfMessage("/tf_static", 0, "map", "odom", odom),
      ta::test::tfMessage("/tf_static", 0, "base_link", "lidar", lidar),
      ta::test::tfMessage("/tf", 5 * kS, "odom", "base_link", base0),
      ta::test::cloudMessage("/points", 5 * kS + 250000000, "lidar", scan.cloud.points_s, {},
                             dir.path() / "c.bin"),
      ta::test::tfMessage("/tf", 5 * kS + 500000000, "odom", "base_link", base1)};
  const auto bag = dir.path() / "tf_bag";
  std::filesystem::create_directories(bag);
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, bag / "tf_bag_0.mcap", "");
  const auto db = (dir.path() / "atlas.db").string();
  const auto run = ingestBag(
      bag, db, {"--topic", "/points", "--tf", "map", "--map-to-site", "100,200,-3,1,0,0,0"});
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  const Stored stored = storedIn(db);
  REQUIRE(stored.submaps.size() == 1);
  ta::Pose base_mid;
  base_mid.translation_m = {3.0, 0.0, 0.0};
  const Eigen::Isometry3d want =
      Eigen::Translation3d(100, 200, -3) * odom.isometry() * base_mid.isometry() * lidar.isometry();
  CHECK((stored.submaps[0].T_WS.isometry().matrix() - want.matrix()).norm() < 1e-9);
  // The chain asked of a frame no transform reaches: refused, by stamp.
  const auto db2 = (dir.path() / "atlas2.db").string();
  const auto broken = ingestBag(bag, db2, {"--topic", "/points", "--tf", "map:camera"});
  INFO(broken.output);
  CHECK(exitCode(broken) == 1);
  CHECK_THAT(broken.output, Catch::Contains("'camera'") && Catch::Contains("stamp 5.250000000"));
}

TEST_CASE(
    "a damaged bag, a missing pose topic or a bag without --topic is an error that changes "
    "nothing") {
  ta::test::TempDir dir;
  const ta::Scan scan = ta::test::simScan(6, 4.0, 8.0, 20.0, 500);
  nlohmann::json messages = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    const std::int64_t t = 1000000000ll * (10 + i);
    messages.push_back(
        ta::test::poseMessage("/pose", "geometry_msgs/msg/PoseStamped", t, scan.meta.T_WS));
    messages.push_back(ta::test::cloudMessage("/points", t, "lidar", scan.cloud.points_s, {},
                                              dir.path() / ("c" + std::to_string(i) + ".bin")));
  }
  const auto whole = dir.path() / "whole.mcap";
  const auto cdr = dir.path() / "cdr";
  std::filesystem::create_directories(cdr);
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, whole, "zstd", cdr, 4096);
  const std::string bytes = ta::test::readBytes(whole);
  // Cut in the last third: the first clouds read, then the cut.
  const auto cut = dir.path() / "cut.mcap";
  ta::test::writeBytes(cut, bytes.substr(0, bytes.size() * 2 / 3));
  const auto db = (dir.path() / "atlas.db").string();
  const auto damaged = ingestBag(cut, db, {"--topic", "/points", "--pose-topic", "/pose"});
  INFO(damaged.output);
  CHECK(exitCode(damaged) != 0);
  CHECK_THAT(damaged.output, Catch::Contains("cut.mcap: byte "));
  CHECK(storedIn(db).submaps.empty());
  CHECK_THAT(damaged.output, !Catch::Contains("queued"));

  const auto no_pose = ingestBag(whole, db, {"--topic", "/points", "--pose-topic", "/odom"});
  INFO(no_pose.output);
  CHECK(exitCode(no_pose) != 0);
  CHECK_THAT(no_pose.output, Catch::Contains("/odom") && Catch::Contains("no poses"));
  CHECK(storedIn(db).submaps.empty());

  // A .db3 whose second cloud's CDR says more data than it has: its row named.
  std::string second = ta::test::readBytes(cdr / "3.cdr");
  second.resize(second.size() - 10);
  ta::test::writeBytes(cdr / "3.cdr", second);
  ta::test::writeDb3(dir.path() / "bad.db3", messages, cdr, false);
  const auto bad_cdr =
      ingestBag(dir.path() / "bad.db3", db, {"--topic", "/points", "--pose-topic", "/pose"});
  INFO(bad_cdr.output);
  CHECK(exitCode(bad_cdr) == 2);
  CHECK_THAT(bad_cdr.output, Catch::Contains("bad.db3: row 4") && Catch::Contains("PointCloud2."));
  CHECK(storedIn(db).submaps.empty());

  const auto no_topic =
      runAtlas({"ingest", "--no-levels", whole.string(), "--db", db}, kBagCliTimeout);
  INFO(no_topic.output);
  CHECK(exitCode(no_topic) == 2);
  CHECK_THAT(no_topic.output, Catch::Contains("--topic"));
  const auto two_sources =
      ingestBag(whole, db, {"--topic", "/points", "--pose-topic", "/pose", "--tf", "map"});
  CHECK(exitCode(two_sources) == 2);
  const auto bad_site = ingestBag(
      whole, db, {"--topic", "/points", "--pose-topic", "/pose", "--map-to-site", "1,2,3,2,0,0,0"});
  INFO(bad_site.output);
  CHECK(exitCode(bad_site) == 2);
  CHECK_THAT(bad_site.output,
             Catch::Contains("--map-to-site") && Catch::Contains("unit quaternion"));
}
