#include <catch2/catch.hpp>
#include <cstring>

#include "damage.hpp"
#include "fixtures.hpp"
#include "raw_points.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"

using namespace ta;
using storage::Atlas;
using storage::ScanStatus;

using test::memoryAtlas;

TEST_CASE("a queued scan comes back exactly, points, intensity and metadata", "[backends]") {
  auto atlas = memoryAtlas();
  Scan scan = test::simScan(1, 4.0, 8.0, 20.0, 3000);
  scan.cloud.intensity.assign(scan.cloud.size(), 0.25f);
  auto out = atlas->enqueueScan(scan, 1234);
  REQUIRE(out.ok());
  CHECK(out->inserted);
  CHECK(out->record.status == ScanStatus::kQueued);
  CHECK(out->record.point_count == scan.cloud.size());
  CHECK(out->record.received_at_ms == 1234);
  CHECK(out->record.payload_sha256 == Atlas::payloadDigest(scan));
  CHECK_FALSE(out->record.submap);

  auto back = atlas->loadScan(scan.meta.scan_id);
  REQUIRE(back.ok());
  CHECK(back->cloud.points_s == scan.cloud.points_s);
  CHECK(back->cloud.intensity == scan.cloud.intensity);
  CHECK(back->meta.rover_id == scan.meta.rover_id);
  CHECK(back->meta.captured_at_ms == scan.meta.captured_at_ms);
  CHECK(back->meta.T_WS.translation_m == scan.meta.T_WS.translation_m);
  CHECK(back->meta.T_WS.rotation.coeffs() == scan.meta.T_WS.rotation.coeffs());
  CHECK(back->meta.sensor.hfov_deg == scan.meta.sensor.hfov_deg);
  REQUIRE(back->meta.truth);
  CHECK(back->meta.truth->terrain_class == scan.meta.truth->terrain_class);
}

TEST_CASE(
    "a queued scan's colour comes back exactly at its depth, 8 or 16 bits, beside its intensity",
    "[backends]") {
  auto atlas = memoryAtlas();
  for (const int bits : {8, 16}) {
    INFO(bits << "-bit colour");
    Scan scan = test::simScan(static_cast<std::uint64_t>(bits), 4.0, 8.0, 20.0, 3000);
    const unsigned top = (1u << bits) - 1;
    scan.cloud.colour_bits = bits;
    for (std::size_t i = 0; i < scan.cloud.size(); ++i) {
      scan.cloud.colour.push_back({static_cast<std::uint16_t>(i % (top + 1)),
                                   static_cast<std::uint16_t>(top - i % (top + 1)),
                                   static_cast<std::uint16_t>((i * 7919) % (top + 1))});
    }
    if (bits == 16) scan.cloud.intensity.assign(scan.cloud.size(), 3.5f);
    REQUIRE(atlas->enqueueScan(scan, 1).ok());
    auto back = atlas->loadScan(scan.meta.scan_id);
    REQUIRE(back.ok());
    CHECK(back->cloud.points_s == scan.cloud.points_s);
    CHECK(back->cloud.intensity == scan.cloud.intensity);
    CHECK(back->cloud.colour_bits == bits);
    CHECK(back->cloud.colour == scan.cloud.colour);
  }
}

TEST_CASE(
    "raw points without colour keep their layout, so raw scans stored before colour read as they "
    "did, and unknown layout flags are refused",
    "[backends]") {
  PointCloud cloud;
  cloud.points_s = {{1, 2, 3}, {4, 5, 6}};
  cloud.intensity = {7, 8};
  const std::string packed = storage::packPoints(cloud);
  // "TAP1", flags 1 (intensity), count 2, then xyz and the intensities: the
  // layout as it was before colour.
  std::string old(16, '\0');
  std::memcpy(old.data(), "TAP1", 4);
  old[4] = 1;
  old[8] = 2;
  for (const float v : {1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f, 8.0f})
    old.append(reinterpret_cast<const char*>(&v), 4);
  CHECK(packed == old);
  auto frame = storage::compressPoints(old);
  REQUIRE(frame.ok());
  auto unframed = storage::decompressPoints(*frame, 1 << 20, "raw");
  REQUIRE(unframed.ok());
  CHECK(*unframed == old);

  cloud.colour = {{1, 2, 3}, {250, 251, 252}};
  cloud.colour_bits = 8;
  const std::string coloured = storage::packPoints(cloud);
  CHECK(coloured.size() == old.size() + 6);
  auto back = storage::unpackPoints(
      *storage::decompressPoints(*storage::compressPoints(coloured), 1 << 20, "raw"), "raw");
  REQUIRE(back.ok());
  CHECK(back->colour == cloud.colour);
  CHECK(back->colour_bits == 8);

  std::string both_depths = coloured;
  both_depths[4] = 1 | 2 | 4;
  const auto refused = storage::unpackPoints(both_depths, "raw");
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().code == ErrorCode::kCorrupt);
  CHECK(refused.error().where == "raw");
}

