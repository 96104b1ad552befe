// The atlas under a full or failing disk, injected through a fault VFS
// (tests/support/fault_vfs.hpp): nothing half-written, and nothing an
// acknowledged scan needs is lost once there is space again.
#include <catch2/catch.hpp>

#include "fixtures.hpp"
#include "support/fault_vfs.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;
using test::ArmedWriteFault;
using test::FaultVfs;

TEST_CASE(
    "a submap store that fails on a full disk stores nothing, and its scan is meshed once there "
    "is space") {
  test::FaultVfsScope fault_vfs;  // before the atlas opens its connections
  test::TempDir dir;
  auto opened = storage::Atlas::open((dir.path() / "a.db").string());
  REQUIRE(opened.ok());
  storage::Atlas& atlas = **opened;
  const Scan scan = test::simScan(1, 30, 6, 60, 3000);
  REQUIRE(atlas.enqueueScan(scan, 1).ok());
  auto claimed = atlas.claimNextScan();
  REQUIRE(claimed.ok());
  REQUIRE(claimed->has_value());
  {
    // The store fails, and so does giving the claim back (a write too).
    ArmedWriteFault full(0);
    auto out = storage::processClaimed(atlas, **claimed, {});
    REQUIRE_FALSE(out.ok());
    CHECK(out.error().code == ErrorCode::kIo);
    CHECK(FaultVfs::failedWrites() >= 2);
  }
  CHECK_FALSE(atlas.submapOfScan(scan.meta.scan_id)->has_value());
  auto report = atlas.check();
  REQUIRE(report.ok());
  CHECK(report->ok());
  CHECK(atlas.scanRecord(scan.meta.scan_id)->status == storage::ScanStatus::kProcessing);
  // Space again: the next claim gives the scan back and takes it, without a restart.
  auto next = storage::processNextScan(atlas, {});
  REQUIRE(next.ok());
  REQUIRE(next->has_value());
  REQUIRE((*next)->submap.has_value());
  CHECK((*next)->submap->scan_id == scan.meta.scan_id);
  CHECK(atlas.scanRecord(scan.meta.scan_id)->status == storage::ScanStatus::kDone);
  CHECK(atlas.check()->ok());
}

TEST_CASE("a claim given back while the disk is full is given back by a claim that finds no scan") {
  test::FaultVfsScope fault_vfs;
  test::TempDir dir;
  auto opened = storage::Atlas::open((dir.path() / "a.db").string());
  REQUIRE(opened.ok());
  storage::Atlas& atlas = **opened;
  const Scan scan = test::tinyScan(7, test::poseAt(1, 1));
  REQUIRE(atlas.enqueueScan(scan, 1).ok());
  auto claimed = atlas.claimNextScan();
  REQUIRE(claimed.ok());
  REQUIRE(claimed->has_value());
  {
    ArmedWriteFault full(0, test::WriteFault::kIoError);
    CHECK(atlas.releaseClaim(scan.meta.scan_id, (*claimed)->token).error().code == ErrorCode::kIo);
  }
  CHECK(atlas.scanRecord(scan.meta.scan_id)->status == storage::ScanStatus::kProcessing);
  auto again = atlas.claimNextScan();  // gives it back, then claims it
  REQUIRE(again.ok());
  REQUIRE(again->has_value());
  CHECK((*again)->scan.meta.scan_id == scan.meta.scan_id);
  CHECK((*again)->attempts == 2);
  // Given back once: a later claim finds nothing to give back or take.
  REQUIRE(atlas.failScan(scan.meta.scan_id, "test: done with it").ok());
  auto none = atlas.claimNextScan();
  REQUIRE(none.ok());
  CHECK_FALSE(none->has_value());
  CHECK(atlas.scanRecord(scan.meta.scan_id)->status == storage::ScanStatus::kFailed);
}
