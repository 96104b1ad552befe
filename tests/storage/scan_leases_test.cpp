// Leases on claimed scans (schema/0013): several Atlas handles on one file
// stand for worker processes sharing the queue (each handle holds its own
// claims lock, as a process would).
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <thread>

#include "damage.hpp"
#include "fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;
using storage::Atlas;
using storage::ScanStatus;

namespace {

std::unique_ptr<Atlas> openAtlas(const std::string& path) {
  auto atlas = ta::test::openAtlas(path);
  REQUIRE(atlas.ok());
  return std::move(atlas).value();
}

void sleepMs(int ms) {
  std::this_thread::sleep_for(std::chrono::milliseconds(ms));
}

}  // namespace

TEST_CASE(
    "a scan whose worker stopped renewing is taken by another once its lease ends, and the first "
    "one's store, failure, give-back and renewal are refused, changing nothing",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  auto first = openAtlas(path);
  auto second = openAtlas(path);
  const Scan scan = test::tinyScan(1, test::poseAt(0, 0));
  REQUIRE(first->enqueueScan(scan, 1).ok());

  const storage::ClaimParams short_lease{300, 3};
  auto a = first->claimNextScan(short_lease);
  INFO((a.ok() ? std::string() : a.error().message()));
  REQUIRE(a.ok());
  REQUIRE(a->has_value());
  CHECK((*a)->attempts == 1);
  // While the lease holds, nobody else gets the scan.
  auto none = second->claimNextScan(short_lease);
  REQUIRE(none.ok());
  CHECK_FALSE(none->has_value());

  sleepMs(400);
  auto b = second->claimNextScan(short_lease);
  REQUIRE(b.ok());
  REQUIRE(b->has_value());
  CHECK((*b)->scan.meta.scan_id == scan.meta.scan_id);
  CHECK((*b)->attempts == 2);
  CHECK_FALSE((*b)->token == (*a)->token);

  // The first claim wakes up: everything it tries is refused.
  storage::SubmapSource late = test::sourceOf(scan);
  late.claim = (*a)->token;
  const auto stored = first->storeSubmap(late, test::squareMeshed(1));
  REQUIRE_FALSE(stored.ok());
  CHECK(stored.error().code == ErrorCode::kConflict);
  CHECK(stored.error().where == "lease");
  for (const Status& refused : {first->failScan(scan.meta.scan_id, (*a)->token, "late"),
                                first->releaseClaim(scan.meta.scan_id, (*a)->token),
                                first->renewLease(scan.meta.scan_id, (*a)->token, 300)}) {
    REQUIRE_FALSE(refused.ok());
    CHECK(refused.error().code == ErrorCode::kConflict);
    CHECK(refused.error().where == "lease");
  }
  CHECK_FALSE(first->submapOfScan(scan.meta.scan_id)->has_value());
  const auto held = first->scanRecord(scan.meta.scan_id);
  CHECK(held->status == ScanStatus::kProcessing);
  CHECK(held->attempts == 2);
  CHECK(held->error.empty());

  // The claim that holds it stores it, once.
  storage::SubmapSource source = test::sourceOf(scan);
  source.claim = (*b)->token;
  REQUIRE(second->storeSubmap(source, test::squareMeshed(1)).ok());
  CHECK(first->scanRecord(scan.meta.scan_id)->status == ScanStatus::kDone);
  CHECK(first->summary()->submaps == 1);
  // Its token is spent with the store.
  CHECK(second->renewLease(scan.meta.scan_id, (*b)->token, 300).error().where == "lease");
  CHECK(second->storeSubmap(source, test::squareMeshed(1)).error().code == ErrorCode::kConflict);
  CHECK(first->summary()->submaps == 1);
}

TEST_CASE(
    "a renewed lease keeps its scan from other claims, and a scan whose leases keep ending is "
    "failed after max_attempts",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  auto first = openAtlas(path);
  auto second = openAtlas(path);
  const Scan scan = test::tinyScan(2, test::poseAt(0, 0));
  REQUIRE(first->enqueueScan(scan, 1).ok());
  const storage::ClaimParams params{300, 2};
  auto a = first->claimNextScan(params);
  REQUIRE(a.ok());
  REQUIRE(a->has_value());
  for (int i = 0; i < 6; ++i) {
    sleepMs(100);
    REQUIRE(first->renewLease(scan.meta.scan_id, (*a)->token, 300).ok());
    auto none = second->claimNextScan(params);
    REQUIRE(none.ok());
    CHECK_FALSE(none->has_value());
  }
  // No more renewals: the second claim is the last one allowed.
  sleepMs(400);
  auto b = second->claimNextScan(params);
  REQUIRE(b.ok());
  REQUIRE(b->has_value());
  CHECK((*b)->attempts == 2);
  sleepMs(400);
  auto given_up = first->claimNextScan(params);
  REQUIRE(given_up.ok());
  CHECK_FALSE(given_up->has_value());
  const auto record = first->scanRecord(scan.meta.scan_id);
  CHECK(record->status == ScanStatus::kFailed);
  CHECK(record->error == "gave up after 2 attempts");
  CHECK(second->renewLease(scan.meta.scan_id, (*b)->token, 300).error().where == "lease");
}

