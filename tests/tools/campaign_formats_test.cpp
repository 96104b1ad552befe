// Issue 21's "done when": one simulated campaign written as PCD, as LAS and
// as one ROS 2 bag (MCAP of @mcap/core and @foxglove/cdr) ingests into the
// submaps of its PLY campaign. PCD and bag meshes are bit-identical; LAS
// points are within its scale x sqrt(3), and its statistics within what the
// quantization leaves (below: 0.1 % for the range and the coverage only).
// The PCD, LAS and bag carry a colour (PCD's and the bag's packed rgb, 8
// bits; LAS format 7's, 16 bits): it rides to their meshes and changes
// nothing of the surface. Draco's decoder numbers the vertices of a mesh
// with a COLOR attribute in another order, so the PCD and bag meshes are
// the PLY's triangles bit for bit as sets, and the PCD's and the bag's are
// equal in order too; the perimeter, summed in that order, is within 1e-12.

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/bag_writer.hpp"
#include "support/point_writers.hpp"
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

constexpr std::chrono::seconds kCampaignFormatsTimeout{180};
constexpr std::size_t kCampaignScans = 3;
constexpr std::size_t kCampaignScanPoints = ta::test::kSanitized ? 1500 : 3000;
constexpr double kLasScaleM = 0.0001;  // 0.1 mm, finer than any rover LIDAR's noise

std::vector<Eigen::Vector3d> pointsIn(const ta::PointCloud& cloud, const ta::Pose& T) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : cloud.points_s) out.push_back(T.apply(p.cast<double>()));
  return out;
}

using ta::test::Stored;

Stored ingestInto(const std::filesystem::path& input, const std::string& db,
                  const std::vector<std::string>& flags = {}) {
  std::vector<std::string> args = {"ingest", input.string(), "--db", db};
  args.insert(args.end(), flags.begin(), flags.end());
  const auto run = runAtlas(args, kCampaignFormatsTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  return ta::test::storedIn(db);
}

// A mesh's triangles as their corners' coordinates, each rotated to start
// at its least corner (the winding kept): equal for the same surface
// whatever the vertex numbering.
std::multiset<std::array<float, 9>> cornersOf(const ta::Mesh& m) {
  std::multiset<std::array<float, 9>> out;
  for (const auto& t : m.triangles) {
    std::array<std::array<float, 3>, 3> c{};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) c[i][j] = m.vertices_s[t[i]][j];
    std::rotate(c.begin(), std::min_element(c.begin(), c.end()), c.end());
    std::array<float, 9> k{};
    for (int i = 0; i < 9; ++i) k[i] = c[i / 3][i % 3];
    out.insert(k);
  }
  return out;
}

void checkSameSubmap(const ta::storage::SubmapRecord& a, const ta::storage::SubmapRecord& b) {
  CHECK(a.captured_at_ms == b.captured_at_ms);
  CHECK(a.rover_id == b.rover_id);
  CHECK(a.T_WS.translation_m == b.T_WS.translation_m);
  CHECK(a.T_WS.rotation.coeffs() == b.T_WS.rotation.coeffs());
  CHECK(a.counts.input_points == b.counts.input_points);
  CHECK(a.counts.retained_points == b.counts.retained_points);
}

}  // namespace

