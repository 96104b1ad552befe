#include <algorithm>
#include <catch2/catch.hpp>
#include <numbers>

#include "damage.hpp"
#include "fixtures.hpp"
#include "support/surface_sampler.hpp"
#include "support/temp_dir.hpp"
#include "ta/meshing/decimate.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;
using storage::Atlas;

using test::memoryAtlas;

TEST_CASE("ingest meshes a queued scan into a submap whose decoded mesh keeps the bound",
          "[backends]") {
  auto atlas = memoryAtlas();
  const Scan scan = test::simScan(11, 24.0, 15.0, 0.0, 6000);
  REQUIRE(atlas->enqueueScan(scan, 5).ok());
  storage::IngestParams params;
  auto outcome = storage::processNextScan(*atlas, params);
  REQUIRE(outcome.ok());
  REQUIRE(outcome->has_value());
  const auto& o = **outcome;
  REQUIRE_FALSE(o.failure);
  REQUIRE(o.submap);
  const auto& rec = *o.submap;

  CHECK(rec.scan_id == scan.meta.scan_id);
  CHECK(rec.rover_id == scan.meta.rover_id);
  CHECK(rec.captured_at_ms == scan.meta.captured_at_ms);
  CHECK(rec.version == 1);
  CHECK(rec.software == storage::softwareVersion());
  CHECK(rec.max_error_m == 0.015);
  CHECK(rec.counts.input_points == scan.cloud.size());
  CHECK(rec.counts.vertices < rec.counts.vertices_full);
  CHECK(rec.achieved_ratio > 0.5);
  CHECK(rec.measured_error_m <= 0.015);
  CHECK(rec.quantization_error_m <= 0.0015);
  CHECK(rec.position_bits >= 10);
  CHECK(rec.statistics.total_area_m2 > 1.0);
  CHECK(rec.statistics.slope_histogram.counts.size() == 18);
  CHECK(rec.statistics.slope_histogram_full.counts.size() == 18);

  // The scan is done and points at its submap.
  auto sr = atlas->scanRecord(scan.meta.scan_id);
  CHECK(sr->status == storage::ScanStatus::kDone);
  REQUIRE(sr->submap);
  CHECK(*sr->submap == rec.id);
  CHECK(*atlas->submapOfScan(scan.meta.scan_id) == rec.id);

  // What a reader gets back is within the bound of every retained point: the
  // full-resolution mesh of the same scan, meshed again here.
  auto mesh = atlas->submapMesh(rec.id);
  REQUIRE(mesh.ok());
  CHECK(mesh->vertexCount() == rec.counts.vertices);
  CHECK(mesh->triangleCount() == rec.counts.triangles);
  ta::meshing::MeshingParams m;
  auto full = ta::meshing::meshScan(scan, m);
  REQUIRE(full.ok());
  CHECK(ta::meshing::measureMaxError(full->full_resolution.vertices_s, *mesh) <= 0.015);

  // The box holds the mesh in W.
  for (const auto& v : mesh->vertices_s) {
    const Eigen::Vector3d w = rec.T_WS.apply(v.cast<double>());
    CHECK((w.array() >= rec.box_w.min_m.array() - 1e-9).all());
    CHECK((w.array() <= rec.box_w.max_m.array() + 1e-9).all());
  }
  // Stored once: a second store of the same scan is a conflict.
  storage::SubmapSource again;
  again.meta = scan.meta;
  again.decimation.reserved_error_m = 0.0015;
  CHECK(atlas->storeSubmap(again, *full).error().code == ErrorCode::kConflict);
  auto check = atlas->check();
  REQUIRE(check.ok());
  CHECK(check->ok());
  CHECK(check->submaps_checked == 1);
}

TEST_CASE("a scan the pipeline refuses is marked failed with the reason", "[backends]") {
  auto atlas = memoryAtlas();
  Scan scan = test::tinyScan(1, test::poseAt(0, 0));
  scan.cloud.points_s = {{1, 0, 0}, {2, 0, 0}, {3, 0, 0}};  // collinear in angle space
  REQUIRE(atlas->enqueueScan(scan, 1).ok());
  auto outcome = storage::processNextScan(*atlas, {});
  REQUIRE(outcome.ok());
  REQUIRE((*outcome)->failure);
  auto rec = atlas->scanRecord(scan.meta.scan_id);
  CHECK(rec->status == storage::ScanStatus::kFailed);
  CHECK_THAT(rec->error, Catch::Contains("triangulate") || Catch::Contains("crop"));
}

