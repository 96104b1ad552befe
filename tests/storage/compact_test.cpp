#include "ta/storage/compact.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>

#include "storage/fixtures.hpp"
#include "support/sanitized.hpp"
#include "support/surface_sampler.hpp"
#include "support/temp_dir.hpp"
#include "ta/meshing/statistics.hpp"
#include "ta/meshing/surface_proof.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;
using namespace ta::storage;

namespace {

// Points a simulated scan: fewer under the sanitizers, where compaction's
// proofs run many times slower.
constexpr std::size_t kScanPoints = ta::test::kSanitized ? 2000 : 4000;

// Simulated scans meshed into `atlas` at target_ratio, received at the given
// times (ms), with the surface proof or without (one-way only); returns
// each submap's retained points (the full-resolution vertices, what the
// bound is promised for), by submap id.
std::map<std::int64_t, std::vector<Eigen::Vector3f>> fill(
    Atlas& atlas, const std::vector<std::int64_t>& received_ms, double target_ratio = 0.75,
    std::size_t points = kScanPoints, bool prove_surface = false) {
  std::map<std::int64_t, std::vector<Eigen::Vector3f>> retained;
  // Not about levels (levels_test.cpp is): none made at ingest or compaction.
  REQUIRE(atlas.setLevelMaxErrors({}).ok());
  const double poses[][3] = {{30, 6, 60}, {10, 15, 0}, {45, 20, 200}, {20, 25, 270}};
  for (std::size_t i = 0; i < received_ms.size(); ++i) {
    const auto& p = poses[i % 4];
    Scan scan = test::simScan(i, p[0], p[1], p[2], points);
    REQUIRE(atlas.enqueueScan(scan, received_ms[i]).ok());
    IngestParams params;
    params.meshing.decimation.target_ratio = target_ratio;
    params.meshing.prove_surface = prove_surface;
    auto done = processNextScan(atlas, params);
    REQUIRE(done.ok());
    REQUIRE(done->has_value());
    REQUIRE((*done)->submap.has_value());
    // The pipeline is deterministic: meshing again gives the same retained points.
    ta::meshing::MeshingParams m = params.meshing;
    m.decimation.reserved_error_m = 0.0015;
    auto meshed = ta::meshing::meshScan(scan, m);
    REQUIRE(meshed.ok());
    REQUIRE(meshed->full_resolution.vertexCount() == (*done)->submap->counts.retained_points);
    retained[(*done)->submap->id.value] = meshed->full_resolution.vertices_s;
  }
  return retained;
}

// As fill, at target_ratio with the pipeline's proof (and its repair), each
// submap's direction (b) then proven again down to tight_m: the pipeline's
// proof stops at the bound, which would leave a mesh-only compaction
// nothing to spend; this is a true bound too, only a tighter one.
std::map<std::int64_t, std::vector<Eigen::Vector3f>> fillTightlyProven(
    Atlas& atlas, const std::vector<std::int64_t>& received_ms, double target_ratio,
    double tight_m = 0.008) {
  std::map<std::int64_t, std::vector<Eigen::Vector3f>> retained;
  REQUIRE(atlas.setLevelMaxErrors({}).ok());  // not about levels, as fill
  const double poses[][3] = {{30, 6, 60}, {10, 15, 0}, {45, 20, 200}, {20, 25, 270}};
  for (std::size_t i = 0; i < received_ms.size(); ++i) {
    const auto& p = poses[i % 4];
    Scan scan = test::simScan(i, p[0], p[1], p[2], kScanPoints);
    REQUIRE(atlas.enqueueScan(scan, received_ms[i]).ok());
    ta::meshing::MeshingParams m;
    m.decimation.target_ratio = target_ratio;
    m.decimation.reserved_error_m = 0.0015;
    m.prove_surface = true;  // so direction (b) holds, then proven tighter here
    auto meshed = ta::meshing::meshScan(scan, m);
    REQUIRE(meshed.ok());
    ta::meshing::SurfaceProofParams proof_params;
    proof_params.bound_m = tight_m;
    proof_params.refine_rounds = 3;
    const auto proof =
        ta::meshing::proveSurfaceBound(meshed->mesh, meshed->full_resolution, proof_params);
    // Both are true bounds; the tighter is kept.
    REQUIRE(meshed->report.decimation.surface_error_proven_m > 0);
    meshed->report.decimation.surface_error_proven_m =
        std::min(proof.proven_m, meshed->report.decimation.surface_error_proven_m);
    SubmapSource source;
    source.meta = scan.meta;
    source.input_points = scan.cloud.size();
    source.decimation = m.decimation;
    source.software = "test";
    auto stored = atlas.storeSubmap(source, *meshed);
    REQUIRE(stored.ok());
    REQUIRE(stored->surface_error_m.has_value());
    retained[stored->id.value] = meshed->full_resolution.vertices_s;
  }
  return retained;
}

std::vector<SubmapRecord> allSubmaps(Atlas& atlas) {
  RegionQuery q;
  q.limit = 1000;
  auto page = atlas.querySubmaps(q);
  REQUIRE(page.ok());
  return page->submaps;
}

std::string fileBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

}  // namespace