TEST_CASE("a scan whose colour does not fit its depth or its points is refused naming it",
          "[backends]") {
  auto atlas = memoryAtlas();
  Scan scan = test::tinyScan(1, test::poseAt(0, 0));
  scan.cloud.colour = {{0, 0, 0}, {255, 255, 255}, {256, 0, 0}};
  scan.cloud.colour_bits = 8;
  auto over = atlas->enqueueScan(scan, 1);
  REQUIRE_FALSE(over.ok());
  CHECK(over.error().where == "points.colour");
  CHECK_THAT(over.error().detail, Catch::Contains("point 2") && Catch::Contains("256"));
  scan.cloud.colour_bits = 12;
  CHECK(atlas->enqueueScan(scan, 1).error().where == "points.colour");
  scan.cloud.colour_bits = 16;
  scan.cloud.colour.pop_back();
  CHECK(atlas->enqueueScan(scan, 1).error().where == "points.colour");
}

TEST_CASE(
    "pushing the same scan twice stores it once, the same id with other content is a conflict",
    "[backends]") {
  auto atlas = memoryAtlas();
  const Scan scan = test::tinyScan(7, test::poseAt(1, 2));
  REQUIRE(atlas->enqueueScan(scan, 10).ok());
  auto again = atlas->enqueueScan(scan, 20);
  REQUIRE(again.ok());
  CHECK_FALSE(again->inserted);
  CHECK(again->record.received_at_ms == 10);  // the first push's record

  Scan other = scan;
  other.cloud.points_s[0].x() += 0.001f;
  auto conflict = atlas->enqueueScan(other, 30);
  REQUIRE_FALSE(conflict.ok());
  CHECK(conflict.error().code == ErrorCode::kConflict);
  CHECK(conflict.error().where == "scan_id");

  Scan moved = scan;
  moved.meta.T_WS.translation_m.x() += 1;
  CHECK(atlas->enqueueScan(moved, 30).error().code == ErrorCode::kConflict);
  CHECK(atlas->listScans(std::nullopt, 100)->size() == 1);
}

TEST_CASE("invalid scans are refused with the field named and nothing stored", "[backends]") {
  auto atlas = memoryAtlas();
  struct Case {
    const char* where;
    std::function<void(Scan&)> spoil;
  };
  const Case cases[] = {
      {"scan_id", [](Scan& s) { s.meta.scan_id = ScanId(); }},
      {"rover_id", [](Scan& s) { s.meta.rover_id = "bad rover"; }},
      {"pose.q", [](Scan& s) { s.meta.T_WS.rotation.coeffs() << 0, 0, 0, 2; }},
      {"pose.t", [](Scan& s) { s.meta.T_WS.translation_m.x() = NAN; }},
      {"points", [](Scan& s) { s.cloud.points_s.clear(); }},
      {"points.intensity", [](Scan& s) { s.cloud.intensity = {1.0f}; }},
      {"sensor.max_range_m", [](Scan& s) { s.meta.sensor.max_range_m = -1; }},
  };
  for (const auto& c : cases) {
    Scan s = test::tinyScan(1, test::poseAt(0, 0));
    c.spoil(s);
    auto r = atlas->enqueueScan(s, 1);
    INFO(c.where);
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().where == c.where);
  }
  CHECK(atlas->listScans(std::nullopt, 100)->empty());
}

