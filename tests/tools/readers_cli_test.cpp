// `atlas mesh` and `atlas ingest` on the point formats rovers write: PCD and
// LAS meshed as their PLY twin, LAZ refused with a conversion, and the CSA
// dataset's .xyz + .gt pair meshed and ingested with the .gt's pose.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/point_writers.hpp"
#include "support/sanitized.hpp"
#include "support/temp_dir.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/las.hpp"
#include "ta/formats/ply.hpp"
#include "ta/formats/sidecar.hpp"
#include "ta/formats/xyz.hpp"
#include "tools/run_atlas.hpp"

using ta::test::exitCode;
using ta::test::runAtlas;

namespace {

constexpr std::chrono::seconds kReadersCliTimeout{120};
// Scans small enough for the sanitizers' budget, large enough to mesh.
constexpr std::size_t kReadersScanPoints = ta::test::kSanitized ? 1500 : 3000;

std::string slurpFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void putFile(const std::filesystem::path& p, const std::string& bytes) {
  REQUIRE(ta::formats::writeFileBytes(p, bytes).ok());
}

std::vector<Eigen::Vector3d> pointsIn(const ta::Scan& scan, const ta::Pose& T) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : scan.cloud.points_s) out.push_back(T.apply(p.cast<double>()));
  return out;
}

// The CSA dataset's .gt: T_WS as 16 numbers, row-major.
std::string csaGt(const ta::Pose& T_WS) {
  const Eigen::Matrix4d m = T_WS.isometry().matrix();
  std::string out;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.17g%s", m(r, c), c == 3 ? "\n" : " ");
      out += buf;
    }
  }
  return out;
}

ta::test::Run meshRun(std::vector<std::string> args) {
  args.insert(args.begin(), "mesh");
  return runAtlas(args, kReadersCliTimeout);
}

}  // namespace

TEST_CASE(
    "atlas mesh meshes a scan written as PCD and as LAS as it meshes its PLY, and refuses LAZ") {
  ta::test::TempDir dir;
  const ta::Scan scan = ta::test::simScan(1, 4.0, 8.0, 20.0, kReadersScanPoints);
  const auto d = dir.path();
  putFile(d / "scan.ply",
          ta::formats::writePly(scan.cloud, ta::formats::PlyEncoding::kBinaryLittleEndian));
  putFile(d / "scan.json", ta::formats::writeSidecar(scan.meta));
  ta::test::PcdLayout pcd;
  pcd.data = ta::test::PcdData::kBinaryCompressed;
  putFile(d / "scan.pcd", ta::test::writePcd(pointsIn(scan, ta::Pose::identity()), {}, pcd));

  const auto ply = meshRun({(d / "scan.ply").string(), "--sidecar", (d / "scan.json").string(),
                            "-o", (d / "ply_mesh.ply").string()});
  INFO(ply.output);
  REQUIRE(exitCode(ply) == 0);
  const auto from_pcd = meshRun({(d / "scan.pcd").string(), "--sidecar", (d / "scan.json").string(),
                                 "-o", (d / "pcd_mesh.ply").string()});
  INFO(from_pcd.output);
  REQUIRE(exitCode(from_pcd) == 0);
  CHECK(slurpFile(d / "pcd_mesh.ply") == slurpFile(d / "ply_mesh.ply"));

  // The scan's pose as VIEWPOINT, points in W: no sidecar needed.
  ta::test::PcdLayout in_site;
  in_site.viewpoint = scan.meta.T_WS;
  in_site.fields = {{"x", 'F', 8}, {"y", 'F', 8}, {"z", 'F', 8}};
  putFile(d / "site.pcd", ta::test::writePcd(pointsIn(scan, scan.meta.T_WS), {}, in_site));
  const auto viewpoint = meshRun({(d / "site.pcd").string(), "-o", (d / "v.ply").string()});
  INFO(viewpoint.output);
  CHECK(exitCode(viewpoint) == 0);

  ta::test::LasLayout las;
  las.minor = 4;
  las.format = 6;
  putFile(d / "scan.las", ta::test::writeLas(pointsIn(scan, scan.meta.T_WS), {}, las));
  const auto no_pose = meshRun({(d / "scan.las").string(), "-o", (d / "l.ply").string()});
  CHECK(exitCode(no_pose) == 2);
  CHECK_THAT(no_pose.output, Catch::Contains("scan.las: las") && Catch::Contains("sidecar"));
  CHECK_FALSE(std::filesystem::exists(d / "l.ply"));
  const auto with_pose = meshRun({(d / "scan.las").string(), "--sidecar",
                                  (d / "scan.json").string(), "-o", (d / "l.ply").string()});
  INFO(with_pose.output);
  CHECK(exitCode(with_pose) == 0);

  std::string laz = slurpFile(d / "scan.las");
  laz[ta::test::kLasPointFormatAt] = static_cast<char>(0x86);
  putFile(d / "scan.laz", laz);
  const auto refused = meshRun({(d / "scan.laz").string(), "--sidecar", (d / "scan.json").string(),
                                "-o", (d / "z.ply").string()});
  CHECK(exitCode(refused) == 2);
  CHECK_THAT(refused.output, Catch::Contains("LAZ") && Catch::Contains("las2las"));
}

