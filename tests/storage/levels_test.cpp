#include "levels.hpp"

#include <catch2/catch.hpp>
#include <map>
#include <set>
#include <tuple>

#include "damage.hpp"
#include "fixtures.hpp"
#include "support/surface_sampler.hpp"
#include "support/temp_dir.hpp"
#include "ta/meshing/decimate.hpp"
#include "ta/meshing/surface_proof.hpp"
#include "ta/storage/compact.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;

namespace {

// A scan ingested into `atlas` with its levels; the record stored.
storage::SubmapRecord ingest(storage::Atlas& atlas, const Scan& scan) {
  REQUIRE(atlas.enqueueScan(scan, 5).ok());
  auto outcome = storage::processNextScan(atlas, {});
  REQUIRE(outcome.ok());
  REQUIRE(outcome->has_value());
  REQUIRE_FALSE((*outcome)->failure);
  REQUIRE((*outcome)->submap);
  return *(*outcome)->submap;
}

// An in-memory atlas that makes levels at 0.05, 0.20 and 1.00 m (none by
// default).
std::unique_ptr<storage::Atlas> levelledAtlas() {
  auto atlas = test::memoryAtlas();
  REQUIRE(atlas->setLevelMaxErrors({0.05, 0.2, 1.0}).ok());
  return atlas;
}

// `scan` with an intensity and an 8-bit colour at each point, each point's
// pair its own (a function of its index).
Scan withAttributes(Scan scan) {
  const std::size_t n = scan.cloud.points_s.size();
  scan.cloud.intensity.resize(n);
  scan.cloud.colour.resize(n);
  scan.cloud.colour_bits = 8;
  for (std::size_t i = 0; i < n; ++i) {
    scan.cloud.intensity[i] = static_cast<float>(i) * 0.25f;
    scan.cloud.colour[i] = {static_cast<std::uint16_t>(i % 256),
                            static_cast<std::uint16_t>((i / 256) % 256),
                            static_cast<std::uint16_t>((7 * i) % 256)};
  }
  return scan;
}

}  // namespace

TEST_CASE("ingest stores levels at 0.05, 0.20 and 1.00 m, each within its bound both ways",
          "[backends]") {
  auto atlas = levelledAtlas();
  const Scan scan = test::simScan(21, 24.0, 15.0, 0.0, 6000);
  const storage::SubmapRecord rec = ingest(*atlas, scan);
  auto levels = atlas->submapLevels(rec.id);
  REQUIRE(levels.ok());
  REQUIRE(levels->size() == 4);
  CHECK_FALSE((*levels)[0].coarse);
  CHECK((*levels)[0].max_error_m == rec.max_error_m);
  CHECK((*levels)[0].triangles == rec.counts.triangles);
  // The reference the levels are measured against, made again the same way
  // (the pipeline is deterministic): the full-resolution mesh.
  auto meshed = meshing::meshScan(scan, storage::meshingParamsFor({}));
  REQUIRE(meshed.ok());
  const std::vector<double> bounds{0.05, 0.20, 1.00};
  std::size_t finer = rec.counts.triangles;
  for (std::size_t i = 0; i < bounds.size(); ++i) {
    const storage::SubmapLevel& level = (*levels)[i + 1];
    INFO("level " << bounds[i]);
    CHECK(level.coarse);
    CHECK(level.max_error_m == bounds[i]);
    CHECK(level.point_error_m <= level.max_error_m);
    REQUIRE(level.surface_error_m);
    CHECK(*level.surface_error_m <= level.max_error_m);
    CHECK(level.quantization_error_m > 0);
    CHECK(level.triangles < finer);
    finer = level.triangles;
    // Checked independently on the decoded level: direction (a) exactly,
    // direction (b) by the test's own sampler.
    auto got = atlas->submapLevelMesh(rec.id, bounds[i]);
    REQUIRE(got.ok());
    CHECK(got->level.max_error_m == bounds[i]);
    CHECK(got->mesh_s.triangleCount() == level.triangles);
    CHECK(meshing::measureMaxError(meshed->full_resolution.vertices_s, got->mesh_s) <=
          level.point_error_m);
    const auto sampled = testing::sampleSurfaceDistance(
        got->mesh_s, meshed->full_resolution, std::max(0.05, bounds[i] / 4), level.max_error_m);
    CHECK(sampled.max_m <= *level.surface_error_m);
  }
}