TEST_CASE(
    "compaction from the raw scan removes vertices and keeps every retained point within "
    "max_error_m",
    "[backends]") {
  // Built at 0.5 without the surface proof; from the raw scan both
  // directions are enforced, and where the repair of direction (b) cannot
  // reach the target it keeps so many vertices that the rewrite is skipped
  // as "no gain" (today often above 0.75, issue 18).
  auto atlas = test::memoryAtlas();
  const auto retained = fill(*atlas, {1000, 2000, 3000}, 0.5);
  const auto before = allSubmaps(*atlas);
  CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.75;
  auto summary = compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  std::size_t rewritten = 0;
  for (const auto& item : summary->items) {
    INFO(compactActionName(item.action) << ": " << item.detail);
    if (item.action == CompactAction::kRedecimateRaw) {
      if (item.skipped) CHECK_THAT(item.detail, Catch::Contains("no gain"));
      rewritten += !item.skipped;
    }
  }
  CHECK(rewritten >= 1);
  const auto after = allSubmaps(*atlas);
  REQUIRE(after.size() == 3);
  for (std::size_t i = 0; i < after.size(); ++i) {
    const auto& a = after[i];
    INFO("submap " << a.id.value);
    if (a.version == before[i].version) continue;  // skipped, as it was
    CHECK(a.target_ratio == 0.75);
    CHECK(a.counts.vertices < before[i].counts.vertices);
    CHECK(a.mesh_bytes < before[i].mesh_bytes);
    CHECK(a.version == before[i].version + 1);
    auto mesh = atlas->submapMesh(a.id);
    REQUIRE(mesh.ok());
    CHECK(mesh->vertexCount() == a.counts.vertices);
    // Its statistics are those of the mesh stored, at its pose.
    ta::meshing::StatisticsParams stats_params;
    stats_params.slope_bin_deg = a.statistics.slope_histogram.bin_deg;
    CHECK(a.statistics == ta::meshing::storedMeshStatistics(*mesh, a.T_WS, a.sensor, stats_params,
                                                            a.statistics.effective_range_m,
                                                            a.statistics.slope_histogram_full));
    // Independently: every retained point against the decoded stored mesh.
    const double measured = ta::meshing::measureMaxError(retained.at(a.id.value), *mesh);
    CHECK(measured <= a.max_error_m);
    CHECK(measured == Approx(a.point_error_m).margin(1e-9));
    // Built one-way only; the raw scan gave it direction (b) too.
    CHECK_FALSE(before[i].surface_error_m.has_value());
    REQUIRE(a.surface_error_m.has_value());
    CHECK(*a.surface_error_m > a.quantization_error_m);
    CHECK(a.measured_error_m == std::max(a.point_error_m, *a.surface_error_m));
  }
  CHECK(atlas->check()->warnings.size() == 3 - rewritten);
  CHECK(atlas->check()->ok());

  // Nothing left to raise: a second run rewrites nothing.
  auto again = compactAtlas(*atlas, p);
  REQUIRE(again.ok());
  for (const auto& item : again->items) {
    if (item.action != CompactAction::kVacuum) CHECK(item.skipped);
  }
}