TEST_CASE("a CSA .xyz + .gt pair is meshed with the .gt's pose and ingested folder-wise, once") {
  ta::test::TempDir dir;
  const ta::Scan scan = ta::test::simScan(2, 4.0, 8.0, 20.0, kReadersScanPoints);
  const auto csa = dir.path() / "csa";
  std::filesystem::create_directories(csa);
  putFile(csa / "scan1.xyz", ta::formats::writeXyz(scan.cloud));
  putFile(csa / "scan1.gt", csaGt(scan.meta.T_WS));

  // The same points and pose through a sidecar with the default sensor.
  ta::ScanMeta twin = scan.meta;
  twin.sensor = ta::SensorInfo{};
  putFile(dir.path() / "twin.json", ta::formats::writeSidecar(twin));
  const auto from_gt = meshRun({(csa / "scan1.xyz").string(), "-o", (dir.path() / "a.ply").string(),
                                "--stats", (dir.path() / "a.json").string()});
  INFO(from_gt.output);
  REQUIRE(exitCode(from_gt) == 0);
  const auto from_sidecar =
      meshRun({(csa / "scan1.xyz").string(), "--sidecar", (dir.path() / "twin.json").string(), "-o",
               (dir.path() / "b.ply").string(), "--stats", (dir.path() / "b.json").string()});
  INFO(from_sidecar.output);
  REQUIRE(exitCode(from_sidecar) == 0);
  const auto a = nlohmann::json::parse(slurpFile(dir.path() / "a.json")).at("statistics");
  const auto b = nlohmann::json::parse(slurpFile(dir.path() / "b.json")).at("statistics");
  for (const char* key : {"max_elevation_m", "projected_area_m2", "relief_m"}) {
    CAPTURE(key);
    CHECK(a.at(key).get<double>() == Approx(b.at(key).get<double>()).epsilon(1e-9));
  }

  const std::string db = (dir.path() / "atlas.db").string();
  const auto ingest =
      runAtlas({"ingest", "--no-levels", csa.string(), "--db", db}, kReadersCliTimeout);
  INFO(ingest.output);
  REQUIRE(exitCode(ingest) == 0);
  CHECK_THAT(ingest.output, Catch::Contains("1 stored"));
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    const auto page = (*atlas)->querySubmaps({});
    REQUIRE(page.ok());
    REQUIRE(page->submaps.size() == 1);
    const auto& s = page->submaps[0];
    CHECK(s.rover_id == "csa");
    CHECK((s.T_WS.translation_m - scan.meta.T_WS.translation_m).norm() < 1e-9);
    CHECK(s.T_WS.rotation.angularDistance(scan.meta.T_WS.rotation) < 1e-9);
  }
  const auto again =
      runAtlas({"ingest", "--no-levels", csa.string(), "--db", db}, kReadersCliTimeout);
  INFO(again.output);
  CHECK(exitCode(again) == 0);
  CHECK_THAT(again.output, Catch::Contains("1 skipped"));
}