TEST_CASE(
    "one campaign written as PCD, as LAS and as one ROS 2 bag ingests into the submaps of its "
    "PLY campaign, PCD and bag bit for bit, LAS within its scale") {
  ta::test::TempDir dir;
  const auto d = dir.path();
  const auto ply_dir = d / "ply";
  ta::sim::CampaignParams params;
  params.scan_count = kCampaignScans;
  params.lidar.target_points = kCampaignScanPoints;
  const auto campaign = ta::sim::runCampaign(ta::test::site(), params, ply_dir);
  REQUIRE(campaign.ok());

  for (const char* format : {"pcd", "las"}) std::filesystem::create_directories(d / format);
  nlohmann::json messages = nlohmann::json::array();
  for (const auto& rec : campaign->scans) {
    CAPTURE(rec.ply_file);
    const auto cloud = ta::formats::readPointFile(ply_dir / rec.ply_file);
    REQUIRE(cloud.ok());
    const auto stem = std::filesystem::path(rec.ply_file).stem().string();
    for (const char* format : {"pcd", "las"})
      std::filesystem::copy_file(ply_dir / rec.sidecar_file, d / format / rec.sidecar_file);
    // Point k's colour: the bag writer's packed rgb, in all three files.
    std::vector<std::uint32_t> packed;
    std::vector<ta::Rgb> rgb16;
    for (std::size_t k = 0; k < cloud->size(); ++k) {
      packed.push_back(ta::test::bagPackedRgb(k, false));
      rgb16.push_back({static_cast<std::uint16_t>((packed[k] >> 16) * 257),
                       static_cast<std::uint16_t>(((packed[k] >> 8) & 0xff) * 257),
                       static_cast<std::uint16_t>((packed[k] & 0xff) * 257)});
    }
    ta::test::PcdLayout pcd;
    pcd.data = ta::test::PcdData::kBinaryCompressed;
    pcd.fields.push_back({"rgb", 'U'});
    ta::test::writeBytes(
        d / "pcd" / (stem + ".pcd"),
        ta::test::writePcd(pointsIn(*cloud, ta::Pose::identity()), {}, pcd, packed));
    ta::test::LasLayout las;
    las.minor = 4;
    las.format = 7;
    las.scale = {kLasScaleM, kLasScaleM, kLasScaleM};
    las.offset = rec.meta.T_WS.translation_m.array().round();
    const auto las_path = d / "las" / (stem + ".las");
    ta::test::writeBytes(las_path,
                         ta::test::writeLas(pointsIn(*cloud, rec.meta.T_WS), {}, las, rgb16));
    // What meshing gets from the LAS: every point within the scale's
    // diagonal of the PLY's, in S.
    const auto back = ta::formats::readPointFile(las_path, rec.meta.T_WS);
    REQUIRE(back.ok());
    REQUIRE(back->cloud.size() == cloud->size());
    double worst_m = 0;
    for (std::size_t k = 0; k < cloud->size(); ++k)
      worst_m = std::max(worst_m, double((back->cloud.points_s[k] - cloud->points_s[k]).norm()));
    CHECK(worst_m <= kLasScaleM * std::sqrt(3.0));
    // The bag: each scan's pose on /pose at its stamp, its cloud on /points.
    const std::int64_t t_ns = rec.meta.captured_at_ms * 1000000;
    messages.push_back(
        ta::test::poseMessage("/pose", "geometry_msgs/msg/PoseStamped", t_ns, rec.meta.T_WS));
    ta::test::CloudLayout coloured;
    coloured.rgb_name = "rgb";
    coloured.point_step = 16;
    messages.push_back(ta::test::cloudMessage("/points", t_ns, "lidar", cloud->points_s, coloured,
                                              d / (stem + ".bin")));
  }
  const auto bag = d / "campaign";
  std::filesystem::create_directories(bag);
  ta::test::writeBagWithNode(d / "plan.json", messages, bag / "campaign_0.mcap", "zstd");
  ta::test::writeBytes(bag / "metadata.yaml",
                       ta::test::bagMetadataYaml("mcap", {"campaign_0.mcap"}));

  const Stored ply = ingestInto(ply_dir, (d / "ply.db").string());
  REQUIRE(ply.submaps.size() == kCampaignScans);
  const Stored pcd = ingestInto(d / "pcd", (d / "pcd.db").string());
  const Stored las = ingestInto(d / "las", (d / "las.db").string());
  const auto& meta = campaign->scans[0].meta;
  const Stored from_bag = ingestInto(
      bag, (d / "bag.db").string(),
      {"--topic", "/points", "--pose-topic", "/pose", "--rover-id", meta.rover_id, "--sensor-model",
       meta.sensor.model, "--hfov-deg", ta::exactNumber(meta.sensor.hfov_deg), "--vfov-deg",
       ta::exactNumber(meta.sensor.vfov_deg), "--mast-height-m",
       ta::exactNumber(meta.sensor.mast_height_m), "--sensor-max-range-m",
       ta::exactNumber(meta.sensor.max_range_m)});
  for (const Stored* s : {&pcd, &las, &from_bag}) REQUIRE(s->submaps.size() == kCampaignScans);

  for (std::size_t i = 0; i < kCampaignScans; ++i) {
    CAPTURE(i);
    const auto& p = ply.submaps[i];
    CHECK(pcd.submaps[i].scan_id == p.scan_id);
    CHECK(las.submaps[i].scan_id == p.scan_id);
    for (const Stored* s : {&pcd, &from_bag, &las}) checkSameSubmap(s->submaps[i], p);
    CHECK_FALSE(ply.meshes[i].hasColour());
    for (const Stored* s : {&pcd, &from_bag}) {
      CHECK(s->meshes[i].vertexCount() == ply.meshes[i].vertexCount());
      CHECK(cornersOf(s->meshes[i]) == cornersOf(ply.meshes[i]));
      CHECK(s->meshes[i].colour_bits == 8);
      CHECK(s->meshes[i].colour.size() == s->meshes[i].vertexCount());
      for (const auto& f : ta::meshing::kStatisticFields) {
        CAPTURE(f.name);
        if (std::string_view(f.name) == "perimeter_m") {
          CHECK(s->submaps[i].statistics.*f.member ==
                Approx(p.statistics.*f.member).epsilon(1e-12));
        } else {
          CHECK(s->submaps[i].statistics.*f.member == p.statistics.*f.member);
        }
      }
    }
    CHECK(pcd.meshes[i].vertices_s == from_bag.meshes[i].vertices_s);
    CHECK(pcd.meshes[i].triangles == from_bag.meshes[i].triangles);
    for (const auto& f : ta::meshing::kStatisticFields) {
      CAPTURE(f.name);
      CHECK(pcd.submaps[i].statistics.*f.member == from_bag.submaps[i].statistics.*f.member);
    }
    // The same colours at the same vertices, PCD's and the bag's.
    CHECK(pcd.meshes[i].colour == from_bag.meshes[i].colour);
    // LAS: 16 bits, every channel one of the 8-bit ones x 257.
    CHECK(las.meshes[i].colour_bits == 16);
    REQUIRE(las.meshes[i].colour.size() == las.meshes[i].vertexCount());
    std::size_t not_widened = 0;
    for (const auto& c : las.meshes[i].colour) {
      for (const std::uint16_t v : c) not_widened += v % 257 != 0;
    }
    CHECK(not_widened == 0);
    // LAS: the quantization moves points by up to 0.17 mm, and the meshes
    // part ways at two points. (1) The simulator's raster is regular, so
    // Delaunay ties are everywhere: moving one point by one float ulp
    // already changes the triangulation and the greedy decimation's
    // collapses (count-weighted mean slope 6.57 to 6.41 deg on scan 0).
    // (2) Long shadow slivers sit at the shadow filter's 89.7 deg incidence
    // threshold, where 0.1 mm across a 2 cm wide sliver turns its normal by
    // a few tenths of a degree: 97 of them are removed from a PLY scan, 36
    // from its LAS twin. So the 0.1 % holds for the range and the
    // coverage; the areas move with the shadows' slivers (0.11 % total,
    // 1.1 % projected on the obstacles scan), the perimeter with the
    // boundary's zigzag (8 %; 17 % on the sanitizer build's smaller scans),
    // the count-weighted slopes with the
    // triangles' count (up to 20 %: not held here). Heights are held to the
    // 15 mm bound, area-weighted slopes to 1 degree.
    const auto& l = las.submaps[i];
    const auto near = [&](const char* name, double relative, double absolute) {
      CAPTURE(name);
      const auto& f = ta::meshing::kStatisticFields[ta::meshing::statisticFieldIndex(name)];
      CHECK(l.statistics.*f.member ==
            Approx(p.statistics.*f.member).epsilon(relative).margin(absolute));
    };
    near("effective_range_m", 0.001, 0);
    near("coverage_pct", 0.001, 0);
    near("total_area_m2", 0.005, 0);
    near("projected_area_m2", 0.02, 0);
    near("coverage_max_range_pct", 0.02, 0);
    near("perimeter_m", 0.25, 0);
    near("max_elevation_m", 0, 0.015);
    near("relief_m", 0, 0.015);
    near("mean_slope_area_deg", 0, 1.0);
  }
}