TEST_CASE("workers claim scans oldest first, and failures and retries move them through the states",
          "[backends]") {
  auto atlas = memoryAtlas();
  for (int i = 0; i < 3; ++i)
    REQUIRE(atlas->enqueueScan(test::tinyScan(i, test::poseAt(i, 0)), i).ok());

  auto first = atlas->claimNextScan();
  REQUIRE(first.ok());
  REQUIRE(first->has_value());
  CHECK((*first)->scan.meta.scan_id == test::idOf(0));
  CHECK((*first)->attempts == 1);
  CHECK(atlas->scanRecord(test::idOf(0))->status == ScanStatus::kProcessing);

  REQUIRE(atlas->failScan(test::idOf(0), "crop: too few points").ok());
  auto failed = atlas->scanRecord(test::idOf(0));
  CHECK(failed->status == ScanStatus::kFailed);
  CHECK(failed->error == "crop: too few points");
  // A failed scan is not failed twice, and can be put back.
  CHECK(atlas->failScan(test::idOf(0), "again").error().code == ErrorCode::kNotFound);
  REQUIRE(atlas->requeueScan(test::idOf(0)).ok());
  CHECK(atlas->scanRecord(test::idOf(0))->status == ScanStatus::kQueued);
  CHECK(atlas->scanRecord(test::idOf(0))->error.empty());

  // Queue order is arrival order, so the requeued scan is still first.
  CHECK((*atlas->claimNextScan())->scan.meta.scan_id == test::idOf(0));
  CHECK((*atlas->claimNextScan())->scan.meta.scan_id == test::idOf(1));
  CHECK((*atlas->claimNextScan())->scan.meta.scan_id == test::idOf(2));
  CHECK_FALSE(atlas->claimNextScan()->has_value());
  CHECK(atlas->listScans(ScanStatus::kProcessing, 10)->size() == 3);
}

namespace {

// An atlas at `path` on the test's backend, for several handles on one atlas.
std::unique_ptr<Atlas> atlasAt(const std::string& path) {
  auto a = test::openAtlas(path);
  INFO((a.ok() ? std::string() : a.error().message()));
  REQUIRE(a.ok());
  return std::move(a).value();
}

// A worker that claims the next scan and dies holding it: its atlas closes
// without giving the claim back, as a killed process's would.
storage::ClaimedScan claimAndCrash(const std::string& path) {
  auto worker = atlasAt(path);
  auto claimed = worker->claimNextScan();
  REQUIRE(claimed.ok());
  REQUIRE(claimed->has_value());
  return std::move(**claimed);
}

}  // namespace

TEST_CASE("after a crash, processing scans are queued again until they have used their attempts",
          "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  auto atlas = atlasAt(path);
  REQUIRE(atlas->enqueueScan(test::tinyScan(1, test::poseAt(0, 0)), 1).ok());
  REQUIRE(atlas->enqueueScan(test::tinyScan(2, test::poseAt(1, 0)), 2).ok());
  for (int i = 0; i < 3; ++i) {
    CHECK(claimAndCrash(path).scan.meta.scan_id == test::idOf(1));
    auto recovered = atlas->recoverInterrupted(3);
    REQUIRE(recovered.ok());
    CHECK(*recovered == (i < 2 ? 1u : 0u));
  }
  auto gave_up = atlas->scanRecord(test::idOf(1));
  CHECK(gave_up->status == ScanStatus::kFailed);
  CHECK(gave_up->attempts == 3);
  CHECK(gave_up->error == "gave up after 3 attempts");
  CHECK(atlas->scanRecord(test::idOf(2))->status == ScanStatus::kQueued);
}

TEST_CASE("an in-memory atlas, its only handle, requeues its own processing scans on recovery") {
  // SQLite only: no other handle can hold a claim on it (a PostgreSQL
  // atlas's own live claims stay, as a file's do: scan_leases_test).
  auto atlas = memoryAtlas();
  REQUIRE(atlas->enqueueScan(test::tinyScan(1, test::poseAt(0, 0)), 1).ok());
  REQUIRE(atlas->claimNextScan()->has_value());
  CHECK(atlas->recoverInterrupted(3).value() == 1u);
  CHECK(atlas->scanRecord(test::idOf(1))->status == ScanStatus::kQueued);
}