TEST_CASE(
    "LAS files of the tests' writer read the same through loaders.gl's LAS loader and ours, "
    "colour included") {
  INFO("loaders.gl is installed by `make deps` (npm ci in " << TA_JS_DIR << ")");
  REQUIRE(std::filesystem::exists(std::filesystem::path(TA_JS_DIR) / "node_modules" /
                                  "@loaders.gl" / "las"));
  ta::test::TempDir dir;
  const ta::Scan scan = ta::test::simScan(3, 4.0, 8.0, 20.0, 300);
  const std::vector<Eigen::Vector3d> points_w = pointsIn(scan, scan.meta.T_WS);
  std::vector<std::uint16_t> intensity;
  for (std::size_t i = 0; i < points_w.size(); ++i)
    intensity.push_back(static_cast<std::uint16_t>(i * 211));
  std::vector<ta::Rgb> rgb;
  for (std::size_t i = 0; i < points_w.size(); ++i) {
    rgb.push_back({static_cast<std::uint16_t>(i * 211), static_cast<std::uint16_t>(65535 - i * 97),
                   static_cast<std::uint16_t>((i * 7919) % 65536)});
  }
  // loaders.gl reads LAS 1.2 and 1.3 in point formats 0-3.
  for (const int minor : {2, 3}) {
    for (int format = 0; format <= 3; ++format) {
      CAPTURE(minor, format);
      ta::test::LasLayout layout;
      layout.minor = minor;
      layout.format = format;
      layout.scale = {0.001, 0.0005, 0.00025};
      layout.offset = {3, 7, -1};
      const std::string bytes = ta::test::writeLas(points_w, intensity, layout, rgb);
      const auto path = dir.path() / "scan.las";
      putFile(path, bytes);
      const auto run = ta::test::runProgram(
          TA_NODE_PATH, {std::string(TA_JS_DIR) + "/check_las.mjs", path.string()});
      INFO(run.output);
      REQUIRE(run.exit_code == 0);
      const auto theirs = nlohmann::json::parse(run.output.substr(0, run.output.find('\n')));
      REQUIRE(theirs.at("count") == points_w.size());
      // Ours with the identity pose: the site-frame coordinates as floats.
      const auto ours = ta::formats::readLas(bytes, ta::Pose::identity());
      REQUIRE(ours.ok());
      REQUIRE(ours->size() == points_w.size());
      std::size_t differing = 0;
      double worst_m = 0;
      for (std::size_t i = 0; i < points_w.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
          const double v = theirs.at("positions").at(3 * i + static_cast<std::size_t>(k));
          if (static_cast<float>(v) != ours->points_s[i][k]) ++differing;
          worst_m = std::max(worst_m, std::abs(v - points_w[i][k]));
        }
        if (theirs.at("intensity").at(i) != intensity[i]) ++differing;
      }
      CHECK(differing == 0);
      // Formats 2 and 3 have colour: loaders.gl gives its 8-bit top.
      const bool coloured = format >= 2;
      REQUIRE(ours->hasColour() == coloured);
      REQUIRE(theirs.at("colour").size() == (coloured ? 3 * points_w.size() : 0));
      std::size_t off = 0;
      for (std::size_t i = 0; coloured && i < points_w.size(); ++i) {
        CHECK(ours->colour[i] == rgb[i]);
        for (std::size_t k = 0; k < 3; ++k)
          off += theirs.at("colour").at(3 * i + k) != ours->colour[i][k] / 256;
      }
      CHECK(off == 0);
      CHECK(worst_m <= 0.5 * 0.001 + 1e-9);  // half the coarsest scale step
    }
  }
}