TEST_CASE("a submap must come from a queued scan and must leave room for quantization",
          "[backends]") {
  auto atlas = memoryAtlas();
  const Scan scan = test::tinyScan(1, test::poseAt(0, 0));
  auto missing = atlas->storeSubmap(test::sourceOf(scan), test::squareMeshed(1));
  CHECK(missing.error().code == ErrorCode::kNotFound);
  REQUIRE(atlas->enqueueScan(scan, 1).ok());
  auto src = test::sourceOf(scan);
  src.decimation.reserved_error_m = 0;
  CHECK(atlas->storeSubmap(src, test::squareMeshed(1)).error().where ==
        "decimation.reserved_error_m");
  // The quantization share is at most half the bound, as ingest and compaction check it.
  src.decimation.reserved_error_m = 0.51 * src.decimation.max_error_m;
  CHECK(atlas->storeSubmap(src, test::squareMeshed(1)).error().where ==
        "decimation.reserved_error_m");
  CHECK(atlas->summary()->submaps == 0);
}

TEST_CASE(
    "re-localizing a submap moves its box and statistics, bumps its version and keeps its mesh",
    "[backends]") {
  auto atlas = memoryAtlas();
  const auto before = test::addSquare(*atlas, 1, test::poseAt(10, 10));
  CHECK(before.box_w.min_m.x() == Approx(12));
  const std::string blob = *atlas->submapDraco(before.id);

  // 20 m east, and tilted 30 degrees about x.
  Pose p = test::poseAt(30, 10);
  p.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(30 * std::numbers::pi / 180, Eigen::Vector3d::UnitX()));
  auto after = atlas->updateSubmapPose(before.id, p);
  REQUIRE(after.ok());
  CHECK(after->version == 2);
  CHECK(after->box_w.min_m.x() == Approx(32));
  CHECK(after->statistics.mean_slope_deg == Approx(30).margin(1e-3));
  CHECK(after->statistics.projected_area_m2 ==
        Approx(std::cos(30 * std::numbers::pi / 180)).epsilon(1e-4));
  CHECK(*atlas->submapDraco(before.id) == blob);

  // The index follows: the old place is empty, the new one finds it.
  storage::RegionQuery q;
  q.box = storage::Box3::of2d(11, 9, 14, 11);
  CHECK(atlas->querySubmaps(q)->submaps.empty());
  q.box = storage::Box3::of2d(31, 9, 34, 11);
  CHECK(atlas->querySubmaps(q)->submaps.size() == 1);

  // Conditional on the version.
  auto stale = atlas->updateSubmapPose(before.id, test::poseAt(0, 0), 1);
  CHECK(stale.error().code == ErrorCode::kPrecondition);
  CHECK(atlas->submap(before.id)->version == 2);
  Pose bad = p;
  bad.rotation.coeffs() *= 2;
  CHECK(atlas->updateSubmapPose(before.id, bad).error().where == "pose.q");
  CHECK(atlas->check()->ok());
}

TEST_CASE("a class set on a submap is stored with its model version and bumps the version",
          "[backends]") {
  auto atlas = memoryAtlas();
  const auto s = test::addSquare(*atlas, 1, test::poseAt(0, 0));
  CHECK_FALSE(s.classification);
  storage::SubmapClass c;
  c.terrain_class = TerrainClass::kHill;
  c.probability = {0.1, 0.7, 0.2};
  c.model_version = 3;
  auto after = atlas->setSubmapClass(s.id, c);
  REQUIRE(after.ok());
  REQUIRE(after->classification);
  CHECK(after->classification->terrain_class == TerrainClass::kHill);
  CHECK(after->classification->probability[1] == 0.7);
  CHECK(after->classification->model_version == 3);
  CHECK(after->version == 2);
  c.probability[0] = 1.5;
  CHECK(atlas->setSubmapClass(s.id, c).error().where == "class.probability");
  CHECK(atlas->summary()->class_counts[1] == 1);
}