TEST_CASE("the coarsest level within a requested error is served, the submap's own below it",
          "[backends]") {
  auto atlas = levelledAtlas();
  const storage::SubmapRecord rec = ingest(*atlas, test::simScan(22, 4.0, 8.0, 20.0, 5000));
  auto levels = atlas->submapLevels(rec.id);
  REQUIRE(levels.ok());
  REQUIRE(levels->size() == 4);
  for (const double asked : {0.001, 0.015, 0.03, 0.05, 0.19, 0.2, 0.5, 1.0, 5.0}) {
    INFO("asked " << asked);
    auto got = atlas->submapLevelDraco(rec.id, asked);
    REQUIRE(got.ok());
    CHECK(got->draco.size() == got->level.mesh_bytes);
    // Within the request (the submap's own mesh when nothing is), and no
    // coarser level is.
    std::size_t served = 0;
    while ((*levels)[served].max_error_m != got->level.max_error_m) ++served;
    CHECK(got->level.coarse == (served > 0));
    if (served > 0) CHECK(got->level.measuredErrorM() <= asked);
    for (std::size_t i = served + 1; i < levels->size(); ++i)
      CHECK((*levels)[i].measuredErrorM() > asked);
  }
  // A level's promise always holds its guaranteed error: asking for the
  // promise gets that level or a coarser one.
  CHECK(atlas->submapLevelDraco(rec.id, 0.2).value().level.max_error_m >= 0.2);
  CHECK(atlas->submapLevelDraco(rec.id, 0.01).value().level.max_error_m == rec.max_error_m);
  for (const double bad : {0.0, -1.0, std::nan("")})
    CHECK(atlas->submapLevelDraco(rec.id, bad).error().where == "max_error_m");
  CHECK(atlas->submapLevelDraco(SubmapId{999}, 0.2).error().code == ErrorCode::kNotFound);
}

TEST_CASE("the atlas's level setting is kept, checked, and followed by ingest", "[backends]") {
  auto atlas = test::memoryAtlas();
  CHECK(atlas->levelMaxErrors().value().empty());  // none by default
  REQUIRE(atlas->setLevelMaxErrors({0.05, 0.2, 1.0}).ok());
  CHECK(atlas->levelMaxErrors().value() == std::vector<double>{0.05, 0.2, 1.0});
  for (const std::vector<double>& bad :
       {std::vector<double>{0.2, 0.05}, std::vector<double>{0}, std::vector<double>{0.05, 11.0}}) {
    CHECK(atlas->setLevelMaxErrors(bad).error().where == "level_max_errors_m");
  }
  CHECK(atlas->levelMaxErrors().value() == std::vector<double>{0.05, 0.2, 1.0});
  // A level under the scan's own bound is skipped for it, not a failure.
  REQUIRE(atlas->setLevelMaxErrors({0.01, 0.3}).ok());
  CHECK(atlas->levelMaxErrors().value() == std::vector<double>{0.01, 0.3});
  const storage::SubmapRecord a = ingest(*atlas, test::simScan(23, 4.0, 8.0, 20.0, 3000));
  auto levels = atlas->submapLevels(a.id);
  REQUIRE(levels.ok());
  REQUIRE(levels->size() == 2);
  CHECK((*levels)[1].max_error_m == 0.3);
  // Off: none.
  REQUIRE(atlas->setLevelMaxErrors({}).ok());
  const storage::SubmapRecord b = ingest(*atlas, test::simScan(24, 24.0, 15.0, 0.0, 3000));
  CHECK(atlas->submapLevels(b.id).value().size() == 1);
  // And IngestParams::levels off makes none whatever the atlas says.
  REQUIRE(atlas->setLevelMaxErrors({0.05}).ok());
  const Scan scan = test::simScan(25, 42.0, 15.0, 0.0, 3000);
  REQUIRE(atlas->enqueueScan(scan, 5).ok());
  storage::IngestParams off;
  off.levels = false;
  auto outcome = storage::processNextScan(*atlas, off);
  REQUIRE(outcome.ok());
  REQUIRE((*outcome)->submap);
  CHECK(atlas->submapLevels((*outcome)->submap->id).value().size() == 1);
}

TEST_CASE("atlas check verifies each level's blob, and a damaged one is named", "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "levels.db").string();
  SubmapId id{0};
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    REQUIRE((*atlas)->setLevelMaxErrors({0.05, 0.2, 1.0}).ok());
    id = ingest(**atlas, test::simScan(26, 24.0, 15.0, 0.0, 3000)).id;
    auto report = (*atlas)->check();
    REQUIRE(report.ok());
    CHECK(report->ok());
  }
  test::damageBlobWhere(path, "submap_levels", "mesh_draco", "max_error_m = 0.2", 20);
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  REQUIRE(report->issues.size() == 1);
  CHECK(report->issues[0].where == storage::levelWhere(id, 0.2));
  CHECK_THAT(report->issues[0].detail, Catch::Contains("checksum"));
  CHECK((*atlas)->submapLevelDraco(id, 0.2).error().code == ErrorCode::kCorrupt);
  // The others still serve.
  CHECK((*atlas)->submapLevelDraco(id, 1.0).ok());
}