TEST_CASE(
    "compaction from the stored mesh keeps every original point within max_error_m and records the "
    "error spent",
    "[backends]") {
  // Built at 0.5, which spends about half the bound and leaves the rest for
  // a mesh-only re-decimation to 0.75.
  auto atlas = test::memoryAtlas();
  const auto retained = fillTightlyProven(*atlas, {1000, 2000, 3000}, 0.5);
  REQUIRE(*atlas->dropRawPoints(10'000) == 3u);
  const auto before = allSubmaps(*atlas);
  CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.75;
  auto summary = compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  std::size_t rewritten = 0;
  for (const auto& item : summary->items) {
    INFO(compactActionName(item.action) << ": " << item.detail);
    if (item.action != CompactAction::kRedecimateMesh) continue;
    // A submap whose bound cannot be proven is skipped with the reason.
    if (item.skipped)
      CHECK_THAT(item.detail, Catch::Contains("could not be proven") ||
                                  Catch::Contains("no gain") || Catch::Contains("left unspent"));
    rewritten += !item.skipped;
  }
  // The rewrite holds direction (b) as meshScan does (the collapse loop's
  // check, the proof's repair), so submaps get through (two of the three
  // here); every outcome must keep both directions.
  CHECK(rewritten >= 1);
  const auto after = allSubmaps(*atlas);
  for (std::size_t i = 0; i < after.size(); ++i) {
    const auto& a = after[i];
    INFO("submap " << a.id.value);
    auto mesh = atlas->submapMesh(a.id);
    REQUIRE(mesh.ok());
    // The original retained points, which the atlas no longer has.
    const double measured = ta::meshing::measureMaxError(retained.at(a.id.value), *mesh);
    CHECK(measured <= a.max_error_m);
    if (a.version == before[i].version) continue;
    CHECK(a.counts.vertices < before[i].counts.vertices);
    // The stored figure is a proven bound: never below the truth, and it
    // includes what the first decimation spent.
    CHECK(a.point_error_m >= measured);
    CHECK(a.point_error_m > before[i].point_error_m);
    CHECK(a.point_error_m <= a.max_error_m);
    // Direction (b) the same way: stored + the proof of the new surface
    // against the old one, so it grows too, and stays within the bound.
    REQUIRE(before[i].surface_error_m.has_value());
    REQUIRE(a.surface_error_m.has_value());
    CHECK(*a.surface_error_m > *before[i].surface_error_m);
    CHECK(*a.surface_error_m <= a.max_error_m);
    CHECK(a.measured_error_m == std::max(a.point_error_m, *a.surface_error_m));
    CHECK(a.counts.vertices_full == before[i].counts.vertices_full);
    CHECK(a.achieved_ratio > before[i].achieved_ratio);
  }
  CHECK(atlas->check()->ok());

  // Again, higher: either the bound still holds or the submap is skipped
  // with its reason; never a mesh over the bound.
  p.target_ratio = 0.95;
  auto second = compactAtlas(*atlas, p);
  REQUIRE(second.ok());
  for (const auto& a : allSubmaps(*atlas)) {
    auto mesh = atlas->submapMesh(a.id);
    REQUIRE(mesh.ok());
    CHECK(ta::meshing::measureMaxError(retained.at(a.id.value), *mesh) <= a.max_error_m);
    CHECK(a.measured_error_m <= a.max_error_m);
  }
  for (const auto& item : second->items) {
    if (item.skipped) CHECK_FALSE(item.detail.empty());
  }
}

TEST_CASE(
    "a mesh-only compaction of a plane records both directions spent: the stored ones plus the "
    "proven distances between the old and the new surface",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  // A 2 m x 2 m plane as a 21 x 21 grid, its own full-resolution mesh, so
  // direction (b) is proven near 0 and a re-decimation loses nothing.
  const Scan scan = test::tinyScan(5, test::poseAt(10, 10));
  REQUIRE(atlas->enqueueScan(scan, 1).ok());
  ta::meshing::MeshedScan grid = test::squareMeshed(2.0);
  grid.mesh = {};
  const int n = 21;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i)
      grid.mesh.vertices_s.push_back({2.0f + 0.1f * i, -1.0f + 0.1f * j, -0.5f});
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const auto v = static_cast<std::uint32_t>(j * n + i);
      grid.mesh.triangles.push_back({v, v + 1, v + n + 1});
      grid.mesh.triangles.push_back({v, v + n + 1, v + n});
    }
  }
  grid.full_resolution = grid.mesh;
  grid.report.decimation.vertices_before = grid.mesh.vertexCount();
  grid.report.decimation.triangles_before = grid.mesh.triangleCount();
  ta::meshing::SurfaceProofParams proof_params;
  grid.report.decimation.surface_error_proven_m =
      ta::meshing::proveSurfaceBound(grid.mesh, grid.full_resolution, proof_params).proven_m;
  auto stored = atlas->storeSubmap(test::sourceOf(scan), grid);
  REQUIRE(stored.ok());
  REQUIRE(stored->surface_error_m.has_value());
  REQUIRE(*atlas->dropRawPoints(10) == 1u);  // the mesh is all there is

  CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.95;  // above the 0.90 it is recorded with
  auto summary = compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  std::size_t rewritten = 0;
  for (const auto& item : summary->items) {
    INFO(compactActionName(item.action) << ": " << item.detail);
    if (item.action != CompactAction::kRedecimateMesh) continue;
    CHECK_FALSE(item.skipped);
    ++rewritten;
  }
  REQUIRE(rewritten == 1);
  auto a = atlas->submap(stored->id);
  REQUIRE(a.ok());
  CHECK(a->counts.vertices < stored->counts.vertices);
  REQUIRE(a->surface_error_m.has_value());
  // Each direction grows by what the new surface adds (its own
  // quantization at least), and stays within the bound.
  CHECK(*a->surface_error_m > *stored->surface_error_m + a->quantization_error_m);
  CHECK(*a->surface_error_m <= a->max_error_m);
  CHECK(a->point_error_m >= stored->point_error_m);
  CHECK(a->point_error_m <= a->max_error_m);
  CHECK(a->measured_error_m == std::max(a->point_error_m, *a->surface_error_m));
  // Independently: the new surface sampled against the original grid.
  const auto sampled = testing::sampleSurfaceDistance(*atlas->submapMesh(a->id), grid.mesh, 0.005);
  CHECK(sampled.max_m <= *a->surface_error_m);
  CHECK(atlas->check()->ok());
}