TEST_CASE("deleting a submap removes it from the index and drops its graph edges", "[backends]") {
  auto atlas = memoryAtlas();
  const auto a = test::addSquare(*atlas, 1, test::poseAt(0, 0));
  const auto b = test::addSquare(*atlas, 2, test::poseAt(1, 0));
  storage::GraphEdge e;
  e.from = a.id;
  e.to = b.id;
  e.T_from_to = test::poseAt(1, 0, 0);
  e.source = "icp";
  REQUIRE(atlas->addGraphEdge(e).ok());
  CHECK(atlas->deleteSubmap(a.id, 7).error().code == ErrorCode::kPrecondition);
  REQUIRE(atlas->deleteSubmap(a.id).ok());
  CHECK(atlas->submap(a.id).error().code == ErrorCode::kNotFound);
  CHECK(atlas->graphEdges()->empty());
  storage::RegionQuery q;
  auto all = atlas->querySubmaps(q);
  REQUIRE(all->submaps.size() == 1);
  CHECK(all->submaps[0].id == b.id);
  CHECK(atlas->deleteSubmap(a.id).error().code == ErrorCode::kNotFound);
  CHECK(atlas->check()->ok());
}

TEST_CASE("a mesh blob damaged on disk is reported corrupt with its submap id, never decoded",
          "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  SubmapId id;
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    id = test::addSquare(**atlas, 1, test::poseAt(0, 0)).id;
  }
  test::damageBlob(path, "submap_meshes", "mesh_draco", id.value, 3);
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  auto mesh = (*atlas)->submapMesh(id);
  REQUIRE_FALSE(mesh.ok());
  CHECK(mesh.error().code == ErrorCode::kCorrupt);
  CHECK(mesh.error().where == "submap " + std::to_string(id.value));
  CHECK((*atlas)->submapDraco(id).error().code == ErrorCode::kCorrupt);
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  REQUIRE(report->issues.size() == 1);
  CHECK(report->issues[0].where == "submap " + std::to_string(id.value));
  CHECK_THAT(report->issues[0].detail, Catch::Contains("checksum"));
  // The record itself still reads.
  CHECK((*atlas)->submap(id).ok());
}