TEST_CASE("retention drops the raw points of done scans only", "[backends]") {
  auto atlas = memoryAtlas();
  const Scan a = test::tinyScan(1, test::poseAt(0, 0));
  const Scan b = test::tinyScan(2, test::poseAt(5, 0));
  REQUIRE(atlas->enqueueScan(a, 100).ok());
  REQUIRE(atlas->enqueueScan(b, 100).ok());
  REQUIRE(atlas->storeSubmap(test::sourceOf(a), test::squareMeshed(1)).ok());
  auto dropped = atlas->dropRawPoints(200);
  REQUIRE(dropped.ok());
  CHECK(*dropped == 1);
  CHECK_FALSE(atlas->scanRecord(a.meta.scan_id)->points_kept);
  CHECK(atlas->scanRecord(b.meta.scan_id)->points_kept);
  CHECK(atlas->loadScan(a.meta.scan_id).error().code == ErrorCode::kNotFound);
  CHECK(atlas->loadScan(b.meta.scan_id).ok());
  // The done scan still answers with its submap.
  CHECK(atlas->scanRecord(a.meta.scan_id)->submap.has_value());
}

TEST_CASE("a raw scan damaged on disk is reported corrupt and its claim fails it", "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  const Scan scan = test::simScan(3, 4.0, 8.0, 20.0, 2000);
  {
    auto atlas = test::openAtlas(path);
    REQUIRE(atlas.ok());
    REQUIRE((*atlas)->enqueueScan(scan, 1).ok());
  }
  // Flip bits inside the compressed points.
  test::damageBlob(path, "scan_points", "points", 1, 40);
  auto atlas = test::openAtlas(path);
  REQUIRE(atlas.ok());
  auto loaded = (*atlas)->loadScan(scan.meta.scan_id);
  REQUIRE_FALSE(loaded.ok());
  CHECK(loaded.error().code == ErrorCode::kCorrupt);
  CHECK_THAT(loaded.error().where, Catch::Contains(scan.meta.scan_id.str()));
  auto claimed = (*atlas)->claimNextScan();
  REQUIRE_FALSE(claimed.ok());
  CHECK(claimed.error().code == ErrorCode::kCorrupt);
  CHECK((*atlas)->scanRecord(scan.meta.scan_id)->status == ScanStatus::kFailed);
  auto report = (*atlas)->check();
  REQUIRE(report.ok());
  CHECK_FALSE(report->ok());
}

TEST_CASE(
    "a remesh queues a done scan again with its parameters, which survive a crash on the way, and "
    "refuses a scan already queued or without its points",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  auto atlas = atlasAt(path);
  const auto stored = test::addSquare(*atlas, 1, test::poseAt(0, 0));
  storage::RemeshParams params;
  params.max_error_m = 0.02;
  auto queued = atlas->remeshScan(stored.scan_id, params, 77);
  REQUIRE(queued.ok());
  CHECK(queued->status == ScanStatus::kQueued);
  CHECK(queued->attempts == 0);
  CHECK(queued->updated_at_ms == 77);
  CHECK(queued->submap == std::optional<SubmapId>(stored.id));  // kept until replaced
  const auto again = atlas->remeshScan(stored.scan_id, {}, 78);
  REQUIRE_FALSE(again.ok());
  CHECK(again.error().code == ErrorCode::kConflict);

  // Claimed, then the process dies: the next claim has the same parameters.
  const storage::ClaimedScan first = claimAndCrash(path);
  CHECK(first.remesh.max_error_m == std::optional<double>(0.02));
  CHECK_FALSE(first.remesh.target_ratio);
  REQUIRE(first.current_T_WS.has_value());
  CHECK(first.current_T_WS->translation_m.isApprox(stored.T_WS.translation_m));
  REQUIRE(atlas->recoverInterrupted(3).value() == 1u);
  auto second = atlas->claimNextScan();
  REQUIRE(second.ok());
  REQUIRE(second->has_value());
  CHECK((*second)->remesh.max_error_m == std::optional<double>(0.02));

  const auto unknown = atlas->remeshScan(test::idOf(99), {}, 1);
  REQUIRE_FALSE(unknown.ok());
  CHECK(unknown.error().code == ErrorCode::kNotFound);
}