TEST_CASE(
    "a mesh-only compaction refuses a one-way-only submap naming it, and a compaction from the raw "
    "scan gives one both directions",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  fill(*atlas, {1000, 20'000}, 0.5);             // without the surface proof: one-way only
  REQUIRE(*atlas->dropRawPoints(10'000) == 1u);  // the first keeps only its mesh
  const auto before = allSubmaps(*atlas);
  REQUIRE(before.size() == 2);
  CHECK(atlas->check()->warnings.size() == 2);
  CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.75;
  auto summary = compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  std::size_t refused = 0, from_raw = 0;
  for (const auto& item : summary->items) {
    INFO(compactActionName(item.action) << ": " << item.detail);
    if (item.action == CompactAction::kRedecimateMesh) {
      REQUIRE(item.submap);
      CHECK(*item.submap == before[0].id);
      CHECK(item.skipped);
      CHECK_THAT(item.detail, Catch::StartsWith("submap " + std::to_string(before[0].id.value)) &&
                                  Catch::Contains("one-way only") && Catch::Contains("raw scan"));
      ++refused;
    }
    if (item.action == CompactAction::kRedecimateRaw) {
      // Rewritten with both directions, unless the repair of direction (b)
      // kept too many vertices to gain (issue 18, today's decimation).
      if (item.skipped) {
        CHECK_THAT(item.detail, Catch::Contains("no gain"));
      } else {
        REQUIRE(item.surface_error_m.has_value());
        ++from_raw;
      }
    }
  }
  CHECK(refused == 1);
  const auto after = allSubmaps(*atlas);
  // The refused one is as it was; the other has both directions if rewritten.
  CHECK(after[0].version == before[0].version);
  CHECK_FALSE(after[0].surface_error_m.has_value());
  CHECK(after[1].surface_error_m.has_value() == (from_raw == 1));
  auto check = atlas->check();
  REQUIRE(check.ok());
  CHECK(check->ok());
  REQUIRE(check->warnings.size() == 2 - from_raw);
  CHECK(check->warnings[0].where == "submap " + std::to_string(before[0].id.value));
}

TEST_CASE(
    "prove_one_way gives one-way submaps with a raw scan direction (b), proven on their stored "
    "mesh, which stays as it is",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  fill(*atlas, {1000, 2000});
  // A hand-made square: its three-point raw scan is refused by the pipeline.
  const auto square = test::addSquare(*atlas, 77, test::poseAt(5, 5));
  const auto before = allSubmaps(*atlas);
  REQUIRE(before.size() == 3);
  std::vector<std::string> blobs;
  for (const auto& s : before) blobs.push_back(*atlas->submapDraco(s.id));

  CompactParams p;
  p.prove_one_way = true;
  p.dry_run = true;
  auto dry = compactAtlas(*atlas, p);
  REQUIRE(dry.ok());
  CHECK(allSubmaps(*atlas).front().version == before.front().version);  // nothing written
  p.dry_run = false;
  auto summary = compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  std::size_t proven = 0;
  for (const auto& item : summary->items) {
    INFO(compactActionName(item.action) << ": " << item.detail);
    if (item.action != CompactAction::kProveSurface) continue;
    REQUIRE(item.submap);
    if (*item.submap == square.id) {
      CHECK(item.skipped);
      CHECK_THAT(item.detail, Catch::Contains("refused the raw scan"));
      continue;
    }
    CHECK_FALSE(item.skipped);
    CHECK(item.bytes_after == item.bytes_before);
    REQUIRE(item.surface_error_m.has_value());
    ++proven;
  }
  CHECK(proven == 2);
  const auto after = allSubmaps(*atlas);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& a = after[i];
    INFO("submap " << a.id.value);
    CHECK(*atlas->submapDraco(a.id) == blobs[i]);  // the mesh is untouched
    CHECK(a.version == before[i].version + 1);
    CHECK(a.point_error_m == before[i].point_error_m);
    REQUIRE(a.surface_error_m.has_value());
    CHECK(a.measured_error_m == std::max(a.point_error_m, *a.surface_error_m));
    // Independently: the decoded stored surface sampled (every 5 cm: the
    // scan's far triangles are metres long) against the
    // raw scan's full-resolution mesh never lies farther than the bound.
    auto scan = atlas->loadScan(a.scan_id);
    REQUIRE(scan.ok());
    meshing::MeshingParams m;
    m.decimation.target_ratio = 0;
    auto meshed = meshing::meshScan(*scan, m);
    REQUIRE(meshed.ok());
    const auto sampled =
        testing::sampleSurfaceDistance(*atlas->submapMesh(a.id), meshed->full_resolution, 0.05);
    CHECK(sampled.samples > a.counts.triangles);
    CHECK(sampled.max_m <= *a.surface_error_m);
  }
  CHECK_FALSE(after[2].surface_error_m.has_value());
  auto check = atlas->check();
  REQUIRE(check.ok());
  CHECK(check->ok());
  REQUIRE(check->warnings.size() == 1);  // the square's
  CHECK(check->warnings[0].where == "submap " + std::to_string(square.id.value));

  // Nothing one-way is left that a raw scan can prove: a second run tries the square only.
  auto again = compactAtlas(*atlas, p);
  REQUIRE(again.ok());
  std::size_t tried = 0;
  for (const auto& item : again->items) tried += item.action == CompactAction::kProveSurface;
  CHECK(tried == 1);
}

TEST_CASE(
    "a dry run plans what a real run does and changes nothing, and a read-only atlas refuses a "
    "real run",
    "[backends]") {
  test::TempDir dir;
  const auto path = (dir.path() / "a.db").string();
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    fill(**atlas, {1000, 2000});
  }
  CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.95;
  p.raw_retention_ms = 0;
  p.dry_run = true;
  // Each submap's id and version: any rewrite bumps its version.
  const auto versions = [](Atlas& atlas) {
    std::vector<std::pair<std::int64_t, std::int64_t>> out;
    auto listed = atlas.submapVersions();
    REQUIRE(listed.ok());
    for (const auto& v : *listed) out.emplace_back(v.id.value, v.version);
    return out;
  };
  std::vector<std::pair<std::int64_t, std::int64_t>> before;
  std::size_t planned = 0;
  {
    auto atlas = ta::test::openAtlas(path, {.create = false, .read_only = true});
    REQUIRE(atlas.ok());
    before = versions(**atlas);
    auto summary = compactAtlas(**atlas, p);
    REQUIRE(summary.ok());
    planned = summary->items.size();
    CHECK(planned == 2 + 2 + 1);  // two re-decimations, two raw drops, VACUUM
    CHECK(summary->bytes_saved > 0);
    p.dry_run = false;
    auto refused = compactAtlas(**atlas, p);
    REQUIRE_FALSE(refused.ok());
    CHECK(refused.error().code == ErrorCode::kUnsupported);
  }
  auto atlas = ta::test::openAtlas(path);
  REQUIRE(atlas.ok());
  CHECK(versions(**atlas) == before);
  auto done = (*atlas)->listScans(ScanStatus::kDone, 10);
  REQUIRE(done.ok());
  CHECK(done->size() == 2);
  for (const auto& scan : *done) CHECK(scan.points_kept);
  auto summary = compactAtlas(**atlas, p);
  REQUIRE(summary.ok());
  CHECK(summary->items.size() == planned);
  CHECK(versions(**atlas) != before);
  CHECK((*atlas)->check()->ok());
}

TEST_CASE("a dry run plans what a real run does and leaves the atlas file byte for byte") {
  test::TempDir dir;
  const auto path = dir.path() / "a.db";
  {
    auto atlas = ta::test::openAtlas(path.string());
    REQUIRE(atlas.ok());
    fill(**atlas, {1000, 2000});
  }
  const std::string original = fileBytes(path);
  CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.95;
  p.raw_retention_ms = 0;
  p.dry_run = true;
  std::size_t planned = 0;
  std::int64_t would_save = 0;
  {
    auto atlas = ta::test::openAtlas(path.string(), {.create = false, .read_only = true});
    REQUIRE(atlas.ok());
    auto summary = compactAtlas(**atlas, p);
    REQUIRE(summary.ok());
    planned = summary->items.size();
    would_save = summary->bytes_saved;
    CHECK(planned == 2 + 2 + 1);  // two re-decimations, two raw drops, VACUUM
    CHECK(would_save > 0);
  }
  CHECK(fileBytes(path) == original);

  // A real run on a read-only atlas is refused.
  {
    auto atlas = ta::test::openAtlas(path.string(), {.create = false, .read_only = true});
    p.dry_run = false;
    auto refused = compactAtlas(**atlas, p);
    REQUIRE_FALSE(refused.ok());
    CHECK(refused.error().code == ErrorCode::kUnsupported);
  }
  CHECK(fileBytes(path) == original);

  auto atlas = ta::test::openAtlas(path.string());
  auto summary = compactAtlas(**atlas, p);
  REQUIRE(summary.ok());
  CHECK(summary->items.size() == planned);
  CHECK(summary->file_bytes_after < summary->file_bytes_before);
  // The estimate is of the same order as what VACUUM returned (pages and
  // blob sizes differ by page slack, not by kind).
  CHECK(summary->bytes_saved > would_save / 2);
  CHECK((*atlas)->check()->ok());
}

TEST_CASE(
    "retention drops the raw points of done scans received before the cutoff, and nothing else",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  fill(*atlas, {1000, 5000});
  // Queued and failed scans keep their points however old.
  REQUIRE(atlas->enqueueScan(test::tinyScan(900, test::poseAt(1, 1)), 100).ok());
  REQUIRE(atlas->enqueueScan(test::tinyScan(901, test::poseAt(2, 2)), 100).ok());
  auto claimed = atlas->claimNextScan();
  REQUIRE(claimed.ok());
  REQUIRE(atlas->failScan((*claimed)->scan.meta.scan_id, "test").ok());

  CompactParams p;
  p.now_ms = 10'000;
  p.raw_retention_ms = 7'000;  // cutoff 3000
  auto summary = compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  std::size_t drops = 0;
  for (const auto& item : summary->items) drops += item.action == CompactAction::kDropRaw;
  CHECK(drops == 1);
  auto scans = atlas->listScans(std::nullopt, 100);
  REQUIRE(scans.ok());
  REQUIRE(scans->size() == 4);
  for (const auto& s : *scans) {
    INFO(s.scan_id.str() << " received " << s.received_at_ms << " " << scanStatusName(s.status));
    const bool old_done = s.status == ScanStatus::kDone && s.received_at_ms < 3000;
    CHECK(s.points_kept == !old_done);
  }
  // The dropped scan's submap is still there and sound.
  CHECK(allSubmaps(*atlas).size() == 2);
  CHECK(atlas->check()->ok());
}

TEST_CASE(
    "a later scan of the same rover and place supersedes an older one, and other rovers and places "
    "do not",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  const auto old_one = test::addSquare(*atlas, 1, test::poseAt(5, 5), 2.0, "rover-1");
  const auto new_one =
      test::addSquare(*atlas, 2, test::poseAt(5.02, 5), 2.0, "rover-1");  // IoU 0.98
  const auto other_rover = test::addSquare(*atlas, 3, test::poseAt(5, 5), 2.0, "rover-2");
  const auto elsewhere =
      test::addSquare(*atlas, 4, test::poseAt(5.6, 5), 2.0, "rover-1");  // IoU < 0.9
  REQUIRE(atlas->addGraphEdge({0, old_one.id, new_one.id, Pose{}, "icp", 0}).ok());

  CompactParams p;
  auto off = compactAtlas(*atlas, p);  // supersede is opt-in
  REQUIRE(off.ok());
  CHECK(allSubmaps(*atlas).size() == 4);

  p.supersede = true;
  auto summary = compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  std::vector<std::int64_t> gone;
  for (const auto& item : summary->items) {
    if (item.action == CompactAction::kSupersede) gone.push_back(item.submap->value);
  }
  // Scan 4 is later than scans 1 and 2 but 0.6 m off: IoU (1.4 x 2) / (2.6 x 2) = 0.54.
  CHECK(gone == std::vector<std::int64_t>{old_one.id.value});
  const auto left = allSubmaps(*atlas);
  CHECK(left.size() == 3);
  for (const auto& s : left) CHECK(s.id != old_one.id);
  CHECK(atlas->graphEdges()->empty());
  CHECK(atlas->scanRecord(old_one.scan_id).ok());  // the scan row stays
  CHECK(atlas->check()->ok());
  static_cast<void>(other_rover);
  static_cast<void>(elsewhere);
}

TEST_CASE("compaction rebuilds a spatial index that disagrees with the submap boxes") {
  test::TempDir dir;
  const auto path = (dir.path() / "a.db").string();
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    test::addSquare(**atlas, 1, test::poseAt(5, 5));
    test::addSquare(**atlas, 2, test::poseAt(15, 5));
  }
  test::rawExec(path, "DELETE FROM submap_rtree WHERE id = 1");
  auto atlas = ta::test::openAtlas(path);
  REQUIRE_FALSE((*atlas)->check()->ok());
  auto summary = compactAtlas(**atlas, {});
  REQUIRE(summary.ok());
  CHECK(summary->index_rebuilt);
  CHECK((*atlas)->check()->ok());
  RegionQuery q;
  q.box = Box3::of2d(6, 4, 8, 6);
  auto hit = (*atlas)->querySubmaps(q);
  REQUIRE(hit.ok());
  CHECK(hit->submaps.size() == 1);
}

TEST_CASE("compaction parameters out of range are refused naming the field", "[backends]") {
  auto atlas = test::memoryAtlas();
  const auto refused = [&](const std::function<void(CompactParams&)>& set,
                           const std::string& field) {
    CompactParams p;
    set(p);
    auto r = compactAtlas(*atlas, p);
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().code == ErrorCode::kInvalid);
    CHECK(r.error().where == field);
  };
  refused([](CompactParams& p) { p.target_ratio = 1.0; }, "target_ratio");
  refused([](CompactParams& p) { p.target_ratio = -0.1; }, "target_ratio");
  refused([](CompactParams& p) { p.older_than_ms = -1; }, "older_than_ms");
  refused([](CompactParams& p) { p.raw_retention_ms = -5; }, "raw_retention_ms");
  refused([](CompactParams& p) { p.quantization_share = 0; }, "quantization_share");
  refused([](CompactParams& p) { p.supersede_iou = 0; }, "supersede_iou");
  refused([](CompactParams& p) { p.supersede_iou = 1.5; }, "supersede_iou");
}