TEST_CASE("graph edges, the site anchor, tokens and models round-trip", "[backends]") {
  auto atlas = memoryAtlas();
  const auto a = test::addSquare(*atlas, 1, test::poseAt(0, 0));
  const auto b = test::addSquare(*atlas, 2, test::poseAt(1, 0));

  storage::GraphEdge e;
  e.from = a.id;
  e.to = b.id;
  e.T_from_to = test::poseAt(1, 0.5, 0, 0.1);
  Eigen::Matrix<double, 6, 6> cov = Eigen::Matrix<double, 6, 6>::Identity() * 1e-4;
  cov(0, 1) = cov(1, 0) = 2e-5;
  e.T_from_to.covariance = cov;
  e.source = "icp";
  auto id = atlas->addGraphEdge(e);
  REQUIRE(id.ok());
  auto edges = atlas->graphEdges(b.id);
  REQUIRE(edges->size() == 1);
  const auto& got = (*edges)[0];
  CHECK(got.id == *id);
  CHECK(got.from == a.id);
  CHECK(got.to == b.id);
  CHECK(got.T_from_to.translation_m == e.T_from_to.translation_m);
  CHECK(got.T_from_to.rotation.coeffs() == e.T_from_to.rotation.coeffs());
  REQUIRE(got.T_from_to.covariance);
  CHECK(*got.T_from_to.covariance == cov);
  CHECK(got.source == "icp");
  e.to = SubmapId{999};
  CHECK(atlas->addGraphEdge(e).error().where == "edge.to");
  e.to = a.id;
  CHECK(atlas->addGraphEdge(e).error().where == "edge.to");
  REQUIRE(atlas->deleteGraphEdge(*id).ok());
  CHECK(atlas->deleteGraphEdge(*id).error().code == ErrorCode::kNotFound);

  CHECK_FALSE(atlas->site()->has_value());
  storage::SiteAnchor site{"jezero-a", "Mars", 18.4447, 77.4508, -2569.0, "IAU_2015:49900"};
  REQUIRE(atlas->setSite(site).ok());
  auto s = atlas->site();
  REQUIRE(s->has_value());
  CHECK((*s)->name == "jezero-a");
  CHECK((*s)->latitude_deg == 18.4447);
  CHECK((*s)->longitude_deg == 77.4508);
  CHECK((*s)->height_m == -2569.0);
  CHECK((*s)->crs == "IAU_2015:49900");
  site.latitude_deg = 91;
  CHECK(atlas->setSite(site).error().where == "site.latitude_deg");

  storage::Sha256Digest h{};
  h[0] = 1;
  auto t = atlas->addToken("rover-1", storage::Role::kRover, h);
  REQUIRE(t.ok());
  CHECK(atlas->addToken("rover-1", storage::Role::kAdmin, h).error().code == ErrorCode::kConflict);
  auto found = atlas->findToken(h);
  REQUIRE(found->has_value());
  CHECK((*found)->name == "rover-1");
  CHECK((*found)->role == storage::Role::kRover);
  REQUIRE(atlas->revokeToken("rover-1").ok());
  CHECK_FALSE(atlas->findToken(h)->has_value());
  CHECK(atlas->listTokens()->at(0).revoked_at_ms.has_value());
  CHECK(atlas->revokeToken("rover-1").error().code == ErrorCode::kNotFound);

  // A fresh atlas holds the shipped default model as version 1, active.
  REQUIRE(atlas->activeModel()->has_value());
  CHECK((*atlas->activeModel())->version == 1);
  auto m1 = atlas->addModel(R"({"w":[1]})", "first", true);
  auto m2 = atlas->addModel(R"({"w":[2]})", "second", false);
  REQUIRE(m1.ok());
  REQUIRE(m2.ok());
  CHECK(m1->version == 2);
  CHECK(m2->version == 3);
  CHECK((*atlas->activeModel())->version == 2);
  REQUIRE(atlas->activateModel(3).ok());
  CHECK((*atlas->activeModel())->params == R"({"w":[2]})");
  CHECK(atlas->listModels()->size() == 3);
  CHECK(atlas->activateModel(5).error().code == ErrorCode::kNotFound);
}

namespace {

// A simulator scan queued in `atlas` and meshed as ingest would, with the
// surface proof as asked.
struct QueuedMeshed {
  Scan scan;
  ta::meshing::MeshedScan meshed;
};
QueuedMeshed queueAndMesh(Atlas& atlas, std::uint64_t index, bool prove_surface) {
  QueuedMeshed q{test::simScan(index, 24.0, 15.0, 30.0, 3000), {}};
  REQUIRE(atlas.enqueueScan(q.scan, 5).ok());
  ta::meshing::MeshingParams m;
  m.decimation.reserved_error_m = 0.0015;
  m.prove_surface = prove_surface;
  auto meshed = ta::meshing::meshScan(q.scan, m);
  REQUIRE(meshed.ok());
  q.meshed = std::move(meshed).value();
  return q;
}

storage::SubmapSource sourceFor(const Scan& scan) {
  storage::SubmapSource src;
  src.meta = scan.meta;
  src.input_points = scan.cloud.size();
  src.decimation.reserved_error_m = 0.0015;
  src.software = "test";
  return src;
}

}  // namespace