TEST_CASE(
    "recovery beside a live claim leaves it alone, and with no claim holder left requeues every "
    "processing scan at once",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  auto starting = openAtlas(path);
  REQUIRE(starting->enqueueScan(test::tinyScan(3, test::poseAt(0, 0)), 1).ok());
  {
    auto worker = openAtlas(path);
    auto claimed = worker->claimNextScan({30'000, 3});  // a long lease, alive
    REQUIRE(claimed.ok());
    REQUIRE(claimed->has_value());
    auto recovered = starting->recoverInterrupted(3);
    REQUIRE(recovered.ok());
    CHECK(*recovered == 0);
    CHECK(starting->scanRecord(test::idOf(3))->status == ScanStatus::kProcessing);
    // The worker process dies (its atlas closes without giving the claim back).
  }
  auto recovered = starting->recoverInterrupted(3);
  REQUIRE(recovered.ok());
  CHECK(*recovered == 1);
  CHECK(starting->scanRecord(test::idOf(3))->status == ScanStatus::kQueued);
  auto again = starting->claimNextScan();
  REQUIRE(again.ok());
  REQUIRE(again->has_value());
  CHECK((*again)->attempts == 2);
  // Its own claim is alive too: a recovery by the same atlas keeps it.
  CHECK(*starting->recoverInterrupted(3) == 0);
  CHECK(starting->scanRecord(test::idOf(3))->status == ScanStatus::kProcessing);
}

TEST_CASE("a scan left processing before leases existed is claimable at once", "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  auto holder = openAtlas(path);
  REQUIRE(holder->enqueueScan(test::tinyScan(4, test::poseAt(0, 0)), 1).ok());
  REQUIRE(holder->enqueueScan(test::tinyScan(5, test::poseAt(1, 0)), 2).ok());
  // A live claim of scan 4, and scan 5 as a claim before schema 0013 left it.
  auto live = holder->claimNextScan();
  REQUIRE(live.ok());
  REQUIRE(live->has_value());
  test::tamper(path,
               "UPDATE scans SET status = 'processing', attempts = 1, claim_token = NULL, "
               "lease_expires_at_ms = NULL WHERE id = 2");
  auto other = openAtlas(path);
  auto claimed = other->claimNextScan();
  REQUIRE(claimed.ok());
  REQUIRE(claimed->has_value());
  CHECK((*claimed)->scan.meta.scan_id == test::idOf(5));
  CHECK((*claimed)->attempts == 2);
  CHECK_FALSE(other->claimNextScan().value().has_value());
}

TEST_CASE(
    "a worker renews its lease while the scan meshes, so a lease shorter than the meshing never "
    "lets another claim take it",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  auto worker = openAtlas(path);
  auto other = openAtlas(path);
  const Scan scan = test::simScan(5, 8, 6, 0, 30000);
  REQUIRE(worker->enqueueScan(scan, 1).ok());
  storage::IngestParams params;
  params.levels = false;
  params.lease_s = 0.2;
  std::atomic<bool> meshing{true};
  std::atomic<int> looks{0}, stolen{0};
  std::thread thief([&] {
    // Only once the worker holds the scan: a claim before it would simply
    // win the queued scan.
    while (meshing && other->scanRecord(scan.meta.scan_id)->status == ScanStatus::kQueued)
      sleepMs(1);
    while (meshing) {
      auto claimed = other->claimNextScan({200, 3});
      if (claimed.ok() && claimed->has_value()) ++stolen;
      ++looks;
      sleepMs(20);
    }
  });
  const auto started = std::chrono::steady_clock::now();
  auto out = storage::processNextScan(*worker, params);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  meshing = false;
  thief.join();
  INFO("meshed in " << seconds << " s, " << looks << " looks by the other claim");
  REQUIRE(out.ok());
  REQUIRE(out->has_value());
  REQUIRE((*out)->submap.has_value());
  CHECK(stolen == 0);
  CHECK(worker->scanRecord(scan.meta.scan_id)->attempts == 1);
  CHECK(worker->summary()->submaps == 1);
}

TEST_CASE("a lease out of range is refused before anything is claimed", "[backends]") {
  auto atlas = test::memoryAtlas();
  REQUIRE(atlas->enqueueScan(test::tinyScan(6, test::poseAt(0, 0)), 1).ok());
  for (const std::int64_t lease_ms :
       {std::int64_t{0}, std::int64_t{199}, std::int64_t{3'600'001}}) {
    auto claimed = atlas->claimNextScan({lease_ms, 3});
    REQUIRE_FALSE(claimed.ok());
    CHECK(claimed.error().where == "lease_ms");
  }
  CHECK(atlas->scanRecord(test::idOf(6))->status == ScanStatus::kQueued);
  storage::IngestParams params;
  params.lease_s = 0.1;
  CHECK(storage::validateIngestParams(params).error().where == "lease_s");
}