namespace {

// Gives point i of `scan` the intensity i and a colour made of i, so a
// vertex's attributes name the point it is.
void paint(Scan& scan) {
  const std::size_t n = scan.cloud.size();
  scan.cloud.intensity.resize(n);
  scan.cloud.colour.resize(n);
  scan.cloud.colour_bits = 8;
  for (std::size_t i = 0; i < n; ++i) {
    scan.cloud.intensity[i] = static_cast<float>(i);
    scan.cloud.colour[i] = {static_cast<std::uint16_t>(i % 256),
                            static_cast<std::uint16_t>((i / 256) % 256), 7};
  }
}

// The index of the point of `points` nearest to p.
std::size_t nearest(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& p) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < points.size(); ++i) {
    if ((points[i] - p).squaredNorm() < (points[best] - p).squaredNorm()) best = i;
  }
  return best;
}

}  // namespace

TEST_CASE(
    "a submap compacted from its raw scan keeps the scan's intensity and colour at every vertex",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  REQUIRE(atlas->setLevelMaxErrors({}).ok());
  Scan scan = test::simScan(0, 30, 6, 60, kScanPoints);
  paint(scan);
  REQUIRE(atlas->enqueueScan(scan, 1000).ok());
  IngestParams params;
  // Few vertices removed, so that the raw scan's 0.75 is a gain.
  params.meshing.decimation.target_ratio = 0.3;
  params.meshing.prove_surface = false;
  auto done = processNextScan(*atlas, params);
  REQUIRE(done.ok());
  REQUIRE((*done)->submap.has_value());
  const auto before = allSubmaps(*atlas);
  CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.75;
  auto summary = compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  const auto after = allSubmaps(*atlas);
  REQUIRE(after.size() == 1);
  INFO("version " << before[0].version << " -> " << after[0].version);
  REQUIRE(after[0].version == before[0].version + 1);  // rewritten from the raw scan
  auto mesh = atlas->submapMesh(after[0].id);
  REQUIRE(mesh.ok());
  REQUIRE(mesh->intensity.size() == mesh->vertexCount());
  REQUIRE(mesh->colour.size() == mesh->vertexCount());
  CHECK(mesh->colour_bits == 8);
  std::size_t agree = 0;
  for (std::size_t v = 0; v < mesh->vertexCount(); ++v) {
    const std::size_t i = nearest(scan.cloud.points_s, mesh->vertices_s[v]);
    agree += mesh->intensity[v] == static_cast<float>(i) && mesh->colour[v] == scan.cloud.colour[i];
  }
  CHECK(agree == mesh->vertexCount());
}