TEST_CASE(
    "a submap meshed with the surface proof stores both directions: point_error_m exact on the "
    "decoded mesh, surface_error_m the proof plus quantization",
    "[backends]") {
  auto atlas = memoryAtlas();
  const QueuedMeshed q = queueAndMesh(*atlas, 21, true);
  const double proven = q.meshed.report.decimation.surface_error_proven_m;
  REQUIRE(proven > 0);
  auto stored = atlas->storeSubmap(sourceFor(q.scan), q.meshed);
  REQUIRE(stored.ok());
  const storage::SubmapRecord& rec = *stored;
  auto decoded = atlas->submapMesh(rec.id);
  REQUIRE(decoded.ok());

  // Direction (a), independently: every retained point against the very
  // mesh a reader gets back.
  CHECK(rec.point_error_m ==
        ta::meshing::measureMaxError(q.meshed.full_resolution.vertices_s, *decoded));
  CHECK(rec.point_error_m <= rec.max_error_m);
  // Direction (b): the pre-Draco proof, with the quantization on top.
  REQUIRE(rec.surface_error_m.has_value());
  CHECK(*rec.surface_error_m >= proven);
  CHECK(*rec.surface_error_m == Approx(proven + rec.quantization_error_m).epsilon(1e-12));
  // And it bounds the decoded surface: sampled every 5 cm (an independent
  // measure; far triangles are metres long), no point of it lies farther from the full-resolution
  // surface.
  const auto sampled = ta::testing::sampleSurfaceDistance(*decoded, q.meshed.full_resolution, 0.05);
  CHECK(sampled.samples > rec.counts.triangles);
  CHECK(sampled.max_m <= *rec.surface_error_m);
  CHECK(rec.measured_error_m == std::max(rec.point_error_m, *rec.surface_error_m));

  // Read back the same through every path, and atlas check has nothing to say.
  auto again = atlas->submap(rec.id);
  REQUIRE(again.ok());
  CHECK(again->point_error_m == rec.point_error_m);
  CHECK(again->surface_error_m == rec.surface_error_m);
  auto check = atlas->check();
  REQUIRE(check.ok());
  CHECK(check->ok());
  CHECK(check->warnings.empty());
}

TEST_CASE(
    "a submap meshed without the surface proof stores surface_error_m as unknown, and atlas check "
    "lists it as one-way only without calling the atlas corrupt",
    "[backends]") {
  auto atlas = memoryAtlas();
  const QueuedMeshed q = queueAndMesh(*atlas, 22, false);
  REQUIRE(q.meshed.report.decimation.surface_error_proven_m == 0);
  auto stored = atlas->storeSubmap(sourceFor(q.scan), q.meshed);
  REQUIRE(stored.ok());
  CHECK_FALSE(stored->surface_error_m.has_value());
  CHECK(stored->measured_error_m == stored->point_error_m);
  CHECK(stored->point_error_m > 0);
  const SubmapId square = test::addSquare(*atlas, 3, test::poseAt(0, 0)).id;

  auto check = atlas->check();
  REQUIRE(check.ok());
  CHECK(check->ok());
  // Both are one-way only: the hand-made square carries no proof either.
  REQUIRE(check->warnings.size() == 2);
  CHECK(check->warnings[0].where == "submap " + std::to_string(stored->id.value));
  CHECK(check->warnings[1].where == "submap " + std::to_string(square.value));
  CHECK_THAT(check->warnings[0].detail, Catch::Contains("one-way only"));
}

TEST_CASE(
    "submapVersions lists every submap's id, version, creation time and box as its record has "
    "them",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  CHECK(atlas->submapVersions()->empty());
  const auto a = test::addSquare(*atlas, 1, test::poseAt(0, 0));
  const auto b = test::addSquare(*atlas, 2, test::poseAt(10, 5));
  auto moved = atlas->updateSubmapPose(a.id, test::poseAt(3, 4));
  REQUIRE(moved.ok());
  const auto versions = atlas->submapVersions();
  REQUIRE(versions.ok());
  REQUIRE(versions->size() == 2);
  for (const auto& record : {*moved, *atlas->submap(b.id)}) {
    const auto it =
        std::find_if(versions->begin(), versions->end(),
                     [&](const storage::SubmapVersion& v) { return v.id == record.id; });
    REQUIRE(it != versions->end());
    CHECK(it->version == record.version);
    CHECK(it->created_at_ms == record.created_at_ms);
    CHECK(it->box_w.min_m == record.box_w.min_m);
    CHECK(it->box_w.max_m == record.box_w.max_m);
  }
  CHECK((*versions)[0].id.value < (*versions)[1].id.value);
  CHECK((*versions)[0].version == 2);  // the pose edit
}