TEST_CASE("deleting a submap deletes its levels", "[backends]") {
  auto atlas = levelledAtlas();
  const storage::SubmapRecord rec = ingest(*atlas, test::simScan(27, 4.0, 8.0, 20.0, 3000));
  REQUIRE(atlas->submapLevels(rec.id).value().size() == 4);
  REQUIRE(atlas->deleteSubmap(rec.id).ok());
  CHECK(atlas->submapLevels(rec.id).error().code == ErrorCode::kNotFound);
  CHECK(atlas->check().value().ok());
}

TEST_CASE("compaction from the raw scan makes the levels again and one from the mesh keeps them",
          "[backends]") {
  auto atlas = levelledAtlas();
  const Scan scan = test::simScan(28, 24.0, 15.0, 0.0, 4000);
  REQUIRE(atlas->enqueueScan(scan, 1000).ok());
  storage::IngestParams ingest_params;
  ingest_params.meshing.decimation.target_ratio = 0.5;
  auto done = storage::processNextScan(*atlas, ingest_params);
  REQUIRE(done.ok());
  const SubmapId id = (*done)->submap->id;
  const auto before = atlas->submapLevels(id).value();
  REQUIRE(before.size() == 4);
  storage::CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.75;
  p.vacuum = false;
  REQUIRE(storage::compactAtlas(*atlas, p).ok());
  const auto raw = atlas->submapLevels(id).value();
  REQUIRE(raw.size() == 4);
  CHECK(raw[0].triangles < before[0].triangles);
  for (std::size_t i = 1; i < raw.size(); ++i) {
    CHECK(raw[i].max_error_m == before[i].max_error_m);
    CHECK(raw[i].measuredErrorM() <= raw[i].max_error_m);
  }
  const std::string blob_before = atlas->submapLevelDraco(id, 0.2).value().draco;
  // From the mesh now: the levels stay as they were, byte for byte.
  REQUIRE(atlas->dropRawPoints(10'000).value() == 1u);
  p.target_ratio = 0.85;
  auto summary = storage::compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  const auto mesh_only = atlas->submapLevels(id).value();
  REQUIRE(mesh_only.size() == 4);
  for (std::size_t i = 1; i < mesh_only.size(); ++i) {
    CHECK(mesh_only[i].triangles == raw[i].triangles);
    CHECK(mesh_only[i].measuredErrorM() == raw[i].measuredErrorM());
  }
  CHECK(atlas->submapLevelDraco(id, 0.2).value().draco == blob_before);
  CHECK(atlas->check().value().ok());
}

TEST_CASE(
    "a mesh-only compaction makes the levels a submap lacks, and their triangle-inequality "
    "figures hold the true errors",
    "[backends]") {
  auto atlas = levelledAtlas();
  // Stored without levels, as before them, at 0.5 with direction (b) proven
  // tighter than the pipeline does (it stops at the bound), so budget is left.
  const double poses[][3] = {{30, 6, 60}, {10, 15, 0}, {45, 20, 200}};
  std::map<std::int64_t, ta::Mesh> full_resolution;
  for (std::uint64_t i = 0; i < 3; ++i) {
    const Scan scan = test::simScan(30 + i, poses[i][0], poses[i][1], poses[i][2], 3000);
    REQUIRE(atlas->enqueueScan(scan, 1000).ok());
    meshing::MeshingParams m;
    m.decimation.target_ratio = 0.5;
    m.decimation.reserved_error_m = 0.0015;
    auto meshed = meshing::meshScan(scan, m);
    REQUIRE(meshed.ok());
    meshing::SurfaceProofParams proof_params;
    proof_params.bound_m = 0.005;
    proof_params.refine_rounds = 3;
    const auto proof =
        meshing::proveSurfaceBound(meshed->mesh, meshed->full_resolution, proof_params);
    meshed->report.decimation.surface_error_proven_m =
        std::min(proof.proven_m, meshed->report.decimation.surface_error_proven_m);
    storage::SubmapSource source;
    source.meta = scan.meta;
    source.input_points = scan.cloud.size();
    source.decimation = m.decimation;
    source.software = "test";
    auto stored = atlas->storeSubmap(source, *meshed);
    REQUIRE(stored.ok());
    REQUIRE(atlas->submapLevels(stored->id).value().size() == 1);
    full_resolution[stored->id.value] = meshed->full_resolution;
  }
  REQUIRE(atlas->dropRawPoints(10'000).value() == 3u);
  storage::CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.6;
  p.vacuum = false;
  auto summary = storage::compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  std::size_t rewritten = 0;
  for (const auto& item : summary->items) {
    if (item.action != storage::CompactAction::kRedecimateMesh || item.skipped) continue;
    ++rewritten;
    const SubmapId id = *item.submap;
    const ta::Mesh& reference = full_resolution.at(id.value);
    const auto levels = atlas->submapLevels(id).value();
    // Those the sums keep within their promise (the finest may not fit
    // beside the 1.5 cm level's spent error); the coarsest always does.
    REQUIRE(levels.size() >= 2);
    CHECK(levels.back().max_error_m == 1.0);
    // The truth: against the full-resolution mesh.
    std::size_t finer = levels[0].triangles;
    for (std::size_t i = 1; i < levels.size(); ++i) {
      const auto& level = levels[i];
      INFO("level " << level.max_error_m);
      CHECK(level.triangles < finer);
      finer = level.triangles;
      REQUIRE(level.surface_error_m);
      // The sums spend the 1.5 cm level's error first.
      CHECK(level.point_error_m >= levels[0].point_error_m);
      CHECK(*level.surface_error_m >= *levels[0].surface_error_m);
      CHECK(level.measuredErrorM() <= level.max_error_m);
      const auto got = atlas->submapLevelMesh(id, level.max_error_m).value();
      REQUIRE(got.level.max_error_m == level.max_error_m);
      CHECK(meshing::measureMaxError(reference.vertices_s, got.mesh_s) <= level.point_error_m);
      const auto sampled = testing::sampleSurfaceDistance(
          got.mesh_s, reference, std::max(0.05, level.max_error_m / 4), level.max_error_m);
      CHECK(sampled.max_m <= *level.surface_error_m);
    }
  }
  CHECK(rewritten >= 1);
}

TEST_CASE(
    "a coloured scan's levels carry each vertex's colour and intensity, an uncoloured scan's "
    "levels neither, with the same triangles",
    "[backends]") {
  const Scan plain = test::simScan(29, 24.0, 15.0, 0.0, 4000);
  const Scan coloured = withAttributes(plain);
  // The pair each input point carries: a level vertex's must be one of them.
  std::set<std::tuple<float, std::uint16_t, std::uint16_t, std::uint16_t>> pairs;
  for (std::size_t i = 0; i < coloured.cloud.points_s.size(); ++i) {
    const Rgb& c = coloured.cloud.colour[i];
    pairs.insert({coloured.cloud.intensity[i], c[0], c[1], c[2]});
  }
  auto with = levelledAtlas();
  auto without = levelledAtlas();
  const SubmapId a = ingest(*with, coloured).id;
  const SubmapId b = ingest(*without, plain).id;
  const auto levels_a = with->submapLevels(a).value();
  const auto levels_b = without->submapLevels(b).value();
  REQUIRE(levels_a.size() == 4);
  REQUIRE(levels_b.size() == 4);
  for (std::size_t i = 1; i < levels_a.size(); ++i) {
    INFO("level " << levels_a[i].max_error_m);
    // Colour and intensity leave the decimation and its proofs alone.
    CHECK(levels_a[i].triangles == levels_b[i].triangles);
    CHECK(levels_a[i].point_error_m == levels_b[i].point_error_m);
    const Mesh got = with->submapLevelMesh(a, levels_a[i].max_error_m).value().mesh_s;
    REQUIRE(got.colour.size() == got.vertexCount());
    REQUIRE(got.intensity.size() == got.vertexCount());
    CHECK(got.colour_bits == 8);
    std::size_t theirs = 0;
    for (std::size_t v = 0; v < got.vertexCount(); ++v) {
      const Rgb& c = got.colour[v];
      theirs += pairs.count({got.intensity[v], c[0], c[1], c[2]});
    }
    CHECK(theirs == got.vertexCount());
    const Mesh bare = without->submapLevelMesh(b, levels_b[i].max_error_m).value().mesh_s;
    CHECK_FALSE(bare.hasColour());
    CHECK_FALSE(bare.hasIntensity());
    CHECK(bare.triangleCount() == got.triangleCount());
  }
}