TEST_CASE(
    "a submap compacted from its stored mesh keeps the intensity and colour of the vertices it "
    "keeps",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  const Scan scan = test::tinyScan(5, test::poseAt(10, 10));
  REQUIRE(atlas->enqueueScan(scan, 1).ok());
  ta::meshing::MeshedScan grid = test::squareMeshed(2.0);
  grid.mesh = {};
  const int n = 21;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      grid.mesh.vertices_s.push_back({2.0f + 0.1f * i, -1.0f + 0.1f * j, -0.5f});
      grid.mesh.intensity.push_back(static_cast<float>(j * n + i));
      grid.mesh.colour.push_back(
          {static_cast<std::uint16_t>(1000 * i), static_cast<std::uint16_t>(1000 * j), 65535});
    }
  }
  grid.mesh.colour_bits = 16;
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const auto v = static_cast<std::uint32_t>(j * n + i);
      grid.mesh.triangles.push_back({v, v + 1, v + n + 1});
      grid.mesh.triangles.push_back({v, v + n + 1, v + n});
    }
  }
  grid.full_resolution = grid.mesh;
  grid.report.decimation.vertices_before = grid.mesh.vertexCount();
  grid.report.decimation.triangles_before = grid.mesh.triangleCount();
  ta::meshing::SurfaceProofParams proof_params;
  grid.report.decimation.surface_error_proven_m =
      ta::meshing::proveSurfaceBound(grid.mesh, grid.full_resolution, proof_params).proven_m;
  auto stored = atlas->storeSubmap(test::sourceOf(scan), grid);
  REQUIRE(stored.ok());
  REQUIRE(*atlas->dropRawPoints(10) == 1u);

  CompactParams p;
  p.older_than_ms = 0;
  p.target_ratio = 0.95;
  auto summary = compactAtlas(*atlas, p);
  REQUIRE(summary.ok());
  auto a = atlas->submap(stored->id);
  REQUIRE(a.ok());
  REQUIRE(a->counts.vertices < stored->counts.vertices);  // rewritten from the mesh
  auto mesh = atlas->submapMesh(a->id);
  REQUIRE(mesh.ok());
  REQUIRE(mesh->intensity.size() == mesh->vertexCount());
  REQUIRE(mesh->colour.size() == mesh->vertexCount());
  CHECK(mesh->colour_bits == 16);
  for (std::size_t v = 0; v < mesh->vertexCount(); ++v) {
    const std::size_t k = nearest(grid.mesh.vertices_s, mesh->vertices_s[v]);
    INFO("vertex " << v << " at grid vertex " << k);
    CHECK(mesh->intensity[v] == grid.mesh.intensity[k]);
    CHECK(mesh->colour[v] == grid.mesh.colour[k]);
  }
}
